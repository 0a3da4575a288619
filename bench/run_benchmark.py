#!/usr/bin/env python3
"""grains against LAMMPS on the paper's scene, side by side (issue 5).

Prepares sheared steady states (LAMMPS: in.shear writes a restart; grains: grains_bench
prepare), then times both codes alternately, several repeats, on one core (taskset -c 0) and on
two (grains: 2 OpenMP threads; LAMMPS: mpirun -np 2), at N = 2000 and phi = 0.58, 0.60,
shear rate 1e-3, dt 0.01; then the cost per particle-step of grains across N = 2e3 .. 8e4 (box
elongated in y, aspect [1, N/2000, 1]) at 1 and 2 threads, with max RSS per particle.

What is timed:
  grains  `grains_bench time`: Simulation::step for --steps steps from the loaded state, with a
          full sample (stress, kinetic stress, z, energies) every 0.01 strain as `grains run`
          takes them; wall time of the loop only (no preparation, no start-up).
  LAMMPS  `in.timing`: its "Loop time" (run from the restart; thermo with the pressure every
          5000 steps).
Each line of the output names the median of the repeats; every raw measurement is written to
OUT/results.jsonl. Python 3 standard library only.

  bench/run_benchmark.py [--quick] [--out DIR] [--build DIR] [--lammps DIR] [--repeats R]
"""
import argparse
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import time

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def log(msg):
    print(msg, flush=True)


