#!/usr/bin/env python3
"""Runs the stability suite (tests/stability/suite.json) through the grains executable and
prints a Markdown table: member -> expected -> observed -> why / diagnosis.

usage: scripts/stability_suite.py [--grains build/app/grains] [--fast] [--work DIR]
Exit status 0 when every member behaves as expected. The fast members also run in ctest
(tests/test_stability_suite.cpp)."""
import argparse, copy, json, math, os, subprocess, sys, time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def set_path(doc, pointer, value):
    keys = [k for k in pointer.split('/') if k]
    node = doc
    for k in keys[:-1]:
        node = node.setdefault(k, {})
    node[keys[-1]] = value


def member_scene(base, member):
    scene = copy.deepcopy(base)
    for pointer, value in member.get('set', {}).items():
        set_path(scene, pointer, value)
    return scene


def finite(x):
    if isinstance(x, dict):
        return all(finite(v) for v in x.values())
    if isinstance(x, list):
        return all(finite(v) for v in x)
    if isinstance(x, float):
        return math.isfinite(x)
    return True


def run_member(grains, work, member, base):
    scene = member_scene(base, member)
    d = os.path.join(work, member['name'])
    os.makedirs(d, exist_ok=True)
    path = os.path.join(d, 'scene.in.json')
    with open(path, 'w') as f:
        json.dump(scene, f, indent=1)
    t0 = time.time()
    r = subprocess.run([grains, 'run', path, '--out', os.path.join(d, 'out'), '-q', '--threads', '1'],
                       capture_output=True, text=True)
    wall = time.time() - t0
    observed = {0: 'runs', 2: 'refused', 3: 'stopped'}.get(r.returncode, 'error rc=%d' % r.returncode)
    detail, problems = '', []
    if observed == 'runs':
        with open(os.path.join(d, 'out', 'summary.json')) as f:
            s = json.load(f)
        eb = s.get('energy_balance', {})
        res = eb.get('relative_residual', float('nan'))
        tol = member.get('energy_tolerance', 0.01)
        detail = 'max overlap %.3f; energy residual %.2e; Sxy %.3g' % (s['max_overlap_ratio'], res, s['sigma_xy']['mean'])
        if not finite(s):
            problems.append('non-finite values in the summary')
        if not s['max_overlap_ratio'] < 0.5:
            problems.append('overlap not bounded')
        if not abs(res) < tol:
            problems.append('energy balance open (%.2e > %.2e)' % (res, tol))
        w = member.get('warning')
        if w and not any(w in x for x in s.get('warnings', [])):
            problems.append('expected a warning containing "%s"' % w)
        if s.get('warnings'):
            detail += '; warned: ' + s['warnings'][0].split(':')[0]
    else:
        msg = r.stderr.strip().splitlines()
        detail = ' '.join(msg)[:400] if msg else ''
        m = member.get('message')
        if m and m not in r.stderr:
            problems.append('expected the message to contain "%s"' % m)
    if observed != member['expect']:
        problems.insert(0, 'expected %s' % member['expect'])
    return observed, detail, problems, wall


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--grains', default=os.path.join(ROOT, 'build', 'app', 'grains'))
    ap.add_argument('--suite', default=os.path.join(ROOT, 'tests', 'stability', 'suite.json'))
    ap.add_argument('--fast', action='store_true', help='only the members marked fast')
    ap.add_argument('--work', default='/tmp/grains_stability')
    a = ap.parse_args()
    with open(a.suite) as f:
        suite = json.load(f)
    rows, failures = [], 0
    for m in suite['members']:
        if a.fast and not m.get('fast'):
            continue
        observed, detail, problems, wall = run_member(a.grains, a.work, m, suite['base'])
        ok = not problems
        failures += not ok
        rows.append((m['name'], m['why'], observed, detail, 'ok' if ok else '; '.join(problems), wall))
        print('%-28s %-8s %s %s' % (m['name'], observed, 'ok' if ok else 'FAIL: ' + '; '.join(problems), detail[:150]),
              file=sys.stderr)
    print('| scene | what it probes | outcome | invariants / diagnosis | as expected | wall s |')
    print('|---|---|---|---|---|---|')
    for name, why, observed, detail, verdict, wall in rows:
        print('| %s | %s | %s | %s | %s | %.1f |' % (name, why, observed, detail.replace('|', '/'), verdict, wall))
    return 1 if failures else 0


if __name__ == '__main__':
    sys.exit(main())
