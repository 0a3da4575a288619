#!/usr/bin/env python3
"""Error against run time for the lubrication schemes (issue 7): steady Sigma_xy and Sigma_yy
with their standard errors, and the CPU seconds they cost, for the implicit scheme at the dry
dt and below, and the explicit scheme below its stability limit; wet scenes at phi = 0.55 and
0.58 (fixed volume) and one fixed-Sigma_yy scene (mu(J), phi(J)). Prints a Markdown table and
writes results/lubrication/error_vs_cost.csv.

The implicit rows use the scene defaults (one solve per step, block-Jacobi conjugate gradients,
tolerance 1e-2) unless a row names its own solver settings (label "previous": one Gauss-Seidel
preconditioned solve per half kick at tolerance 1e-3, the defaults before issue 7's cost work).
--implicit-only reruns the implicit rows and keeps the explicit rows of the existing CSV (the
explicit scheme's code did not change).

--log-terms: the same comparison with the optional log-order tangential/rotational terms on
(rows "implicit log", "explicit log") and off, at phi = 0.58, eta = 1; writes
results/lubrication/log_terms.csv.

--scaling: wet/dry cost at N = 500, 2000, 8000 (phi = 0.58, gdot_d = 0.01, eta = 1), dry and wet
runs back to back, median steps/s of --repeats runs each; run it pinned: taskset -c 0.

--floor: the solver's cost floor at N = 2000 (the --scaling scene): `grains_bench time` on one
sheared state each of the dry and the wet scene, the wet one with the squeeze solve capped at
1, 2 and 4 conjugate-gradient iterations (not converged: a measurement, not a way to run) and
uncapped, alternating, medians of --repeats; writes results/lubrication/cost_floor.csv.

usage: scripts/lubrication_error_vs_cost.py [--grains build/app/grains] [--quick] [--implicit-only] [--log-terms]
       taskset -c 0 scripts/lubrication_error_vs_cost.py --scaling [--repeats 3]
       taskset -c 1 scripts/lubrication_error_vs_cost.py --floor [--repeats 3]"""
import argparse, copy, csv, json, os, statistics, subprocess, sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

BASE = {
    "particles": {"count": 500, "radii": [1.0, 1.4], "number_fractions": [0.5, 0.5], "seed": 21},
    "contact": {"stiffness": 1.0, "friction": 0.5, "restitution": 0.5},
    "protocol": {"type": "fixed_volume", "phi": 0.55, "shear_rate": 0.01},
    "lubrication": {"viscosity": 1.0},
    "run": {"dt": 0.01, "transient_strain": 0.3, "measure_strain": 1.5, "sample_every_strain": 0.005},
}

# The solver settings that were the defaults before the cost work of issue 7.
PREVIOUS = {"implicit_solve": "each_half_kick", "preconditioner": "gauss_seidel", "tolerance": 1e-3}
# Beyond the dry dt (0.08, 0.04, 0.02) as well as below it: the packing does not depend on the
# run's dt, so every row of a case starts from the same state.
LARGE_DT = [("implicit", 0.08), ("implicit", 0.04), ("implicit", 0.02)]
IMPLICIT = LARGE_DT + [("implicit", 0.01), ("implicit previous", 0.01), ("implicit", 0.005), ("implicit", 0.0025),
                       ("implicit", 0.00125)]

CASES = [  # (label, protocol, viscosity, schemes)
    ("phi 0.55 eta 1", {"type": "fixed_volume", "phi": 0.55, "shear_rate": 0.01}, 1.0,
     IMPLICIT + [("explicit", 2e-4), ("explicit", 1e-4)]),
    ("phi 0.58 eta 1", {"type": "fixed_volume", "phi": 0.58, "shear_rate": 0.01}, 1.0,
     IMPLICIT + [("explicit", 2e-4), ("explicit", 1e-4)]),
    ("phi 0.55 eta 10", {"type": "fixed_volume", "phi": 0.55, "shear_rate": 0.01}, 10.0,
     IMPLICIT + [("explicit", 2e-5)]),
    ("Syy 0.05 eta 1", {"type": "fixed_normal_stress", "sigma_yy": 0.05, "shear_rate": 0.01, "controller": "paper", "gain": 0.5,
                        "startup_gain": 0.5, "start_phi": 0.55}, 1.0,
     IMPLICIT[:7] + [("explicit", 2e-4)]),
]

