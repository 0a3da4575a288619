#!/usr/bin/env bash
# The paper's Fig. 1 at its rates and box (issue 15; results/README.md "fig1"): runs
# campaigns/fig1.json (fixed Sigma_yy) and campaigns/fig1_fixed_volume.json side by side into
# results/fig1.sqlite, seed-major, for as long as it is given; packs what it has; then writes the
# analysis tables and figures under results/fig1/.
#
# Usage: scripts/fig1.sh [--hours H] [-j N]    run for at most H hours (default: until done), then pack and draw
#        scripts/fig1.sh --no-run              only analyse and draw from the committed store
#
# Resumable across machines, which a campaign of ~1600 CPU-hours needs:
# - the store is committed xz-compressed (results/fig1.sqlite.xz), and so are the checkpoints of
#   the jobs a stop interrupted (results/fig1/inflight.tar.xz: their scene.json and checkpoint.bin);
#   both are unpacked when missing, and a stop by --hours (SIGINT) lets every running job checkpoint;
# - the engine is the pinned commit FIG1_ENGINE, built in build-fig1/ from a git worktree, because
#   a checkpoint written by another code version is refused and the store should hold one code
#   version. Changing the pin restarts the interrupted jobs and mixes versions in the store: do it
#   only for a fix that changes results, and say so in results/README.md.
set -euo pipefail
cd "$(dirname "$0")/.."
FIG1_ENGINE=85c4de8ddc5fe1be426a3c6d5f7ae677ec57ef19

run=1
hours=""
jobs=1   # concurrent jobs per campaign: the two campaigns run side by side
while [ $# -gt 0 ]; do
  case "$1" in
    --no-run) run=0 ;;
    --hours) hours=$2; shift ;;
    -j) jobs=$2; shift ;;
    *) echo "usage: scripts/fig1.sh [--hours H] [-j N] | --no-run" >&2; exit 2 ;;
  esac
  shift
done

scripts/setup.sh build > /dev/null   # the Debian packages, and the current grains for analysis and plots
DB=results/fig1.sqlite
OUT=results/fig1
JOBS_DIR=results/fig1.jobs
mkdir -p "$OUT/figs"
if [ ! -f "$DB" ] && [ -f "$DB.xz" ]; then xz -dkc "$DB.xz" > "$DB"; fi

