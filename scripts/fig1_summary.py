#!/usr/bin/env python3
"""The paper's checkable statements (issue 15, item 5), answered from the fig1 store.

Reads the tables `grains analyse --format json` wrote (results/fig1/analysis.json) and asks
`grains` for the realisation counts and the frictionless control's slopes, then prints one
Markdown document: for each statement of Ness & Fielding that Fig. 1 checks, the numbers the
store holds now, with their error bars and realisation counts. It computes no statistics of
its own beyond counting and selecting rows, so every number can be traced to a row of
analysis.txt (or of `grains analyse` on the control's store).

    scripts/fig1_summary.py --analysis results/fig1/analysis.json --store results/fig1.sqlite \
        [--frictionless results/fig1_frictionless.sqlite] [--grains build/app/grains] > results/fig1/summary.md

scripts/fig1.sh runs it after the analysis, so results/fig1/summary.md is redrawn at every stop.
"""

import argparse
import json
import math
import subprocess
import sys
from collections import defaultdict

# The paper's statements this document answers (MODEL.md, ness-fielding.tex Fig. 1).
PAPER_BISTABLE = (0.596, 0.599)   # bistable at fixed volume, gdot_d = 1e-5
PAPER_QUADRATIC = 0.593           # Sigma_xy ~ gdot^2 at fixed volume for phi <= this
PAPER_RATE_INDEPENDENT = 0.605    # rate independent for phi >= this
SCAN_RATE = 1e-5                  # the fixed-volume scan (Fig. 1f)
ASHMAN_RULE = 2.0                 # the project's rule: two maxima and Ashman d > 2
DWELL = 0.5                       # the paper's shortest sustained visit to a state (strain)
SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def die(msg):
    sys.exit(f"fig1_summary: {msg}")


def grains_json(grains, args):
    try:
        out = subprocess.run([grains, *args, "--format", "json"], check=True, capture_output=True, text=True).stdout
    except (OSError, subprocess.CalledProcessError) as e:
        die(f"`{grains} {' '.join(args)}` failed: {getattr(e, 'stderr', '') or e}")
    return json.loads(out) if out.strip() else []


def g(x):
    """A grid value as the campaign files write it (1.6e-3, 0.0016 -> 1.6e-03)."""
    return f"{x:.2g}" if x >= 0.01 else f"{x:.2g}".replace("e-0", "e-")


def pm(v, e, sig=2):
    """v ± e with the error to `sig` significant digits and v to the same decimal place."""
    if v is None:
        return "—"
    if e is None or not math.isfinite(e) or e <= 0:
        return f"{v:.4g}"
    exp = math.floor(math.log10(abs(e))) - (sig - 1)
    scale = 0
    ref = max(abs(v), abs(e))
    if ref < 1e-3 or ref >= 1e4:
        scale = math.floor(math.log10(ref))
    ve, ee, d = v / 10 ** scale, e / 10 ** scale, max(0, -(exp - scale))
    s = f"{ve:.{d}f} ± {ee:.{d}f}"
    return f"({s})·10{str(scale).translate(SUPERSCRIPT)}" if scale else s


def num(x, f="{:.2f}"):
    return "—" if x is None else f.format(x)


def p_fmt(p):
    if p is None:
        return "—"
    return "< 1e-10" if p < 1e-10 else (f"{p:.2g}" if p < 0.01 else f"{p:.2f}")


def table(head, rows):
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


def counts_line(points, key):
    by = defaultdict(int)
    for p in points:
        by[int(p["n"])] += 1
    total = sum(by.values())
    parts = ", ".join(f"{by[n]} with n = {n}" for n in sorted(by))
    return f"{key}: {total} state points, {parts}"


def slope_groups(rows, at_fixed, derivative):
    groups = defaultdict(list)
    for r in rows:
        if r["at_fixed"] == at_fixed and r["derivative"] == derivative:
            groups[r["value"]].append(r)
    for v in groups:
        groups[v].sort(key=lambda r: r["I_lo"])
    return groups


def windows_for(rows, at_fixed, derivative, sign):
    return [w for w in rows if w["at_fixed"] == at_fixed and w["derivative"] == derivative and w["sign"] == sign]


def sign_counts(group):
    neg = [r for r in group if r["slope"] < 0]
    pos = [r for r in group if r["slope"] > 0]
    return (len(neg), sum(int(r["significant"]) for r in neg), len(pos), sum(int(r["significant"]) for r in pos))


