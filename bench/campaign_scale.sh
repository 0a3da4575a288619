#!/usr/bin/env bash
# The submitting side at cluster scale (issue 17): a campaign of 10^5 jobs (10 shear rates x
# 10^4 seeds, N = 200) expanded, submitted to a real one-node SLURM (started here, as in
# scripts/slurm_test.sh), cancelled, collected, and run locally for a few seconds; wall time and
# peak resident memory of each command (GNU time), against the goal of 1 s per 10^4 jobs and
# 200 MB. Needs root, slurm-wlm and munge (scripts/setup.sh --slurm). Not a test.
# Usage: bench/campaign_scale.sh [SEEDS]    (default 10000: 10^5 jobs)
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
SEEDS=${1:-10000}
GRAINS=$ROOT/build/app/grains
[ -x "$GRAINS" ] || { echo "build first: scripts/setup.sh build" >&2; exit 1; }
W=$(mktemp -d /tmp/grains-scale.XXXXXX)
chmod 755 "$W"
source scripts/lib/slurm_local.sh
trap 'slurm_local_stop; rm -rf "$W"' EXIT
slurm_local_start "$W/slurm" > /dev/null
cd "$W"
python3 - "$SEEDS" <<'EOF'
import json, sys
seeds = int(sys.argv[1])
c = {"name": "scale", "description": "10 shear rates x %d seeds, N = 200" % seeds,
     "base_scene": {"particles": {"count": 200, "radii": [1.0, 1.4], "number_fractions": [0.5, 0.5], "seed": 1},
                    "contact": {"stiffness": 1.0, "friction": 0.5, "restitution": 0.5},
                    "protocol": {"type": "fixed_volume", "phi": 0.6, "shear_rate": 0.01},
                    "run": {"transient_strain": 0.1, "measure_strain": 0.2, "sample_every_strain": 0.01}},
     "axes": [{"path": "protocol.shear_rate", "values": [0.001 * (k + 1) for k in range(10)]}],
     "seeds": seeds, "store": {"path": "scale.sqlite"}}
json.dump(c, open("scale.json", "w"))
EOF
JOBS=$((SEEDS * 10))
measure() {  # NAME COMMAND...: one line "NAME seconds MB"
  local name=$1; shift
  /usr/bin/time -f "%e %M" -o "$W/time.txt" "$@" > "$W/$name.out" 2>&1 || { cat "$W/$name.out"; exit 1; }
  read -r s kb < "$W/time.txt"
  printf '%-22s %8.2f s  %6.2f s per 10^4 jobs  %6.0f MB\n' "$name" "$s" "$(echo "$s * 10000 / $JOBS" | bc -l)" "$(echo "$kb / 1024" | bc -l)"
}
echo "grains $("$GRAINS" --version) — $JOBS jobs; goal: under 1 s per 10^4 jobs and 200 MB (expand, submit, collect)"
measure "campaign expand --ids" "$GRAINS" campaign expand scale.json --ids
measure "campaign submit" "$GRAINS" campaign submit scale.json --slurm --jobs-per-task 100 --time 10:00 --signal-seconds 60
scancel --me
measure "campaign status" "$GRAINS" campaign status scale.json
for _ in $(seq 1 120); do [ -z "$(squeue --me --noheader)" ] && break; sleep 1; done
measure "campaign collect" "$GRAINS" campaign collect scale.json
grep -q "$JOBS interrupted" "$W/campaign collect.out" || { cat "$W/campaign collect.out"; echo "collect did not see every job" >&2; exit 1; }
measure "campaign status" "$GRAINS" campaign status scale.json
# The local scheduler over the same store: its start-up, then a few seconds of runs.
"$GRAINS" campaign run scale.json -j 1 -q > /dev/null 2>&1 &
pid=$!
sleep 15
hwm=$(awk '/VmHWM/ {print $2}' "/proc/$pid/status")
kill -INT "$pid"; wait "$pid" || true
printf '%-22s %8s    %22s  %6.0f MB (peak after 15 s)\n' "campaign run -j 1" "" "" "$(echo "$hwm / 1024" | bc -l)"