# --log-terms: the optional log-order terms on and off, both schemes.
LOG_CASES = [
    ("phi 0.58 eta 1", {"type": "fixed_volume", "phi": 0.58, "shear_rate": 0.01}, 1.0,
     [("implicit log", 0.01), ("implicit log", 0.005), ("explicit log", 2e-4), ("implicit", 0.01),
      ("explicit", 2e-4)]),
]


def lubrication_block(scheme, eta):
    """The scene's lubrication object for a row's scheme label."""
    block = {'viscosity': eta, 'scheme': scheme.split()[0]}
    if scheme.endswith('previous'):
        block.update(PREVIOUS)
    if scheme.endswith('log'):
        block['log_terms'] = True
    return block


def run_steps_per_second(grains, d, scene):
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, 'scene.in.json'), 'w') as f:
        json.dump(scene, f)
    subprocess.run([grains, 'run', os.path.join(d, 'scene.in.json'), '--out', os.path.join(d, 'out'), '-q',
                    '--threads', '1'], capture_output=True, check=True)
    with open(os.path.join(d, 'out', 'summary.json')) as f:
        return json.load(f)


def finish_cost_table(rows, name):
    """The load at the end of a timing table, and its rows into results/lubrication/NAME."""
    print('load average at end: %s' % (' '.join('%.2f' % x for x in os.getloadavg())))
    os.makedirs(os.path.join(ROOT, 'results', 'lubrication'), exist_ok=True)
    with open(os.path.join(ROOT, 'results', 'lubrication', name), 'w', newline='') as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        w.writeheader()
        for r in rows:
            w.writerow(r)