def interval(r, scale=1.0):
    return pm(r["slope"] * scale, r["slope_stderr"] * scale)


def section_pink(a, ens):
    rows = a["slopes"]["rows"]
    mu = slope_groups(rows, "sigma_yy", "dmu_dI")
    win = windows_for(a["windows"]["rows"], "sigma_yy", "dmu_dI", -1)
    tested = int(win[0]["tested"]) if win else sum(len(v) for v in mu.values())
    out = ["## Pink window: ∂μ/∂I at fixed Σyy < 0 (Fig. 1a,b)", ""]
    body = []
    for v in sorted(mu):
        grp = mu[v]
        neg, negsig, pos, possig = sign_counts(grp)
        ws = [w for w in win if w["value"] == v]
        best = min((w["holm_p"] for w in ws), default=None)
        sig = [r for r in grp if r["slope"] < 0 and r["significant"]]
        where = "; ".join(f"I = {r['I_lo']:.2g}–{r['I_hi']:.2g}: {interval(r)}" for r in sig) or "—"
        n = sorted({int(p["n"]) for p in ens if p["sigma_yy"] == v and p["n"] > 0})
        lowest = grp[0] if grp else None
        body.append([g(v), "–".join(map(str, [n[0], n[-1]])) if len(n) > 1 else (n[0] if n else 0),
                     f"{grp[0]['I_lo']:.2g} … {grp[-1]['I_hi']:.2g}" if grp else "—", len(grp), neg, negsig, where,
                     interval(lowest) if lowest else "—", p_fmt(best)])
    out.append(table(["Σyy", "n", "I range", "μ intervals", "negative", "negative beyond 2σ",
                      "where (slope ± error)", "lowest-I interval", "smallest Holm p of its candidate windows"], body))
    holding = [w for w in win if w["holm_p"] < 0.05]
    allneg = sum(sign_counts(v)[0] for v in mu.values())
    allsig = sum(sign_counts(v)[1] for v in mu.values())
    out += ["", f"**{len(holding)} pink window(s) hold at 5 % family-wise** (Holm, among the {tested} μ intervals "
            f"tested). {allneg} of {tested} intervals are negative, {allsig} beyond 2σ; a slope that is really zero "
            f"passes 2σ negative on {0.0228 * tested:.1f} of {tested} by chance. Candidate windows (runs of negative "
            f"intervals): {len(win)}.", ""]
    return out


def section_phi_sigma(a):
    grp = slope_groups(a["slopes"]["rows"], "sigma_yy", "dphi_dI")
    total = sum(len(v) for v in grp.values())
    neg = sum(sign_counts(v)[0] for v in grp.values())
    negsig = sum(sign_counts(v)[1] for v in grp.values())
    pos = sum(sign_counts(v)[2] for v in grp.values())
    possig = [r for v in grp.values() for r in v if r["slope"] > 0 and r["significant"]]
    win = windows_for(a["windows"]["rows"], "sigma_yy", "dphi_dI", 1)
    best = min((w["holm_p"] for w in win), default=None)
    where = "; ".join(f"Σyy = {g(r['value'])}, I = {r['I_lo']:.2g}–{r['I_hi']:.2g}: {interval(r)}" for r in possig)
    return ["## φ(I) at fixed Σyy (Fig. 1c,d; not a window of the paper's)", "",
            f"{total} intervals: {neg} negative ({negsig} beyond 2σ), {pos} positive ({len(possig)} beyond 2σ"
            + (f": {where}" if where else "") + f"); smallest Holm p of a rising run: {p_fmt(best)}.", ""]


