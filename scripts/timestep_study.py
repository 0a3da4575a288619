#!/usr/bin/env python3
"""The time-step study of issue 14: how far beyond the paper's dt = 0.01 the dry model stays
accurate, and what each dt costs per strain unit.

Two parts:
  collisions   one binary collision per radius pair (small-small, small-large, large-large) at
               each dt and impact speed, with `grains_bench collision`: e_n and e_t against dt
               (exact references: the dt -> 0 limit of the same code; the contact-law tests check
               that limit against analytic results). Writes results/timestep/collisions.csv.
  table        the sheared part, from the study's campaign store (campaigns/timestep_*.json, run
               with `grains campaign run`): for every state point and dt the ensemble mean of mu,
               phi, Sigma_xy, Sigma_yy, z over the seeds, its bias against the smallest dt of
               that point beside the combined error bar, the set point held, what drifts, and the
               CPU seconds per strain unit (the packing's preparation excluded). Also a weighted
               fit of each quantity linear in dt over all dts of a point (bias(dt) = c dt: the
               conservative form, since the integrator's error is O(dt^2) for the normal force
               and O(dt) at worst for the tangential history), whose value at the default dt has
               a far smaller error bar than any one run. The target resolution is one standard
               error of a 30-realisation x 10-strain ensemble, estimated from the runs'
               own error bars (s.e. x sqrt(measured strain / 10) / sqrt(30)).
               Fixed volume: P(Sigma_xy) per dt, the bistable point's histogram.
               Writes results/timestep/table.md, timestep.csv, histograms.csv and, with gnuplot,
               bias_vs_dt.png, cost_vs_dt.png, fixed_volume_histograms.png.

usage: scripts/timestep_study.py collisions [--bench build/bench/grains_bench]
       scripts/timestep_study.py table [--store results/timestep/timestep.sqlite]
The campaigns: grains campaign run campaigns/timestep_fixed_volume.json (and
timestep_fns_rate1e-3.json, _rate1e-4, _rate1e-5), all into results/timestep/timestep.sqlite."""
import argparse, csv, json, math, os, sqlite3, subprocess, sys, tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OUT = os.path.join(ROOT, "results", "timestep")
QUANTITIES = ["mu", "phi", "sigma_xy", "sigma_yy", "z"]
COLLISION_DTS = [0.001, 0.01, 0.02, 0.04655, 0.05, 0.0931, 0.15, 0.2, 0.3, 0.4]
IMPACT_SPEEDS = [0.001, 0.01, 0.1]


