#!/usr/bin/env python3
"""Two grains executables side by side: steps/s of each on the same scenes, alternating within
every repeat, and the median of the per-repeat ratios NEW / OLD (a refactoring's "no loss beyond
noise" check; docs/performance.md "Refactorings against the previous engine").

  bench/compare_builds.py OLD NEW [--repeats R] [--particles N] [--strain S] [--out DIR]

Scenes: N (default 2000) frictional spheres at phi = 0.58, gdot_d = 1e-3, one thread, the
engine's dt: fixed volume (the fused dry step) and fixed Sigma_yy (the controller every ~10th
step, the kick-ahead path between); S strain (default 0.05) measured after no transient. The
number is the summary's steps_per_second. Python 3 standard library only.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys


def scenes(n, strain):
    base = {"particles": {"count": n, "radii": [1.0, 1.4], "number_fractions": [0.5, 0.5], "seed": 7},
            "contact": {"stiffness": 1.0, "friction": 0.5, "restitution": 0.5},
            "protocol": {"type": "fixed_volume", "phi": 0.58, "shear_rate": 1e-3},
            "run": {"transient_strain": 0.0, "measure_strain": strain, "sample_every_strain": 0.01},
            "threads": 1}
    fns = json.loads(json.dumps(base))
    fns["protocol"] = {"type": "fixed_normal_stress", "sigma_yy": 1e-3, "shear_rate": 1e-3, "start_phi": 0.58}
    return {"fixed_volume": base, "fixed_normal_stress": fns}


def steps_per_second(exe, scene_file, out):
    subprocess.run([exe, "run", scene_file, "--out", out, "--quiet"], check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    with open(os.path.join(out, "summary.json")) as f:
        return json.load(f)["steps_per_second"]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("old")
    ap.add_argument("new")
    ap.add_argument("--repeats", type=int, default=8)
    ap.add_argument("--particles", type=int, default=2000)
    ap.add_argument("--strain", type=float, default=0.05)
    ap.add_argument("--out", default="/tmp/grains-compare")
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    files = {}
    for name, s in scenes(a.particles, a.strain).items():
        files[name] = os.path.join(a.out, name + ".json")
        with open(files[name], "w") as f:
            json.dump(s, f)
    for exe in (a.old, a.new):
        print(exe, subprocess.run([exe, "--version"], capture_output=True, text=True).stdout.strip(), flush=True)
    ratios = {name: [] for name in files}
    for rep in range(a.repeats):
        for name, path in files.items():
            order = (("old", a.old), ("new", a.new)) if rep % 2 == 0 else (("new", a.new), ("old", a.old))
            got = {}
            for label, exe in order:
                got[label] = steps_per_second(exe, path, os.path.join(a.out, f"{name}_{label}"))
            ratios[name].append(got["new"] / got["old"])
            print(f"repeat {rep + 1} {name}: old {got['old']:.0f} new {got['new']:.0f} steps/s, ratio {ratios[name][-1]:.3f}",
                  flush=True)
    for name, r in ratios.items():
        r = sorted(r)
        q = statistics.quantiles(r, n=4) if len(r) >= 2 else [r[0], r[0], r[0]]
        print(f"{name}: new/old steps/s median {statistics.median(r):.3f} (quartiles {q[0]:.3f} .. {q[2]:.3f}, {len(r)} pairs)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