def scaling(grains, work, repeats):
    """Cost of the implicit lubricated scene relative to the dry one at equal N, and its growth
    with N: steps/s of the stepping alone (preparation excluded) over a short window; dry, wet
    (scene defaults) and wet with the previous solver settings run back to back, repeated,
    medians. The ratio of each repeat is taken within the repeat (same machine load). Measured
    strain 0.4, 0.1, 0.1 at N = 500, 2000, 8000."""
    print('load average at start: %s' % (' '.join('%.2f' % x for x in os.getloadavg())))
    print('\n| N | dry steps/s | wet steps/s | wet / dry | wet ns per particle-step | CG it. per solve | '
          'previous wet steps/s | previous wet / dry | previous CG it. per half step |')
    print('|---|---|---|---|---|---|---|---|---|')
    rows = []
    for n in (500, 2000, 8000):
        dry, wet, prev, r_wet, r_prev, it_wet, it_prev = [], [], [], [], [], [], []
        for rep in range(repeats):
            res = {}
            for kind in ('dry', 'wet', 'previous'):
                s = copy.deepcopy(BASE)
                s['particles']['count'] = n
                s['protocol'] = {"type": "fixed_volume", "phi": 0.58, "shear_rate": 0.01}
                # At least ~2000 measured steps of the dry scene at small N (its steps are short).
                s['run'].update({"transient_strain": 0.05, "measure_strain": 0.1 * max(1, 2000 // n),
                                 "sample_every_strain": 0.01})
                if kind == 'dry':
                    del s['lubrication']
                else:
                    s['lubrication'] = lubrication_block('implicit' if kind == 'wet' else 'implicit previous', 1.0)
                res[kind] = run_steps_per_second(grains, os.path.join(work, 'scaling_%d_%s' % (n, kind)), s)
            dry.append(res['dry']['steps_per_second'])
            wet.append(res['wet']['steps_per_second'])
            prev.append(res['previous']['steps_per_second'])
            r_wet.append(dry[-1] / wet[-1])
            r_prev.append(dry[-1] / prev[-1])
            it_wet.append(res['wet']['lubrication']['solver_iterations_mean'])
            it_prev.append(res['previous']['lubrication']['solver_iterations_mean'])
        med = statistics.median
        row = {'N': n, 'dry': med(dry), 'wet': med(wet), 'ratio': med(r_wet), 'ns': 1e9 / (med(wet) * n),
               'it': med(it_wet), 'prev': med(prev), 'ratio_prev': med(r_prev), 'it_prev': med(it_prev)}
        rows.append(row)
        print('| %d | %.0f | %.0f | %.2f | %.0f | %.1f | %.0f | %.2f | %.1f |' % (
            n, row['dry'], row['wet'], row['ratio'], row['ns'], row['it'], row['prev'], row['ratio_prev'],
            row['it_prev']), flush=True)
    finish_cost_table(rows, 'cost_vs_dry.csv')


def floor(bench, work, repeats):
    """What the wet step costs with the squeeze solve capped at a few CG iterations, against the
    dry step: the part of the wet/dry ratio that no solver with that many iterations removes."""
    os.makedirs(work, exist_ok=True)
    print('load average at start: %s' % (' '.join('%.2f' % x for x in os.getloadavg())))
    scenes = {}
    for kind in ('dry', 'wet'):
        s = copy.deepcopy(BASE)
        s['particles']['count'] = 2000
        s['protocol'] = {"type": "fixed_volume", "phi": 0.58, "shear_rate": 0.01}
        s['run'].update({"transient_strain": 0.05, "measure_strain": 0.1, "sample_every_strain": 0.01})
        if kind == 'dry':
            del s['lubrication']
        else:
            s['lubrication'] = lubrication_block('implicit', 1.0)
        path = os.path.join(work, 'floor_%s.json' % kind)
        with open(path, 'w') as f:
            json.dump(s, f)
        state = os.path.join(work, 'floor_%s.state' % kind)
        subprocess.run([bench, 'prepare', path, state, '--strain', '1.0'], capture_output=True, check=True)
        scenes[kind] = (path, state)
    caps = [1, 2, 4, 0]  # 0: uncapped (the scene's tolerance)
    runs = {('dry', 0): []}
    runs.update({('wet', c): [] for c in caps})
    its = {c: [] for c in caps}
    for rep in range(repeats):
        for kind, cap in [('dry', 0)] + [('wet', c) for c in caps]:
            path, state = scenes[kind]
            cmd = [bench, 'time', path, state, '--steps', '3000']
            if cap:
                cmd += ['--cg-iterations', str(cap)]
            out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
            d = json.loads(out.strip().splitlines()[-1])
            runs[(kind, cap)].append(d['steps_per_second'])
            if kind == 'wet':
                its[cap].append(d['cg_iterations_per_solve'])
    med = statistics.median
    dry = med(runs[('dry', 0)])
    print('\n| wet solve | CG it. per solve | wet steps/s | dry steps/s | wet / dry per step (median of per-repeat ratios) |')
    print('|---|---|---|---|---|')
    rows = []
    for cap in caps:
        ratios = [d / w for d, w in zip(runs[('dry', 0)], runs[('wet', cap)])]
        row = {'cap': cap or 'none', 'iterations': med(its[cap]), 'wet': med(runs[('wet', cap)]), 'dry': dry,
               'ratio': med(ratios)}
        rows.append(row)
        print('| %s | %.2f | %.0f | %.0f | %.2f |' % ('at most %d it.' % cap if cap else 'converged (tolerance 1e-2)',
                                                     row['iterations'], row['wet'], dry, row['ratio']), flush=True)
    finish_cost_table(rows, 'cost_floor.csv')


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--grains', default=os.path.join(ROOT, 'build', 'app', 'grains'))
    ap.add_argument('--work', default='/tmp/grains_lubrication_cost')
    ap.add_argument('--quick', action='store_true', help='shorter windows')
    ap.add_argument('--scaling', action='store_true', help='only the cost against the dry scene and against N')
    ap.add_argument('--floor', action='store_true', help='only the wet step with the solve capped at 1, 2, 4 iterations')
    ap.add_argument('--bench', default=os.path.join(ROOT, 'build', 'bench', 'grains_bench'))
    ap.add_argument('--repeats', type=int, default=3, help='--scaling: runs of each kind (medians)')
    ap.add_argument('--implicit-only', action='store_true',
                    help='rerun the implicit rows only, keep the explicit rows of the existing CSV')
    ap.add_argument('--log-terms', action='store_true',
                    help='the log-order terms on and off (results/lubrication/log_terms.csv)')
    a = ap.parse_args()
    if a.scaling:
        scaling(a.grains, a.work, a.repeats)
        return
    if a.floor:
        floor(a.bench, a.work, a.repeats)
        return
    csv_path = os.path.join(ROOT, 'results', 'lubrication', 'log_terms.csv' if a.log_terms else 'error_vs_cost.csv')
    kept = {}
    if a.implicit_only:
        with open(csv_path) as f:
            for r in csv.DictReader(f):
                if r['scheme'] == 'explicit':
                    kept[(r['case'], float(r['dt']))] = {k: (v if k in ('case', 'scheme', 'outcome') else
                                                            float(v) if v not in ('', None) else v)
                                                         for k, v in r.items()}
    rows = []
    for label, proto, eta, schemes in (LOG_CASES if a.log_terms else CASES):
        for scheme, dt in schemes:
            if a.implicit_only and scheme == 'explicit':
                if (label, dt) in kept:
                    rows.append(kept[(label, dt)])
                continue
            s = copy.deepcopy(BASE)
            s['protocol'] = proto
            s['lubrication'] = lubrication_block(scheme, eta)
            s['run']['dt'] = dt
            if a.quick:
                s['run']['transient_strain'], s['run']['measure_strain'] = 0.1, 0.3
            if dt < 1e-4:  # the explicit reference at high viscosity: a shorter window
                s['run']['transient_strain'], s['run']['measure_strain'] = 0.1, 0.3
            name = '%s_%s_%g' % (label.replace(' ', '_'), scheme.replace(' ', '_'), dt)
            d = os.path.join(a.work, name)
            os.makedirs(d, exist_ok=True)
            with open(os.path.join(d, 'scene.in.json'), 'w') as f:
                json.dump(s, f, indent=1)
            r = subprocess.run([a.grains, 'run', os.path.join(d, 'scene.in.json'), '--out', os.path.join(d, 'out'),
                                '-q', '--threads', '1'], capture_output=True, text=True)
            if r.returncode != 0:
                rows.append({'case': label, 'scheme': scheme, 'dt': dt, 'outcome': 'rc %d: %s' % (r.returncode, r.stderr.strip()[:160])})
                print(rows[-1], file=sys.stderr)
                continue
            with open(os.path.join(d, 'out', 'summary.json')) as f:
                m = json.load(f)
            row = {'case': label, 'scheme': scheme, 'dt': dt, 'outcome': m['outcome'],
                   'sigma_xy': m['sigma_xy']['mean'], 'sigma_xy_err': m['sigma_xy']['stderr'],
                   'sigma_yy': m['sigma_yy']['mean'], 'sigma_yy_err': m['sigma_yy']['stderr'],
                   'phi': m['phi']['mean'], 'phi_err': m['phi']['stderr'],
                   'mu': m['mu']['mean'], 'mu_err': m['mu']['stderr'],
                   'J': m['viscous_number']['mean'], 'St': m['stokes_number']['mean'],
                   'cpu_seconds': m['cpu_seconds'], 'steps_per_second': m['steps_per_second'],
                   'cg_iterations': m['lubrication'].get('solver_iterations_mean',
                                                          m['lubrication']['solver_iterations_last_step'])}
            rows.append(row)
            print(name, json.dumps(row), file=sys.stderr)
    os.makedirs(os.path.join(ROOT, 'results', 'lubrication'), exist_ok=True)
    keys = ['case', 'scheme', 'dt', 'outcome', 'sigma_xy', 'sigma_xy_err', 'sigma_yy', 'sigma_yy_err', 'phi',
            'phi_err', 'mu', 'mu_err', 'J', 'St', 'cpu_seconds', 'steps_per_second', 'cg_iterations']
    with open(csv_path, 'w', newline='') as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow(r)
    print('| case | scheme | dt | Sigma_xy | Sigma_yy | phi | CPU s | steps/s | CG it. |')
    print('|---|---|---|---|---|---|---|---|---|')
    for r in rows:
        if 'sigma_xy' not in r:
            print('| %s | %s | %g | %s | | | | | |' % (r['case'], r['scheme'], r['dt'], r['outcome']))
            continue
        print('| %s | %s | %g | %.4g +- %.2g | %.4g +- %.2g | %.4f +- %.4f | %.1f | %.0f | %.3g |' % (
            r['case'], r['scheme'], r['dt'], r['sigma_xy'], r['sigma_xy_err'], r['sigma_yy'], r['sigma_yy_err'],
            r['phi'], r['phi_err'], r['cpu_seconds'], r['steps_per_second'], float(r['cg_iterations'])))


if __name__ == '__main__':
    main()