def section_green(a, ens):
    grp = slope_groups(a["slopes"]["rows"], "shear_rate", "dphi_dI")
    win = windows_for(a["windows"]["rows"], "shear_rate", "dphi_dI", 1)
    out = ["## Green window: ∂φ/∂I at fixed γ̇_d > 0 (Fig. 1c,d, the purple line at γ̇_d = 4·10⁻⁶)", ""]
    body = []
    for v in sorted(grp):
        rows = grp[v]
        neg, negsig, pos, possig = sign_counts(rows)
        sy = sorted({p["sigma_yy"] for p in ens if p["shear_rate"] == v and p["n"] > 0})
        slopes = ", ".join(interval(r) for r in sorted(rows, key=lambda r: -r["I_lo"]))
        body.append([g(v), f"{g(sy[0])} … {g(sy[-1])}" if sy else "—", len(rows), negsig, neg - negsig, pos,
                     possig, slopes])
    out.append(table(["γ̇_d", "Σyy with a point", "intervals", "negative beyond 2σ", "negative, n.s.", "positive",
                      "positive beyond 2σ", "slopes, from low Σyy (high I) to high Σyy"], body))
    total = sum(len(v) for v in grp.values())
    negsig = sum(sign_counts(v)[1] for v in grp.values())
    out += ["", f"**{sum(1 for w in win if w['holm_p'] < 0.05)} green window(s) hold at 5 % family-wise**; "
            f"{negsig} of {total} fixed-rate intervals are negative beyond 2σ, {len(win)} rising run(s).", ""]
    return out


def bistable_call(r):
    if r["components"] == 2 and r.get("peak_high") is not None:
        return "**bistable**" if (r.get("ashman_d") or 0) > ASHMAN_RULE else f"two maxima, d ≤ {ASHMAN_RULE:g}: not called"
    if r["components"] == 2:
        return "one state (skewed: two components, one maximum)"
    return "one state"


def intermittent(v):
    """The paper's description of phi = 0.596 (Fig. 1f): the stress "intermittently switches between two
    apparently metastable values, each sustained for 0.5-2 strain units": a return (two switches or more)
    and each state held for DWELL strain or more at least once."""
    return v["switches"] >= 2 and min(v["longest_low"], v["longest_high"]) >= DWELL - 1e-9


def section_bistability(a):
    rows = sorted((r for r in a["bistability"]["rows"] if r["shear_rate"] == SCAN_RATE), key=lambda r: r["phi"])
    visits = defaultdict(list)
    for v in a["state_visits"]["rows"]:
        visits[v["state_point"]].append(v)
    out = [f"## Bistability at fixed volume, γ̇_d = {g(SCAN_RATE)} (Fig. 1f; the paper: "
           f"{PAPER_BISTABLE[0]} ≤ φ ≤ {PAPER_BISTABLE[1]})", "",
           "Rule: BIC (for correlated samples) chooses two Gaussians, the fit has two maxima, and Ashman d > 2. "
           "Δ > 0 chooses two. Per realisation: the fraction of its window in the high (jammed) state and its "
           "switches (`state_visits`). Ashman d in brackets: of the two-Gaussian fit where one Gaussian was chosen.", ""]
    body, switching = [], []
    for r in rows:
        vs = sorted(visits.get(r["state_point"], []), key=lambda v: v["seed"])
        per = "; ".join(f"seed {int(v['seed'])}: {100 * (1 - v['low_fraction']):.1f} % high, {int(v['switches'])} sw, "
                        f"longest {v['longest_low']:.2f} low / {v['longest_high']:.2f} high"
                        + (" (one-way early)" if v["one_way_early"] else "") for v in vs) or "—"
        inter = [int(v["seed"]) for v in vs if intermittent(v)]
        if inter:
            switching.append(f"{r['phi']:.3f} (seed{'s' if len(inter) > 1 else ''} {', '.join(map(str, inter))})")
        peaks = pm(r["peak_low"], r.get("peak_low_stderr"))
        if r.get("peak_high") is not None:
            peaks += ", " + pm(r["peak_high"], r.get("peak_high_stderr"))
        inside = "yes" if PAPER_BISTABLE[0] - 1e-9 <= r["phi"] <= PAPER_BISTABLE[1] + 1e-9 else ""
        body.append([f"{r['phi']:.3f}", inside, int(r["n"]), int(r["components"]), f"{r['delta_criterion']:+.1f}",
                     num(r.get("ashman_d")) if r["components"] == 2 else f"({num(r.get('ashman_d'))})",
                     num(r.get("bimodal_fraction")), pm(r["mean"], r["mean_stderr"]), peaks,
                     per, f"{len(inter)} of {len(vs)}" if vs else "—", bistable_call(r)])
    out.append(table(["φ", "paper's range", "n", "components", "Δ", "Ashman d", "bimodal refits", "mean Σxy",
                      "peaks", "realisations", "intermittent", "call"], body))
    called = [f"{r['phi']:.3f}" for r in rows if bistable_call(r) == "**bistable**"]
    out += ["", f"**Bistable by the rule: {', '.join(called) if called else 'none'}** of {len(rows)} scan points. "
            f"**Intermittent switching as the paper describes it** (a realisation that leaves a state and returns, "
            f"and holds each state for {DWELL:g} strain or more at least once; longest visits in strain within the "
            f"measured window): {', '.join(switching) if switching else 'none'}.", ""]
    return out


