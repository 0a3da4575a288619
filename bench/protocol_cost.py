#!/usr/bin/env python3
"""Fixed Sigma_yy against fixed volume, steps per second side by side (issue 14, item 3).

N = 2000, gdot_d = 1e-3, one thread on one core (taskset -c 0): a fixed-volume state at
phi = 0.60 and a fixed-normal-stress state at Sigma_yy = 4e-3 (phi ~ 0.60 at this rate), each
prepared by `grains_bench prepare` (packing, then 0.5 strain of shear; the controller's start-up
happens there), then timed by `grains_bench time` alternately, --repeats times: the fixed-Sigma_yy
state with the default (relative) controller and with the paper's every-step law, at the paper's
dt = 0.01 and at the chosen default dt. Prints medians and the ratios fixed Sigma_yy / fixed volume
(median of the per-repeat ratios). Not a test: a measurement. Python 3 standard library only.

  bench/protocol_cost.py [--out DIR] [--build DIR] [--repeats 5] [--steps 20000]"""
import argparse, json, os, statistics, subprocess, sys

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def scene(protocol, dt):
    s = {"particles": {"count": 2000, "radii": [1.0, 1.4], "number_fractions": [0.5, 0.5], "seed": 7},
         "contact": {"stiffness": 1.0, "friction": 0.5, "restitution": 0.5},
         "protocol": protocol,
         "run": {"transient_strain": 1.0, "measure_strain": 4.0, "sample_every_strain": 0.01}, "threads": 1}
    if dt:
        s["run"]["dt"] = dt
    return s


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="/tmp/grains-protocol-cost")
    ap.add_argument("--build", default=os.path.join(REPO, "build"))
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--steps", type=int, default=20000)
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    bench = os.path.join(a.build, "bench", "grains_bench")
    fv = {"type": "fixed_volume", "phi": 0.60, "shear_rate": 1e-3}
    fns = {"type": "fixed_normal_stress", "sigma_yy": 4e-3, "shear_rate": 1e-3, "start_phi": 0.60}
    paper = dict(fns, controller="paper", gain=2.0)
    variants = []
    for dt, tag in [(0.01, "dt0.01"), (None, "default_dt")]:
        variants += [(f"fixed_volume {tag}", scene(fv, dt)), (f"fixed_normal_stress relative {tag}", scene(fns, dt)),
                     (f"fixed_normal_stress paper {tag}", scene(paper, dt))]
    paths = {}
    for name, s in variants:
        p = os.path.join(a.out, name.replace(" ", "_"))
        json.dump(s, open(p + ".json", "w"))
        if not os.path.exists(p + ".state"):
            subprocess.run(["taskset", "-c", "0", bench, "prepare", p + ".json", p + ".state"], check=True,
                           stdout=subprocess.DEVNULL)
        paths[name] = p
    rates = {name: [] for name, _ in variants}
    for rep in range(a.repeats):
        for name, _ in variants:
            p = paths[name]
            out = subprocess.run(["taskset", "-c", "0", bench, "time", p + ".json", p + ".state", "--steps", str(a.steps)],
                                 check=True, capture_output=True, text=True).stdout
            rates[name].append(json.loads(out.splitlines()[-1])["steps_per_second"])
    print("| variant | median steps/s | / fixed volume (median of per-repeat ratios) |")
    print("|---|---|---|")
    result = {}
    for name, _ in variants:
        tag = name.split()[-1]
        ref = rates[f"fixed_volume {tag}"]
        ratio = statistics.median(x / y for x, y in zip(rates[name], ref))
        result[name] = {"steps_per_second": rates[name], "median": statistics.median(rates[name]), "ratio": ratio}
        print(f"| {name} | {statistics.median(rates[name]):.0f} | {ratio:.3f} |")
    json.dump(result, open(os.path.join(a.out, "protocol_cost.json"), "w"), indent=2)


if __name__ == "__main__":
    sys.exit(main())