def collisions(args):
    scene = os.path.join(ROOT, "examples", "fixed_volume_phi058.json")
    rows = []
    for vn in IMPACT_SPEEDS:
        for dt in COLLISION_DTS:
            out = subprocess.run([args.bench, "collision", scene, "--dt", str(dt), "--vn", str(vn)],
                                 capture_output=True, text=True, check=True).stdout
            rows += [json.loads(line) for line in out.splitlines() if line.strip()]
    os.makedirs(OUT, exist_ok=True)
    keys = ["vn", "vt", "ri", "rj", "dt", "contact_time_over_dt", "phases", "e_n", "e_n_min", "e_n_max", "e_t", "e_t_min",
            "e_t_max", "contact_steps"]
    with open(os.path.join(OUT, "collisions.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    # Relative deviation from the dt -> 0 value of the same pair and speed.
    ref = {(r["vn"], r["ri"], r["rj"]): r for r in rows if r["dt"] == COLLISION_DTS[0]}
    lines = ["| impact speed | pair | dt | t_c/dt | e_n (mean over the contact's phase) | e_n / e_n(dt->0) - 1 | "
             "e_n range over phase | e_t | e_t / e_t(dt->0) - 1 | e_t range over phase |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        b = ref[(r["vn"], r["ri"], r["rj"])]
        lines.append(f"| {r['vn']:g} | {r['ri']:g}-{r['rj']:g} | {r['dt']:g} | {r['contact_time_over_dt']:.1f} | "
                     f"{r['e_n']:.4f} | {r['e_n'] / b['e_n'] - 1:+.4f} | {r['e_n_min']:.4f}-{r['e_n_max']:.4f} | "
                     f"{r['e_t']:.4f} | {r['e_t'] / b['e_t'] - 1:+.4f} | {r['e_t_min']:.4f}-{r['e_t_max']:.4f} |")
    text = "\n".join(["# Binary collisions against dt", "",
                      "Made by `scripts/timestep_study.py collisions` (`grains_bench collision`, 16 phases of the "
                      "contact's start within a step). Reference: dt = 0.001 (t_c/4656).", ""] + lines) + "\n"
    open(os.path.join(OUT, "collisions.md"), "w").write(text)
    print(text)


def open_store(path):
    if path.endswith(".xz"):
        tmp = tempfile.NamedTemporaryFile(suffix=".sqlite", delete=False)
        subprocess.run(["xz", "-dc", path], stdout=tmp, check=True)
        tmp.close()
        path = tmp.name
    return sqlite3.connect(path)


def point_key(scene):
    p = scene["protocol"]
    if p["type"] == "fixed_normal_stress":
        return ("fixed_normal_stress", "Sigma_yy", p["sigma_yy"], p["shear_rate"])
    return (p["type"], "phi", p.get("phi"), p.get("shear_rate"))


def ensemble(runs, q):
    """Mean over seeds; error: across seeds when there are 3 or more, else from the runs' own
    error bars (combined), whichever is larger."""
    means = [r[q]["mean"] for r in runs]
    n = len(means)
    m = sum(means) / n
    within = math.sqrt(sum(r[q]["stderr"] ** 2 for r in runs)) / n
    across = math.sqrt(sum((x - m) ** 2 for x in means) / (n - 1) / n) if n >= 3 else 0.0
    return m, max(within, across)


def linear_fit(xs, ys, es):
    """Weighted least squares y = a + c x: (a, c, se_a, se_c)."""
    w = [1 / e ** 2 for e in es]
    sw, sx, sy = sum(w), sum(wi * x for wi, x in zip(w, xs)), sum(wi * y for wi, y in zip(w, ys))
    sxx, sxy = sum(wi * x * x for wi, x in zip(w, xs)), sum(wi * x * y for wi, x, y in zip(w, xs, ys))
    d = sw * sxx - sx * sx
    c = (sw * sxy - sx * sy) / d
    a = (sy - c * sx) / sw
    chi2 = sum(wi * (y - a - c * x) ** 2 for wi, x, y in zip(w, xs, ys))
    scale = math.sqrt(max(1.0, chi2 / max(1, len(xs) - 2)))  # inflate by the misfit, never shrink
    return a, c, math.sqrt(sxx / d) * scale, math.sqrt(sw / d) * scale


def table(args):
    con = open_store(args.store)
    rows = con.execute("SELECT j.job_id, s.summary FROM job_summaries s JOIN jobs j USING (job_id) "
                       "WHERE j.state = 'done'").fetchall()
    points = {}
    for job_id, text in rows:
        s = json.loads(text)
        key = point_key(s["scene"])
        dt = s["scene"]["run"]["dt"]
        s["job_id"] = job_id
        points.setdefault(key, {}).setdefault(dt, []).append(s)
    ddt = args.default_dt
    out_rows, fits = [], []
    lines = []
    for key in sorted(points, key=lambda k: (k[0], k[2] or 0, k[3] or 0)):
        by_dt = points[key]
        dts = sorted(by_dt)
        ref_dt = dts[0]
        label = f"{key[0]} {key[1]} = {key[2]:g}; gdot_d = {key[3]:g}"
        lines.append(f"\n### {label}\n")
        lines.append(f"Reference: dt = {ref_dt:g} ({len(by_dt[ref_dt])} seed{'s' if len(by_dt[ref_dt]) > 1 else ''}). "
                     "Bias = value - reference, beside the combined error bar (sigma = its number of error bars). "
                     "Target: one standard error of a 30 x 10-strain ensemble.\n")
        head = "| dt | t_c/dt | seeds | strain | " + " | ".join(f"{q} (bias, sigma)" for q in QUANTITIES) + \
               " | Sigma_yy/SP - 1 | drifting | CPU s / strain |"
        lines.append(head)
        lines.append("|" + "---|" * (head.count("|") - 1))
        ref = {q: ensemble(by_dt[ref_dt], q) for q in QUANTITIES}
        target = {}
        for q in QUANTITIES:
            # per-run error at 10 strain, over 30 realisations
            vals = [r[q]["stderr"] * math.sqrt(r["measured_strain"] / 10.0) for d in dts for r in by_dt[d]
                    if r[q]["stderr"] > 0]
            target[q] = (sorted(vals)[len(vals) // 2] / math.sqrt(30)) if vals else float("nan")
        series = {q: ([], [], []) for q in QUANTITIES}
        for dt in dts:
            runs = by_dt[dt]
            tc_dt = runs[0]["time_step"]["contact_time_over_dt"] if "time_step" in runs[0] else 4.65587 / dt
            strain = sum(r["measured_strain"] for r in runs) / len(runs)
            cells = []
            rec = {"point": label, "dt": dt, "seeds": len(runs)}
            for q in QUANTITIES:
                m, e = ensemble(runs, q)
                series[q][0].append(dt)
                series[q][1].append(m)
                series[q][2].append(e if e > 0 else abs(m) * 1e-6 + 1e-300)
                if dt == ref_dt:
                    cells.append(f"{m:.5g} ± {e:.2g}")
                else:
                    b = m - ref[q][0]
                    be = math.hypot(e, ref[q][1])
                    cells.append(f"{b:+.2g} ± {be:.2g} ({b / be:+.1f})" if be > 0 else f"{b:+.2g}")
                    rec[f"{q}_bias"] = b
                    rec[f"{q}_bias_err"] = be
                rec[f"{q}_mean"], rec[f"{q}_err"] = m, e
            dev = [r["set_point"]["mean_relative_deviation"] for r in runs if r.get("set_point")]
            devs = f"{sum(dev) / len(dev):+.4f}" if dev else "—"
            drift = sorted({x for r in runs for x in r.get("drifting", []) if x in QUANTITIES + ["ly"]})
            cpu = [(r["cpu_seconds"] - r.get("prepare_wall_seconds", 0)) / max(1e-9, r["strain"]) for r in runs]
            cps = sum(cpu) / len(cpu)
            rec["cpu_per_strain"] = cps
            rec["tc_over_dt"] = tc_dt
            out_rows.append(rec)
            lines.append(f"| {dt:g} | {tc_dt:.1f} | {len(runs)} | {strain:.2g} | " + " | ".join(cells) +
                         f" | {devs} | {', '.join(drift) if drift else '—'} | {cps:.1f} |")
        lines.append("| target | | | 30 x 10 | " + " | ".join(f"{target[q]:.2g}" for q in QUANTITIES) + " | | | |")
        if len(dts) >= 3:
            lines.append("")
            lines.append(f"Linear fit over all dts, value(dt) = value(0) + c dt: the bias c dt against dt -> 0 at the "
                         f"default dt = {ddt:g} and at the paper's 0.01, in units of the target:\n")
            lines.append("| quantity | c (per unit dt) | c / its error | bias at default dt | / target | bias at dt = 0.01 | / target |")
            lines.append("|---|---|---|---|---|---|---|")
            for q in QUANTITIES:
                xs, ys, es = series[q]
                if max(ys) - min(ys) <= 1e-12 * max(1.0, abs(max(ys))):
                    continue  # imposed (phi at fixed volume)
                a, c, sa, sc = linear_fit(xs, ys, es)
                b, be = c * ddt, sc * ddt
                lines.append(f"| {q} | {c:+.3g} ± {sc:.2g} | {c / sc:+.1f} | {b:+.2g} ± {be:.2g} | {b / target[q]:+.2f} ± {be / target[q]:.2f} | "
                             f"{c * 0.01:+.2g} ± {sc * 0.01:.2g} | {c * 0.01 / target[q]:+.2f} |")
                fits.append({"point": label, "quantity": q, "c": c, "c_err": sc, "bias_at_default": b,
                             "bias_at_default_err": be, "target": target[q]})
    if fits:
        with open(os.path.join(OUT, "fits.csv"), "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(fits[0]))
            w.writeheader()
            w.writerows(fits)
    # Fixed volume: P(Sigma_xy) from the stored time series.
    hist_lines = []
    for key in points:
        if key[0] != "fixed_volume":
            continue
        for dt in sorted(points[key]):
            for r in points[key][dt]:
                xs = [x for (x,) in con.execute("SELECT sigma_xy FROM timeseries WHERE job_id = ? AND measured = 1",
                                                (r["job_id"],))]
                if not xs:
                    continue
                m = sum(xs) / len(xs)
                sd = math.sqrt(sum((x - m) ** 2 for x in xs) / max(1, len(xs) - 1))
                lo = sorted(xs)[len(xs) // 10]
                hi = sorted(xs)[9 * len(xs) // 10]
                frac_low = sum(1 for x in xs if x < 1e-4) / len(xs)
                hist_lines.append(f"| {dt:g} | {r['scene']['particles']['seed']} | {len(xs)} | {m:.3g} | {sd:.3g} | "
                                  f"{lo:.3g} | {hi:.3g} | {frac_low:.2f} |")
                with open(os.path.join(OUT, "histograms.csv"), "a") as f:
                    for x in xs:
                        f.write(f"{dt},{r['scene']['particles']['seed']},{x}\n")
    os.makedirs(OUT, exist_ok=True)
    with open(os.path.join(OUT, "timestep.csv"), "w", newline="") as f:
        keys = sorted({k for r in out_rows for k in r}, key=lambda k: (k != "point", k != "dt", k))
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(out_rows)
    text = ["# Time-step study: bias against dt and cost per strain unit", "",
            f"Made by `scripts/timestep_study.py table` from `{os.path.relpath(args.store, ROOT)}`.",
            f"Default dt of the engine: {ddt:g} (contact_time / 100)."] + lines
    if hist_lines:
        text += ["", "### Fixed volume: P(Sigma_xy) per dt (measured samples)", "",
                 "| dt | seed | samples | mean | sd | 10% | 90% | fraction below 1e-4 |", "|---|---|---|---|---|---|---|---|"]
        text += hist_lines
    open(os.path.join(OUT, "table.md"), "w").write("\n".join(text) + "\n")
    print("\n".join(text))
    figures(out_rows, keys)


def figures(rows, keys):
    """mu, phi and CPU per strain against dt, with gnuplot (skipped when it is missing)."""
    if subprocess.run(["which", "gnuplot"], capture_output=True).returncode != 0:
        return
    data = os.path.join(OUT, "timestep.csv")
    col = {k: i + 1 for i, k in enumerate(keys)}
    dtc = col["dt"]

    def curves(y, e=None, pts=None):
        pts = pts or sorted({r["point"] for r in rows})
        using = f"{dtc}:{col[y]}:{col[e]}" if e else f"{dtc}:{col[y]}"
        style = "yerrorlines" if e else "linespoints"
        return ", ".join(f"'< grep \"^{p}\" {data}' using {using} with {style} title '{p}'" for p in pts)

    fns = sorted({r["point"] for r in rows if r["point"].startswith("fixed_normal_stress")})
    plot_mu = curves("mu_mean", "mu_err")
    plot_phi = curves("phi_mean", "phi_err", fns) if fns else curves("phi_mean", "phi_err")
    plot_cpu = curves("cpu_per_strain")
    script = f"""
set datafile separator ','
set terminal pngcairo size 1400,900 font ',10' noenhanced
set output '{os.path.join(OUT, "bias_vs_dt.png")}'
set multiplot layout 1,2
set logscale x
set xlabel 'dt (tau_I)'
set ylabel 'mu'
set key outside bottom center vertical font ',8'
plot {plot_mu}
set ylabel 'phi (fixed Sigma_yy)'
plot {plot_phi}
unset multiplot
set output '{os.path.join(OUT, "cost_vs_dt.png")}'
set logscale xy
set ylabel 'CPU seconds per strain unit (N = 2000, one core)'
set key inside top right font ',8'
plot {plot_cpu}
"""
    hist = os.path.join(OUT, "histograms.csv")
    if os.path.exists(hist):
        dts = sorted({line.split(",")[0] for line in open(hist)}, key=float)
        binw = 2e-5
        script += f"""
set output '{os.path.join(OUT, "fixed_volume_histograms.png")}'
unset logscale
set xlabel 'Sigma_xy (phi = 0.596, gdot_d = 1e-5, measured samples)'
set ylabel 'count'
bin(x) = {binw} * floor(x / {binw})
plot """ + ", ".join(f"'< grep \"^{d},\" {hist}' using (bin($3)):(1) smooth frequency with steps title 'dt = {d}'"
                       for d in dts) + "\n"
    subprocess.run(["gnuplot"], input=script, text=True, check=False)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("part", choices=["collisions", "table"])
    ap.add_argument("--bench", default=os.path.join(ROOT, "build", "bench", "grains_bench"))
    ap.add_argument("--store", default=os.path.join(OUT, "timestep.sqlite"))
    ap.add_argument("--default-dt", type=float, default=0.04655, help="the engine's chosen dt (contact_time / 100 for k = 1)")
    args = ap.parse_args()
    if args.part == "collisions":
        collisions(args)
    else:
        if os.path.exists(os.path.join(OUT, "histograms.csv")):
            os.remove(os.path.join(OUT, "histograms.csv"))
        table(args)


if __name__ == "__main__":
    sys.exit(main())
