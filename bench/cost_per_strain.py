#!/usr/bin/env python3
"""CPU seconds per strain unit at equal error bar: grains at its defaults against LAMMPS at the
paper's dt = 0.01 (issue 14, item 5). Not a test: a measurement (needs `apt-get install lammps`).

For each case both codes shear N = 2000 frictional spheres for `--strain` units after a 1-strain
transient, on one core (taskset -c 0), one after the other:
  fixed_volume        phi = 0.60, gdot_d = 1e-3: grains `grains run` without run.dt (its chosen
                      dt), and at dt = 0.01; LAMMPS in.shear (pair granular) at dt = 0.01.
  fixed_normal_stress Sigma_yy = 1.6e-3, gdot_d = 1e-4 (--all): grains at its defaults; LAMMPS
                      in.pcontrol (the paper's V feedback, alpha = --lammps-gain) from an in.shear
                      restart, dt = 0.01.
Each run gives CPU seconds per strain unit c (the shear only: grains excludes its packing,
LAMMPS its compression) and the error bar s of one strain unit (the run's block-averaging
standard error x sqrt(measured strain)). The CPU to reach a relative error e is c (s/e)^2; the
ratio of those is the headline: LAMMPS CPU / grains CPU at equal error, for Sigma_xy (fixed
volume) or mu (fixed Sigma_yy), beside the plain per-strain ratio.

  bench/cost_per_strain.py [--out DIR] [--build DIR] [--strain 3] [--all] [--reuse]
Writes OUT/cost_per_strain.json and prints a Markdown table. Python 3 standard library only."""
import argparse, json, math, os, re, shutil, subprocess, sys, time

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def scene(protocol, dt=None, strain=3.0):
    s = {"particles": {"count": 2000, "radii": [1.0, 1.4], "number_fractions": [0.5, 0.5], "seed": 7},
         "contact": {"stiffness": 1.0, "friction": 0.5, "restitution": 0.5},
         "protocol": protocol,
         "run": {"transient_strain": 1.0, "measure_strain": strain, "sample_every_strain": 0.01}}
    if dt:
        s["run"]["dt"] = dt
    return s