def section_exponents(a):
    rows = [r for r in a["flow_exponents"]["rows"] if r["quantity"] == "sigma_xy"]
    out = ["## Fixed-volume flow exponents, Σxy ∝ γ̇_d^n (Fig. 1g,h; the paper: n = 2 for "
           f"φ ≤ {PAPER_QUADRATIC}, n = 0 for φ ≥ {PAPER_RATE_INDEPENDENT})", ""]
    body = []
    for phi in sorted({r["phi"] for r in rows}):
        fit = [r for r in rows if r["phi"] == phi and r["kind"] == "fit"]
        loc = sorted((r for r in rows if r["phi"] == phi and r["kind"] == "local"), key=lambda r: r["shear_rate_lo"])
        expect = 2.0 if phi <= PAPER_QUADRATIC + 1e-9 else (0.0 if phi >= PAPER_RATE_INDEPENDENT - 1e-9 else None)
        low = loc[0] if loc else None
        verdict = "—"
        if expect is not None and low:
            dev = abs(low["exponent"] - expect) / low["exponent_stderr"]
            verdict = f"lowest rates {dev:.1f}σ from {expect:g}"
        f = fit[0] if fit else None
        body.append([f"{phi:.3f}",
                     (f"{pm(f['exponent'], f['exponent_stderr'])} over {g(f['shear_rate_lo'])} … {g(f['shear_rate_hi'])}"
                      f" (χ²/dof {f['chi2_per_dof']:.1f})") if f else "—",
                     f"{pm(low['exponent'], low['exponent_stderr'])} ({g(low['shear_rate_lo'])} → {g(low['shear_rate_hi'])})"
                     if low else "—",
                     ", ".join(pm(r["exponent"], r["exponent_stderr"]) for r in loc[1:]) or "—",
                     "—" if expect is None else f"{expect:g}", verdict])
    out.append(table(["φ", "fit", "local, lowest rates", "local, higher rates (rising)", "paper", "against the paper"],
                     body))
    out.append("")
    return out


def section_reconstruction(a):
    rows = [r for r in a["direct_comparison"]["rows"] if r["z_sigma_xy"] is not None]
    outside = [r for r in a["direct_comparison"]["rows"] if r["z_sigma_xy"] is None]
    out = ["## Reconstructed fixed-volume curves against the direct runs (Fig. 1g,h)", "",
           f"{len({(r['phi'], r['shear_rate']) for r in rows})} direct points lie in the reconstruction's range "
           f"({len(rows)} rows with every branch of a multi-valued contour), {len(outside)} outside it. "
           "z = (direct − reconstructed) / combined error.", ""]
    byp = defaultdict(list)
    for r in rows:
        byp[(r["phi"], r["shear_rate"])].append(r)
    body = []
    for (phi, rate) in sorted(byp):
        rs = sorted(byp[(phi, rate)], key=lambda r: r["branch"] or 0)
        zx = ", ".join(f"{r['z_sigma_xy']:+.2f}" for r in rs)
        zy = ", ".join(f"{r['z_sigma_yy']:+.2f}" for r in rs if r["z_sigma_yy"] is not None)
        body.append([f"{phi:.3f}", g(rate), int(rs[0]["n"]), len(rs), pm(rs[0]["sigma_xy"], rs[0]["sigma_xy_stderr"]),
                     zx, zy])
    out.append(table(["φ", "γ̇_d", "n", "branches", "direct Σxy", "z Σxy (by branch)", "z Σyy"], body))
    single = [r for k, v in byp.items() if len(v) == 1 for r in v]
    within = sum(1 for r in single if abs(r["z_sigma_xy"]) <= 2)
    note = next((n for n in a["direct_comparison"]["notes"] if n.startswith("sum of z^2")), "")
    out += ["", f"Single-branch points with |z Σxy| ≤ 2: {within} of {len(single)}. {note}.", ""]
    return out