def run(cmd, cwd=None, env=None):
    t0 = time.time()
    p = subprocess.run(cmd, cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    if p.returncode != 0:
        sys.exit("failed (%d): %s\n%s" % (p.returncode, " ".join(cmd), p.stdout[-3000:]))
    return p.stdout, time.time() - t0


def scene(n, phi, aspect_y=1.0, seed=7):
    s = {
        "particles": {"count": n, "radii": [1.0, 1.4], "number_fractions": [0.5, 0.5], "seed": seed},
        "contact": {"stiffness": 1.0, "friction": 0.5, "restitution": 0.5},
        "protocol": {"type": "fixed_volume", "phi": phi, "shear_rate": 1e-3},
        "run": {"dt": 0.01, "transient_strain": 1.0, "measure_strain": 4.0, "sample_every_strain": 0.01,
                "skin": 0.3},
        "threads": 1,
    }
    if aspect_y != 1.0:
        s["box"] = {"aspect": [1.0, aspect_y, 1.0]}
    return s


class Bench:
    def __init__(self, a):
        self.a = a
        self.out = a.out
        os.makedirs(self.out, exist_ok=True)
        self.results = open(os.path.join(self.out, "results.jsonl"), "a")
        self.bench = os.path.join(a.build, "bench", "grains_bench")
        if not os.path.exists(self.bench):
            sys.exit("no %s: build first (cmake --build %s)" % (self.bench, a.build))
        self.lmp = shutil.which("lmp")
        self.mpirun = shutil.which("mpirun")
        self.lmpdir = os.path.join(self.out, "lammps")
        if self.lmp:
            os.makedirs(self.lmpdir, exist_ok=True)
            for f in os.listdir(a.lammps):
                dst = os.path.join(self.lmpdir, f)
                shutil.copyfile(os.path.join(a.lammps, f), dst)
        else:
            log("no lmp on PATH (apt-get install lammps): LAMMPS columns skipped")

    def record(self, **kw):
        kw["time"] = time.strftime("%Y-%m-%dT%H:%M:%S")
        self.results.write(json.dumps(kw) + "\n")
        self.results.flush()

    # ---- grains ----
    def grains_prepare(self, name, sc, strain):
        path = os.path.join(self.out, name + ".json")
        with open(path, "w") as f:
            json.dump(sc, f)
        state = os.path.join(self.out, name + ".state")
        if os.path.exists(state):
            # A state from another build is refused when the normalised scene changed: redo it.
            p = subprocess.run([self.bench, "time", path, state, "--steps", "1"], stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL)
            if p.returncode != 0:
                log("  %s was written by another build: preparing it again" % state)
                os.remove(state)
        if not os.path.exists(state):
            out, dt = run([self.bench, "prepare", path, state, "--strain", str(strain)])
            log("  grains prepared %s in %.0f s: %s" % (name, dt, out.strip()))
        return path, state

    def grains_time(self, scene_path, state, steps, threads, label):
        cpus = "0" if threads == 1 else "0,1"
        env = dict(os.environ)
        if self.a.omp_wait != "default":
            env["OMP_WAIT_POLICY"] = self.a.omp_wait
        out, _ = run(["taskset", "-c", cpus, self.bench, "time", scene_path, state, "--steps", str(steps),
                      "--threads", str(threads)], env=env)
        d = json.loads(out.strip().splitlines()[-1])
        self.record(code="grains", label=label, **d)
        return d

    # ---- LAMMPS ----
    def lmp_prepare(self, tag, phi, strain):
        if os.path.exists(os.path.join(self.lmpdir, "restart_%s.bin" % tag)):
            return
        _, dt = run([self.lmp, "-in", "in.shear", "-var", "phi", str(phi), "-var", "gdot", "1e-3", "-var", "strain",
                     str(strain), "-var", "tag", tag, "-log", "log.shear_" + tag], cwd=self.lmpdir)
        log("  LAMMPS prepared %s in %.0f s" % (tag, dt))

    def lmp_time(self, tag, steps, style, ranks, label):
        cmd = [self.lmp, "-in", "in.timing", "-var", "tag", tag, "-var", "nsteps", str(steps), "-var", "skin",
               str(self.a.lmp_skin), "-log", "none", "-screen", "none"]
        if style != "granular":
            cmd += ["-var", "pstyle", style]
        logf = "log.timing_%s_%s_%d" % (tag, style, ranks)
        cmd[cmd.index("-log") + 1] = logf
        if ranks == 1:
            cmd = ["taskset", "-c", "0"] + cmd
        else:
            cmd = [self.mpirun, "--allow-run-as-root", "-np", str(ranks), "--bind-to", "core"] + cmd
        env = dict(os.environ)
        if self.a.omp_wait == "passive":
            env["OMPI_MCA_mpi_yield_when_idle"] = "1"  # the MPI counterpart: ranks yield while waiting
        run(cmd, cwd=self.lmpdir, env=env)
        text = open(os.path.join(self.lmpdir, logf)).read()
        m = re.search(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms", text)
        if not m:
            sys.exit("no loop time in " + logf)
        sec, procs, n_steps, atoms = float(m.group(1)), int(m.group(2)), int(m.group(3)), int(m.group(4))
        mem = re.search(r"Per MPI rank memory allocation \(min/avg/max\) = [0-9.]+ \| ([0-9.]+) \|", text)
        builds = re.search(r"Neighbor list builds = (\d+)", text)
        d = {"n": atoms, "ranks": procs, "style": style, "steps": n_steps, "seconds": sec,
             "steps_per_second": n_steps / sec, "particle_steps_per_second_per_core": n_steps * atoms / sec / procs,
             "rank_memory_mb": float(mem.group(1)) if mem else None,
             "neighbor_builds": int(builds.group(1)) if builds else None}
        self.record(code="lammps", label=label, **d)
        return d


def med(xs):
    return statistics.median(xs) if xs else float("nan")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="fewer repeats, steps and sizes (a few minutes)")
    ap.add_argument("--out", default="/tmp/grains-bench", help="scratch folder (states, LAMMPS copies, results)")
    ap.add_argument("--build", default=os.path.join(REPO, "build"), help="grains build folder")
    ap.add_argument("--lammps", default=os.path.join(REPO, "..", "shared", "lammps"), help="LAMMPS inputs")
    ap.add_argument("--repeats", type=int, default=None)
    ap.add_argument("--lmp-skin", type=float, default=0.3, help="LAMMPS neighbour skin (its best here: see docs)")
    ap.add_argument("--no-sweep", action="store_true", help="skip the N sweep")
    ap.add_argument("--no-lammps", action="store_true")
    ap.add_argument("--omp-wait", choices=["passive", "active", "default"], default="passive",
                    help="OMP_WAIT_POLICY of grains (and MPI yield for LAMMPS with passive). On a shared, busy "
                         "machine waiting threads must yield, or a two-thread step waits for a descheduled "
                         "thread at every barrier; on a quiet one 'active' may be faster")
    a = ap.parse_args()
    a.lammps = os.path.abspath(a.lammps)
    quick = a.quick
    repeats = a.repeats or (3 if quick else 5)
    steps = 10000 if quick else 20000
    prep_strain = 0.3 if quick else 0.5
    b = Bench(a)
    if a.no_lammps:
        b.lmp = None
    if b.lmp and not b.mpirun:
        log("no mpirun: LAMMPS runs on one rank only")
    log("grains vs LAMMPS, N = 2000, shear rate 1e-3, dt 0.01; %d repeats of %d steps, alternating; out: %s"
        % (repeats, steps, a.out))

    phis = [0.58, 0.60]
    states = {}
    for phi in phis:
        tag = "p%03d" % round(phi * 100)
        states[phi] = b.grains_prepare("n2000_" + tag, scene(2000, phi), prep_strain)
        if b.lmp:
            b.lmp_prepare(tag, phi, prep_strain)

    # Alternate: every code and configuration once per repeat, repeats interleaved.
    rows = {}
    def add(key, d):
        rows.setdefault(key, []).append(d)
    for rep in range(repeats):
        for phi in phis:
            tag = "p%03d" % round(phi * 100)
            sp, st = states[phi]
            for threads in (1, 2):
                add(("grains", phi, threads), b.grains_time(sp, st, steps, threads, "n2000"))
                if b.lmp:
                    for style in ("granular", "ghh"):
                        if threads == 2 and not b.mpirun:
                            continue
                        add((style, phi, threads), b.lmp_time(tag, steps, style, threads, "n2000"))
        log("  repeat %d/%d done" % (rep + 1, repeats))

    log("")
    log("Medians of %d repeats (steps/s; particle-steps/s per core; [best]: the best repeat, which on a" % repeats)
    log("shared machine is the least disturbed one). Machine: %s, %d cpus" % (os.uname().nodename, os.cpu_count()))
    log("%-6s %-5s %-30s %12s %16s %10s %10s %9s" % ("phi", "cores", "code", "steps/s", "p-steps/s/core", "x granular",
                                                      "x legacy", "[best]"))
    summary = []
    for phi in phis:
        for threads in (1, 2):
            g = rows.get(("grains", phi, threads), [])
            gs = med([d["steps_per_second"] for d in g])
            lg = med([d["steps_per_second"] for d in rows.get(("granular", phi, threads), [])])
            ll = med([d["steps_per_second"] for d in rows.get(("ghh", phi, threads), [])])
            # Ratios per repeat (each pair of runs was measured back to back), then the median.
            rg = med([x["steps_per_second"] / y["steps_per_second"] for x, y in
                      zip(g, rows.get(("granular", phi, threads), []))])
            rl = med([x["steps_per_second"] / y["steps_per_second"] for x, y in
                      zip(g, rows.get(("ghh", phi, threads), []))])
            best = {c: max([d["steps_per_second"] for d in rows.get((c, phi, threads), [])] or [float("nan")])
                    for c in ("grains", "granular", "ghh")}
            for code, v, c in (("grains (%s)" % (g[0]["kernel"] if g else "?"), gs, "grains"),
                               ("LAMMPS pair granular", lg, "granular"), ("LAMMPS gran/hooke/history", ll, "ghh")):
                if v == v:
                    log("%-6.2f %-5d %-30s %12.0f %16.3g %10s %10s %9.0f" % (
                        phi, threads, code, v, v * 2000 / threads,
                        ("%.2f" % rg) if c == "grains" and rg == rg else "",
                        ("%.2f" % rl) if c == "grains" and rl == rl else "", best[c]))
            if best["grains"] == best["grains"] and best["granular"] == best["granular"]:
                log("%-6.2f %-5d %-30s %12s %16s %10.2f %10.2f" % (phi, threads, "  best / best", "", "",
                                                                  best["grains"] / best["granular"],
                                                                  best["grains"] / best["ghh"]))
            summary.append({"phi": phi, "threads": threads, "grains": gs, "granular": lg, "ghh": ll,
                            "ratio_granular": rg, "ratio_ghh": rl, "best": best})
    for phi in phis:
        one = rows.get(("grains", phi, 1), [])
        two = rows.get(("grains", phi, 2), [])
        sc = med([y["steps_per_second"] / x["steps_per_second"] for x, y in zip(one, two)])
        log("grains two-thread speed-up at phi %.2f, N = 2000: %.2f" % (phi, sc))
        summary.append({"phi": phi, "speedup_2_threads": sc})

    if not a.no_sweep:
        sizes = [2000, 10000, 40000, 80000] if quick else [2000, 5000, 10000, 20000, 40000, 80000]
        sweep_repeats = 2 if quick else 3
        log("")
        log("N sweep, phi 0.60, aspect [1, N/2000, 1]: ns per particle-step (median of %d), max RSS / N" % sweep_repeats)
        sweep = {}
        for n in sizes:
            sc = scene(n, 0.60, aspect_y=n / 2000.0)
            if n > 20000:  # shorter frictionless growth for the big boxes (the sheared transient follows)
                sc["particles"]["preparation"] = {"grow_steps": 10000, "relax_steps": 2000}
            sweep[n] = b.grains_prepare("sweep_n%d" % n, sc, 0.05 if quick else 0.1)
        res = {}
        for rep in range(sweep_repeats):
            for n in sizes:
                n_steps = max(300, int((2e7 if quick else 4e7) / n))
                for threads in (1, 2):
                    res.setdefault((n, threads), []).append(b.grains_time(*sweep[n], n_steps, threads, "sweep"))
        log("%8s %8s %14s %14s %10s %14s %14s" % ("N", "L_y", "ns/p-step 1t", "ns/p-step 2t", "speed-up",
                                                  "RSS/N [B] 1t", "vs N=2000"))
        for n in sizes:
            one = med([d["ns_per_particle_step"] for d in res[(n, 1)]])
            two = med([d["ns_per_particle_step"] for d in res[(n, 2)]])
            rss = med([d["rss_bytes_per_particle"] for d in res[(n, 1)]])
            # Cost relative to N = 2000 within each repeat (the sizes of a repeat run one after
            # another, minutes apart at most), then the median: load drift between repeats cancels.
            rel = med([d["ns_per_particle_step"] / r["ns_per_particle_step"]
                       for d, r in zip(res[(n, 1)], res[(sizes[0], 1)])])
            log("%8d %8.0f %14.1f %14.1f %10.2f %14.0f %14.2f" % (n, 29.7 * n / 2000.0, one, two, one / two, rss,
                                                                  rel))
            summary.append({"n": n, "ns_per_particle_step_1t": one, "ns_per_particle_step_2t": two,
                            "rss_bytes_per_particle": rss})
        big = sizes[-1]
        r1 = [d["max_rss_kb"] for d in res[(big, 1)]]
        r0 = [d["max_rss_kb"] for d in res[(sizes[0], 1)]]
        log("memory per particle (RSS slope between N = %d and %d): %.0f bytes" % (
            sizes[0], big, 1024.0 * (med(r1) - med(r0)) / (big - sizes[0])))
    with open(os.path.join(a.out, "summary.json"), "w") as f:
        json.dump(summary, f, indent=1)
    log("raw results: %s/results.jsonl, summary: %s/summary.json" % (a.out, a.out))


if __name__ == "__main__":
    main()
