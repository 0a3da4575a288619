#!/bin/bash
# Wet/dry cost of this build against an earlier grains binary (docs/stability.md section 3):
# for each N, three repeats of, back to back: dry (this build), wet with the defaults (this build),
# wet with the solver settings before issue 7's cost work (this build), wet with the earlier
# binary's defaults. Same scenes as lubrication_error_vs_cost.py --scaling. Prints one line per
# run: N repeat kind binary steps/s CG-iterations; the ratios are taken within a repeat.
# usage: taskset -c 0 scripts/lubrication_old_vs_new.sh NEW_GRAINS OLD_GRAINS [WORKDIR]
#   (the earlier binary, e.g.: git archive d34ccc7 | tar -x -C /tmp/old && cmake -S /tmp/old
#    -B /tmp/old/build -DCMAKE_BUILD_TYPE=Release -DGRAINS_BUILD_TESTS=OFF &&
#    cmake --build /tmp/old/build --target grains)
# NS="500 2000" limits the sizes.
set -e
NEW=$1; OLD=$2; WORK=${3:-/tmp/grains_lubrication_old_vs_new}
mkdir -p "$WORK" && cd "$WORK"
for n in ${NS:-500 2000 8000}; do
python3 - $n <<'PY'
import json,sys
n=int(sys.argv[1])
s={"particles": {"count": n, "radii": [1.0, 1.4], "number_fractions": [0.5, 0.5], "seed": 21},
 "contact": {"stiffness": 1.0, "friction": 0.5, "restitution": 0.5},
 "protocol": {"type": "fixed_volume", "phi": 0.58, "shear_rate": 0.01},
 "run": {"dt": 0.01, "transient_strain": 0.05, "measure_strain": 0.1 * max(1, 2000 // n), "sample_every_strain": 0.01}}
json.dump(s,open(f'on_dry_{n}.json','w'))
s["lubrication"]={"viscosity":1.0}
json.dump(s,open(f'on_wet_{n}.json','w'))
s["lubrication"].update({"implicit_solve": "each_half_kick", "preconditioner": "gauss_seidel", "tolerance": 1e-3})
json.dump(s,open(f'on_prev_{n}.json','w'))
PY
uptime
for rep in 1 2 3; do
  for k in dry:NEW wet:NEW prev:NEW wet:OLD; do
    kind=${k%%:*}; bin=${k##*:}; b=$NEW; [ $bin = OLD ] && b=$OLD
    $b run on_${kind}_$n.json --out on_out_$kind$bin -q --threads 1 >/dev/null 2>&1
    python3 -c "import json;m=json.load(open('on_out_$kind$bin/summary.json'));print($n,$rep,'$kind','$bin',m['steps_per_second'],m.get('lubrication',{}).get('solver_iterations_mean',m.get('lubrication',{}).get('solver_iterations_last_step')))"
  done
done
done
uptime