def section_frictionless(fr, ens):
    out = ["## Frictionless control, μ_p = 0 (the paper: monotonic μ(I) and φ(I))", ""]
    if not fr:
        return out + ["The control's store is not here.", ""]
    body = []
    for (at, der) in (("sigma_yy", "dmu_dI"), ("sigma_yy", "dphi_dI"), ("shear_rate", "dphi_dI")):
        grp = slope_groups(fr, at, der)
        for v in sorted(grp):
            rows = grp[v]
            neg, negsig, pos, possig = sign_counts(rows)
            n = sorted({int(p["n"]) for p in ens if p.get(at) == v and p["n"] > 0})
            body.append([f"{der.replace('dmu_dI', '∂μ/∂I').replace('dphi_dI', '∂φ/∂I')} at "
                         f"{'Σyy' if at == 'sigma_yy' else 'γ̇_d'} = {g(v)}",
                         f"{n[0]}–{n[-1]}" if len(n) > 1 else (n[0] if n else "—"), len(rows),
                         f"{pos} ({possig})", f"{neg} ({negsig})", interval(rows[0])])
    out.append(table(["slope", "n", "intervals", "positive (beyond 2σ)", "negative (beyond 2σ)", "lowest-I interval"],
                     body))
    out.append("")
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--analysis", required=True, help="grains analyse --format json output for the fig1 store")
    ap.add_argument("--store", required=True, help="the fig1 store (results/fig1.sqlite)")
    ap.add_argument("--frictionless", help="the frictionless control's store")
    ap.add_argument("--grains", default="build/app/grains")
    o = ap.parse_args()
    try:
        with open(o.analysis) as f:
            a = json.load(f)
    except (OSError, ValueError) as e:
        die(f"cannot read {o.analysis}: {e}")
    for key in ("protocol", "slopes", "windows", "bistability", "state_visits", "flow_exponents", "direct_comparison"):
        if key not in a:
            die(f"{o.analysis} has no '{key}' table: is it the output of `grains analyse --format json`?")
    ens = grains_json(o.grains, ["query", o.store, "--ensemble", "--campaign", "fig1",
                                 "--columns", "sigma_yy,shear_rate,n"])
    fv = grains_json(o.grains, ["query", o.store, "--ensemble", "--campaign", "fig1_fixed_volume",
                                "--columns", "phi,shear_rate,n"])
    fr, fr_ens = [], []
    if o.frictionless:
        fr = grains_json(o.grains, ["analyse", o.frictionless, "--what", "slopes"])
        fr = fr.get("slopes", {}).get("rows", []) if isinstance(fr, dict) else fr
        fr_ens = grains_json(o.grains, ["query", o.frictionless, "--ensemble", "--columns", "sigma_yy,shear_rate,n"])

    prot = a["protocol"]
    doc = ["# Fig. 1: the paper's checkable statements, from the store", "",
           "Made by `scripts/fig1_summary.py` (run by `scripts/fig1.sh`) from `analysis.json` and the stores; "
           "every number is a row of `analysis.txt` or of the control's `grains analyse`, recomputed at each stop. "
           "n = realisations (seeds) averaged at a point. The issue asks for n ≥ 3 everywhere and n ≥ 5 where a "
           "window is decided before a conclusion is drawn.", "",
           "## Realisations", "",
           "- " + counts_line(ens, "fig1 (fixed Σyy)"),
           "- " + counts_line(fv, "fig1_fixed_volume"),
           *(["- " + counts_line(fr_ens, "fig1_frictionless")] if fr_ens else []), "",
           "## Protocol", "", (prot["notes"][0] if prot["notes"] else "") + ".", ""]
    if prot["rows"]:
        doc += [table(["Σyy", "γ̇_d", "seed", "measured Σyy", "off", "reason"],
                      [[g(r["set_point"]), g(r["shear_rate"]), int(r["seed"]), pm(r["measured"], r["measured_stderr"]),
                        f"{r['off_percent']:+.2f} %", r["reason"]] for r in prot["rows"]]), ""]
    doc += section_pink(a, ens) + section_phi_sigma(a) + section_green(a, ens) + section_bistability(a)
    doc += section_exponents(a) + section_reconstruction(a) + section_frictionless(fr, fr_ens)
    print("\n".join(doc).rstrip() + "\n")


if __name__ == "__main__":
    main()