if [ "$run" = 1 ]; then
  # The pinned engine.
  E=build-fig1/build/app/grains
  if [ ! -x "$E" ] || [ "$("$E" --version)" != "0.1.0 (${FIG1_ENGINE:0:12})" ]; then
    [ -d build-fig1/src ] || git worktree add --detach build-fig1/src "$FIG1_ENGINE" > /dev/null
    git -C build-fig1/src checkout -q --detach "$FIG1_ENGINE"
    cmake -S build-fig1/src -B build-fig1/build -DCMAKE_BUILD_TYPE=Release > build-fig1/cmake.log 2>&1 || { cat build-fig1/cmake.log; exit 1; }
    cmake --build build-fig1/build -j "$(nproc)" --target grains > build-fig1/build.log 2>&1 || { tail -30 build-fig1/build.log; exit 1; }
  fi
  echo "[fig1] engine $("$E" --version)"
  # The interrupted jobs' checkpoints from the last stop (where this machine has none of its own).
  if [ -f "$OUT/inflight.tar.xz" ]; then
    mkdir -p "$JOBS_DIR"
    for d in $(tar -tJf "$OUT/inflight.tar.xz" | cut -d/ -f1 | sort -u); do
      [ -e "$JOBS_DIR/$d/checkpoint.bin" ] || tar -xJf "$OUT/inflight.tar.xz" -C "$JOBS_DIR" "$d"
    done
  fi
  limit=()
  [ -n "$hours" ] && limit=(timeout --signal=INT --kill-after=10m "${hours}h")
  "${limit[@]}" nice -n 10 "$E" campaign run campaigns/fig1.json -j "$jobs" > "$OUT/run_fig1.log" 2>&1 &
  a=$!
  "${limit[@]}" nice -n 10 "$E" campaign run campaigns/fig1_fixed_volume.json -j "$jobs" > "$OUT/run_fig1_fixed_volume.log" 2>&1 &
  b=$!
  trap 'kill -INT $a $b 2>/dev/null' INT TERM
  wait $a || true
  wait $b || true
  trap - INT TERM
  tail -n 3 "$OUT/run_fig1.log" "$OUT/run_fig1_fixed_volume.log"
  # Pack: the store, and the checkpoints of the jobs that are pending with one.
  sqlite3 "$DB" "PRAGMA wal_checkpoint(TRUNCATE); VACUUM;"
  xz -9 -kfc "$DB" > "$DB.xz"
  inflight=()
  for id in $(sqlite3 "$DB" "SELECT job_id FROM jobs WHERE state IN ('pending', 'failed')"); do
    [ -f "$JOBS_DIR/$id/checkpoint.bin" ] && [ -f "$JOBS_DIR/$id/scene.json" ] && inflight+=("$id/scene.json" "$id/checkpoint.bin")
  done
  if [ ${#inflight[@]} -gt 0 ]; then
    tar -cJf "$OUT/inflight.tar.xz" -C "$JOBS_DIR" "${inflight[@]}"
  else
    rm -f "$OUT/inflight.tar.xz"
  fi
  echo "[fig1] packed $DB.xz ($(du -h "$DB.xz" | cut -f1)) and $(( ${#inflight[@]} / 2 )) interrupted jobs' checkpoints"
fi

G=build/app/grains
$G campaign status "$DB" > "$OUT/status.txt"
# Realisations done per state point, and the fraction of the campaigns done.
sqlite3 -header -column "$DB" "
  SELECT c.campaign, count(*) AS jobs, sum(j.state = 'done') AS done,
         printf('%.2f%%', 100.0 * sum(j.state = 'done') / count(*)) AS fraction
  FROM campaign_jobs c JOIN jobs j USING (job_id) GROUP BY c.campaign" > "$OUT/progress.txt"
$G query "$DB" --ensemble --campaign fig1 --columns sigma_yy,shear_rate,n,I,mu,phi,sigma_yy.mean > "$OUT/fig1_ensemble.txt" 2>&1 || true
$G query "$DB" --ensemble --campaign fig1_fixed_volume --columns phi,shear_rate,n,sigma_xy,sigma_yy,mu > "$OUT/fig1_fixed_volume_ensemble.txt" 2>&1 || true
$G analyse "$DB" > "$OUT/analysis.txt" 2>&1 || true
$G analyse "$DB" --format json > "$OUT/analysis.json" 2>/dev/null || true
plot() {  # FILE ARGS...: a figure, or a line saying why there is none yet
  local f=$1; shift
  $G plot "$DB" "$@" --out "$OUT/figs/$f" > /dev/null 2> "$OUT/figs/.err" && echo "  $OUT/figs/$f" ||
    echo "  $f: not drawn ($(head -n 1 "$OUT/figs/.err"))"
}
echo "[fig1] figures:"
plot mu_I.png --campaign fig1 --figure mu_I                      # Fig. 1a,b
plot phi_I.png --campaign fig1 --figure phi_I                    # Fig. 1c,d
plot fixed_rate.png --campaign fig1 --figure fixed_rate          # the lines of fixed shear rate
plot flow_curves.png --figure flow_curves --phi 0.59,0.597,0.605 # Fig. 1g,h
plot histograms.png --figure histograms --shear-rate 1e-5        # Fig. 1f: P(Sigma_xy) at fixed volume
plot timeseries.png --figure timeseries --shear-rate 1e-5        # Fig. 1f: Sigma_xy(strain)
rm -f "$OUT/figs/.err"
echo "[fig1] progress: $OUT/progress.txt; tables: $OUT/analysis.txt, $OUT/*_ensemble.txt"
