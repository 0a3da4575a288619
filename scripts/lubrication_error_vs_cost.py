#!/usr/bin/env python3
"""Error against run time for the lubrication schemes (issue 7): steady Sigma_xy and Sigma_yy
with their standard errors, and the CPU seconds they cost, for the implicit scheme at the dry
dt and below, and the explicit scheme below its stability limit; wet scenes at phi = 0.55 and
0.58 (fixed volume) and one fixed-Sigma_yy scene (mu(J), phi(J)). Prints a Markdown table and
writes results/lubrication/error_vs_cost.csv.

usage: scripts/lubrication_error_vs_cost.py [--grains build/app/grains] [--quick]"""
import argparse, copy, csv, json, os, subprocess, sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

BASE = {
    "particles": {"count": 500, "radii": [1.0, 1.4], "number_fractions": [0.5, 0.5], "seed": 21},
    "contact": {"stiffness": 1.0, "friction": 0.5, "restitution": 0.5},
    "protocol": {"type": "fixed_volume", "phi": 0.55, "shear_rate": 0.01},
    "lubrication": {"viscosity": 1.0},
    "run": {"dt": 0.01, "transient_strain": 0.3, "measure_strain": 1.5, "sample_every_strain": 0.005},
}

CASES = [  # (label, protocol, viscosity, schemes)
    ("phi 0.55 eta 1", {"type": "fixed_volume", "phi": 0.55, "shear_rate": 0.01}, 1.0,
     [("implicit", 0.01), ("implicit", 0.005), ("implicit", 0.0025), ("implicit", 0.00125),
      ("explicit", 2e-4), ("explicit", 1e-4)]),
    ("phi 0.58 eta 1", {"type": "fixed_volume", "phi": 0.58, "shear_rate": 0.01}, 1.0,
     [("implicit", 0.01), ("implicit", 0.005), ("implicit", 0.0025), ("implicit", 0.00125),
      ("explicit", 2e-4), ("explicit", 1e-4)]),
    ("phi 0.55 eta 10", {"type": "fixed_volume", "phi": 0.55, "shear_rate": 0.01}, 10.0,
     [("implicit", 0.01), ("implicit", 0.005), ("implicit", 0.0025), ("implicit", 0.00125),
      ("explicit", 2e-5)]),
    ("Syy 0.05 eta 1", {"type": "fixed_normal_stress", "sigma_yy": 0.05, "shear_rate": 0.01, "gain": 0.5,
                        "startup_gain": 0.5, "start_phi": 0.55}, 1.0,
     [("implicit", 0.01), ("implicit", 0.005), ("implicit", 0.0025), ("explicit", 2e-4)]),
]


def scaling(grains, work):
    """Cost of the implicit lubricated scene relative to the dry one at equal N, and its growth
    with N: steps/s of the stepping alone (preparation excluded) over a short window."""
    print('\n| N | dry steps/s | wet (eta = 1, implicit, dt = 0.01) steps/s | wet / dry cost | wet ns per particle-step | CG it. |')
    print('|---|---|---|---|---|---|')
    for n in (500, 2000, 8000):
        res = {}
        for wet in (False, True):
            s = copy.deepcopy(BASE)
            s['particles']['count'] = n
            s['protocol'] = {"type": "fixed_volume", "phi": 0.58, "shear_rate": 0.01}
            s['run'].update({"transient_strain": 0.05, "measure_strain": 0.1, "sample_every_strain": 0.01})
            if wet:
                s['lubrication'] = {'viscosity': 1.0}
            else:
                del s['lubrication']
            d = os.path.join(work, 'scaling_%d_%s' % (n, 'wet' if wet else 'dry'))
            os.makedirs(d, exist_ok=True)
            with open(os.path.join(d, 'scene.in.json'), 'w') as f:
                json.dump(s, f)
            subprocess.run([grains, 'run', os.path.join(d, 'scene.in.json'), '--out', os.path.join(d, 'out'), '-q',
                            '--threads', '1'], capture_output=True, check=True)
            with open(os.path.join(d, 'out', 'summary.json')) as f:
                res[wet] = json.load(f)
        dry, wet = res[False]['steps_per_second'], res[True]['steps_per_second']
        print('| %d | %.0f | %.0f | %.2f | %.0f | %s |' % (n, dry, wet, dry / wet, 1e9 / (wet * n),
                                                        res[True]['lubrication']['solver_iterations_last_step']))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--grains', default=os.path.join(ROOT, 'build', 'app', 'grains'))
    ap.add_argument('--work', default='/tmp/grains_lubrication_cost')
    ap.add_argument('--quick', action='store_true', help='shorter windows')
    ap.add_argument('--scaling', action='store_true', help='only the cost against the dry scene and against N')
    a = ap.parse_args()
    if a.scaling:
        scaling(a.grains, a.work)
        return
    rows = []
    for label, proto, eta, schemes in CASES:
        for scheme, dt in schemes:
            s = copy.deepcopy(BASE)
            s['protocol'] = proto
            s['lubrication'] = {'viscosity': eta, 'scheme': scheme}
            s['run']['dt'] = dt
            if a.quick:
                s['run']['transient_strain'], s['run']['measure_strain'] = 0.1, 0.3
            if dt < 1e-4:  # the explicit reference at high viscosity: a shorter window
                s['run']['transient_strain'], s['run']['measure_strain'] = 0.1, 0.3
            name = '%s_%s_%g' % (label.replace(' ', '_'), scheme, dt)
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
                   'cg_iterations': m['lubrication']['solver_iterations_last_step']}
            rows.append(row)
            print(name, json.dumps(row), file=sys.stderr)
    os.makedirs(os.path.join(ROOT, 'results', 'lubrication'), exist_ok=True)
    keys = ['case', 'scheme', 'dt', 'outcome', 'sigma_xy', 'sigma_xy_err', 'sigma_yy', 'sigma_yy_err', 'phi',
            'phi_err', 'mu', 'mu_err', 'J', 'St', 'cpu_seconds', 'steps_per_second', 'cg_iterations']
    with open(os.path.join(ROOT, 'results', 'lubrication', 'error_vs_cost.csv'), 'w', newline='') as f:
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
        print('| %s | %s | %g | %.4g +- %.2g | %.4g +- %.2g | %.4f +- %.4f | %.1f | %.0f | %s |' % (
            r['case'], r['scheme'], r['dt'], r['sigma_xy'], r['sigma_xy_err'], r['sigma_yy'], r['sigma_yy_err'],
            r['phi'], r['phi_err'], r['cpu_seconds'], r['steps_per_second'], r['cg_iterations']))


if __name__ == '__main__':
    main()