def cpu_of(cmd, cwd=None):
    """Runs cmd; returns (stdout, child CPU seconds)."""
    t0 = os.times()
    p = subprocess.run(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    t1 = os.times()
    if p.returncode != 0:
        sys.exit("failed (%d): %s\n%s" % (p.returncode, " ".join(cmd), p.stdout[-3000:]))
    return p.stdout, (t1.children_user - t0.children_user) + (t1.children_system - t0.children_system)


def grains_run(a, name, s, quantity):
    d = os.path.join(a.out, name)
    if not (a.reuse and os.path.exists(os.path.join(d, "summary.json"))):
        shutil.rmtree(d, ignore_errors=True)
        os.makedirs(d)
        path = os.path.join(d, "scene.in.json")
        json.dump(s, open(path, "w"))
        cpu_of(["taskset", "-c", "0", os.path.join(a.build, "app", "grains"), "run", path, "-q", "-o", d])
    sm = json.load(open(os.path.join(d, "summary.json")))
    shear_cpu = sm["cpu_seconds"] - sm["prepare_wall_seconds"]
    q = sm[quantity]
    return {"code": "grains", "run": name, "dt": sm["time_step"]["dt"], "dt_source": sm["time_step"]["source"],
            "cpu_per_strain": shear_cpu / sm["strain"], "mean": q["mean"],
            "unit_strain_error": q["stderr"] * math.sqrt(sm["measured_strain"]) / abs(q["mean"]),
            "measured_strain": sm["measured_strain"], "steps_per_second": sm["steps_per_second"]}


def block_stderr(x):
    """Largest standard error over blockings with >= 8 blocks (conservative, as analyze.py)."""
    best, b = 0.0, 1
    while len(x) // b >= 8:
        nb = len(x) // b
        bm = [sum(x[i * b:(i + 1) * b]) / b for i in range(nb)]
        m = sum(bm) / nb
        best = max(best, math.sqrt(sum((y - m) ** 2 for y in bm) / (nb - 1) / nb))
        b *= 2
    return best


def lammps_series(path, column, gmin):
    cols, rows = None, []
    for line in open(path):
        if line.startswith("# TimeStep"):
            cols = line[2:].split()
            continue
        if line.startswith("#") or not line.strip():
            continue
        rows.append([float(v) for v in line.split()])
    ic = {c: i for i, c in enumerate(cols)}
    sel = [r for r in rows if r[ic["v_strn"]] >= gmin]
    if column == "mu":
        return [r[ic["v_Sxy"]] / r[ic["v_Syy"]] for r in sel], sel[-1][ic["v_strn"]] - sel[0][ic["v_strn"]]
    return [r[ic["v_" + column]] for r in sel], sel[-1][ic["v_strn"]] - sel[0][ic["v_strn"]]


def loop_times(text):
    """CPU seconds of each run: its loop (wall) time times the CPU use LAMMPS reports for it, so
    that a busy machine does not count against LAMMPS."""
    loops = [float(x) for x in re.findall(r"Loop time of ([0-9.eE+-]+) on", text)]
    use = [float(x) / 100 for x in re.findall(r"([0-9.]+)% CPU use", text)]
    use += [1.0] * (len(loops) - len(use))
    return [t * u for t, u in zip(loops, use)]


def lammps_fixed_volume(a, lmp, strain):
    d = os.path.join(a.out, "lammps")
    if a.reuse and os.path.exists(os.path.join(d, "log.p060cps")):
        out = open(os.path.join(d, "log.p060cps")).read()
    else:
        out, _ = cpu_of(["taskset", "-c", "0", lmp, "-in", "in.shear", "-var", "phi", "0.60", "-var", "gdot", "1e-3",
                         "-var", "strain", str(1.0 + strain), "-var", "tag", "p060cps", "-log", "log.p060cps"], cwd=d)
    shear_seconds = loop_times(out)[-1]  # the last run is the shear (the earlier ones compress)
    x, span = lammps_series(os.path.join(d, "stress_p060cps.dat"), "Sxy", 1.0)
    m = sum(x) / len(x)
    return {"code": "lammps", "run": "fixed_volume dt 0.01", "dt": 0.01, "cpu_per_strain": shear_seconds / (1.0 + strain),
            "mean": m, "unit_strain_error": block_stderr(x) * math.sqrt(span) / abs(m), "measured_strain": span}


def lammps_fixed_normal_stress(a, lmp, strain):
    d = os.path.join(a.out, "lammps")
    # A restart at the state's phi (in.shear at gdot 1e-4 for a short strain), then the feedback.
    cpu_of(["taskset", "-c", "0", lmp, "-in", "in.shear", "-var", "phi", "0.59", "-var", "gdot", "1e-4", "-var", "strain",
            "0.05", "-var", "tag", "p059r", "-log", "log.p059r"], cwd=d)
    out, _ = cpu_of(["taskset", "-c", "0", lmp, "-in", "in.pcontrol", "-var", "from", "p059r", "-var", "kV",
                     str(a.lammps_gain), "-var", "Ssp", "1.6e-3", "-var", "gdot", "1e-4", "-var", "strain",
                     str(1.0 + strain), "-var", "tag", "pc16", "-log", "log.pc16"], cwd=d)
    x, span = lammps_series(os.path.join(d, "stress_pc16.dat"), "mu", 1.0)
    m = sum(x) / len(x)
    return {"code": "lammps", "run": "fixed_normal_stress dt 0.01", "dt": 0.01,
            "cpu_per_strain": loop_times(out)[-1] / (1.0 + strain), "mean": m,
            "unit_strain_error": block_stderr(x) * math.sqrt(span) / abs(m), "measured_strain": span}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="/tmp/grains-cost-per-strain")
    ap.add_argument("--build", default=os.path.join(REPO, "build"))
    ap.add_argument("--lammps", default=os.path.join(REPO, "..", "shared", "lammps"))
    ap.add_argument("--strain", type=float, default=3.0, help="measured strain after a 1-strain transient")
    ap.add_argument("--all", action="store_true", help="also fixed Sigma_yy = 1.6e-3 at gdot_d = 1e-4 (LAMMPS: ~10 min a strain unit)")
    ap.add_argument("--reuse", action="store_true", help="take the runs already in OUT instead of running them again")
    ap.add_argument("--lammps-gain", type=float, default=0.1, help="alpha of in.pcontrol (the paper's 0.1)")
    a = ap.parse_args()
    os.makedirs(os.path.join(a.out, "lammps"), exist_ok=True)
    lmp = shutil.which("lmp")
    if not lmp:
        sys.exit("no lmp on PATH: apt-get install lammps")
    for f in os.listdir(a.lammps):
        shutil.copyfile(os.path.join(a.lammps, f), os.path.join(a.out, "lammps", f))
    rows = []
    fv = {"type": "fixed_volume", "phi": 0.60, "shear_rate": 1e-3}
    rows.append(("fixed_volume phi 0.60 gdot 1e-3", "sigma_xy", [
        grains_run(a, "fv_default", scene(fv, None, a.strain), "sigma_xy"),
        grains_run(a, "fv_dt001", scene(fv, 0.01, a.strain), "sigma_xy"),
        lammps_fixed_volume(a, lmp, a.strain)]))
    if a.all:
        fns = {"type": "fixed_normal_stress", "sigma_yy": 1.6e-3, "shear_rate": 1e-4}
        rows.append(("fixed_normal_stress Sigma_yy 1.6e-3 gdot 1e-4", "mu", [
            grains_run(a, "fns_default", scene(fns, None, a.strain), "mu"),
            lammps_fixed_normal_stress(a, lmp, a.strain)]))
    print("| case | code | dt | CPU s / strain | mean | relative error of 1 strain unit | CPU s to 1% error | "
          "LAMMPS / this, per strain | LAMMPS / this, at equal error |")
    print("|---|---|---|---|---|---|---|---|---|")
    summary = []
    for case, q, runs in rows:
        ref = [r for r in runs if r["code"] == "lammps"][0]
        for r in runs:
            r["cpu_to_1pc"] = r["cpu_per_strain"] * (r["unit_strain_error"] / 0.01) ** 2
        for r in runs:
            r["ratio_per_strain"] = ref["cpu_per_strain"] / r["cpu_per_strain"]
            r["ratio_equal_error"] = ref["cpu_to_1pc"] / r["cpu_to_1pc"]
            r["case"], r["quantity"] = case, q
            summary.append(r)
            print(f"| {case} ({q}) | {r['code']} {r.get('dt_source', '')} | {r['dt']:g} | {r['cpu_per_strain']:.2f} | "
                  f"{r['mean']:.5g} | {r['unit_strain_error']:.3f} | {r['cpu_to_1pc']:.1f} | {r['ratio_per_strain']:.1f} | "
                  f"{r['ratio_equal_error']:.1f} |")
    json.dump(summary, open(os.path.join(a.out, "cost_per_strain.json"), "w"), indent=2)


if __name__ == "__main__":
    main()
