#!/usr/bin/env bash
# The paper's Fig. 1 at its rates and box (issue 15; results/README.md "fig1"): runs
# campaigns/fig1.json (fixed Sigma_yy) and campaigns/fig1_fixed_volume.json side by side into
# results/fig1.sqlite, seed-major, for as long as it is given; packs what it has; then writes the
# analysis tables and figures under results/fig1/.
#
# Usage: scripts/fig1.sh [--hours H] [-j N] [--with-frictionless]
#            run for at most H hours (default: until done), then pack and draw; two processes side
#            by side, each with N jobs at a time (default 1): campaigns/fig1_decisive.json (the
#            points that decide the pink window, 5 seeds) and then fig1.json; and
#            fig1_fixed_volume_decisive.json (the bistable scan, 5 seeds) and then
#            fig1_fixed_volume.json; --with-frictionless also runs the mu_p = 0 control
#            (campaigns/fig1_frictionless.json) as a third process
#        scripts/fig1.sh --no-run              only analyse and draw from the committed store
#        scripts/fig1.sh --snapshot            while a run goes on (another fig1.sh): pack a copy of
#            each store as it is now, its running jobs released to pending in the copy, with their
#            latest periodic checkpoints (at most 5 minutes old), so that a commit of it survives a
#            session that ends abruptly; the live store and the run are not touched
#
# Resumable across machines, which a campaign of ~1600 CPU-hours needs:
# - the store is committed xz-compressed (results/fig1.sqlite.xz), and so are the checkpoints of
#   the jobs a stop interrupted (results/fig1/fig1.inflight.tar.xz: their scene.json,
#   checkpoint.bin and the time series the checkpoint indexes; also the directory of a job that
#   finished after the store was copied, which the next run ingests); the frictionless control
#   has its own store (results/fig1_frictionless.*);
#   both are unpacked when missing, and a stop by --hours (SIGINT) lets every running job checkpoint;
# - the engine is the pinned commit FIG1_ENGINE, built in build-fig1/ from a git worktree, because
#   a checkpoint written by another code version is refused and the store should hold one code
#   version. Changing the pin restarts the interrupted jobs and mixes versions in the store: do it
#   only for a fix that changes results, and say so in results/README.md.
set -euo pipefail
cd "$(dirname "$0")/.."
FIG1_ENGINE=af5419ae00e06b530bfd8d55109f12297c95c99f  # was 85c4de8 until the fourth stop (results/README.md)

run=1
snapshot=0
hours=""
jobs=1   # concurrent jobs per campaign: the campaigns run side by side
# Lanes run side by side, one process each; a lane's campaigns run one after another, each to the
# end of its jobs: the points that decide a statement of the paper, 5 seeds (fig1_decisive: the
# pink window; fig1_fixed_volume_decisive: the bistable scan), before the rest of their campaign
# (results/README.md, "How it runs").
lanes=("fig1_decisive fig1" "fig1_fixed_volume_decisive fig1_fixed_volume")
while [ $# -gt 0 ]; do
  case "$1" in
    --no-run) run=0 ;;
    --snapshot) run=0; snapshot=1 ;;
    --hours) hours=$2; shift ;;
    -j) jobs=$2; shift ;;
    --with-frictionless) lanes+=("fig1_frictionless") ;;
    *) echo "usage: scripts/fig1.sh [--hours H] [-j N] [--with-frictionless] | --no-run | --snapshot" >&2; exit 2 ;;
  esac
  shift
done

if [ "$snapshot" = 1 ]; then  # only packs: nothing to build beside the running campaigns
  for t in sqlite3 xz tar; do command -v $t > /dev/null || { echo "scripts/fig1.sh --snapshot needs $t" >&2; exit 1; }; done
else
  scripts/setup.sh build > /dev/null   # the Debian packages, and the current grains for analysis and plots
fi
DB=results/fig1.sqlite
OUT=results/fig1
mkdir -p "$OUT/figs"
# Each store S (results/S.sqlite): committed as results/S.sqlite.xz, with the checkpoints of its
# interrupted jobs in results/fig1/S.inflight.tar.xz.
STORES="fig1 fig1_frictionless"
unpack_store() {
  local db=results/$1.sqlite jobs=results/$1.jobs tar=$OUT/$1.inflight.tar.xz
  if [ ! -f "$db" ] && [ -f "$db.xz" ]; then xz -dkc "$db.xz" > "$db"; fi
  [ "$run" = 1 ] && [ -f "$tar" ] || return 0
  mkdir -p "$jobs"
  for d in $(tar -tJf "$tar" | cut -d/ -f1 | sort -u); do
    [ -e "$jobs/$d/checkpoint.bin" ] || tar -xJf "$tar" -C "$jobs" "$d"
  done
}
TMPDIRS=()
trap 'rm -rf "${TMPDIRS[@]}"' EXIT
lock_packs() {  # one packer at a time (a snapshot beside a run's own final pack)
  exec 9> results/.fig1-pack.lock
  flock 9
}
pack_store() {  # NAME [snapshot]
  local db=results/$1.sqlite jobs=results/$1.jobs tar=$OUT/$1.inflight.tar.xz src tmp
  [ -f "$db" ] || return 0
  tmp=$(mktemp -d)
  TMPDIRS+=("$tmp")
  if [ "${2:-}" = snapshot ]; then
    # A consistent copy (SQLite's online backup, read-only on the live store) while the campaigns
    # write; in it, the jobs held by the live run are released as a clean stop would release
    # them, their runs closed as interrupted: the next session resumes them from their periodic
    # checkpoints.
    src=$tmp/$1.sqlite
    sqlite3 -readonly -cmd '.timeout 10000' "$db" ".backup '$src'"
    sqlite3 "$src" "BEGIN;
      UPDATE job_runs SET outcome = 'interrupted', ended_at = (julianday('now') - 2440587.5) * 86400.0,
             error = 'snapshot taken while running: resumes from its last periodic checkpoint'
        WHERE outcome = 'running';
      UPDATE jobs SET state = 'pending', owner_host = NULL, owner_pid = NULL, owner_start = NULL, child_pid = NULL
        WHERE state = 'running';
      COMMIT;"
  else
    src=$db
  fi
  # Each job the store has not finished, whose directory holds a checkpoint or a finished run
  # (a run that ended after the copy: the next campaign run ingests it without running it): the
  # checkpoint, then every file the run resumes appending to (the time series, which the
  # checkpoint indexes by length; profiles, snapshots) or that a finished run left. Checkpoint
  # first: those files only grow while a run goes on, so each is at least as long as the
  # checkpoint says. Copied right after the store, so that little can finish in between.
  local ids=()
  mkdir "$tmp/stage"
  for id in $(sqlite3 "$src" "SELECT job_id FROM jobs WHERE state IN ('pending', 'failed')"); do
    [ -f "$jobs/$id/scene.json" ] && { [ -f "$jobs/$id/checkpoint.bin" ] || [ -f "$jobs/$id/summary.json" ]; } || continue
    mkdir "$tmp/stage/$id"
    [ -f "$jobs/$id/checkpoint.bin" ] && { cp "$jobs/$id/checkpoint.bin" "$tmp/stage/$id/" 2> /dev/null || true; }
    for f in "$jobs/$id"/*; do
      case "${f##*/}" in checkpoint.bin | lock | stdout.log | stderr.log | progress.json | *.tmp) ;;
        *) cp -r "$f" "$tmp/stage/$id/" 2> /dev/null || true ;; esac  # (a file the run just removed)
    done
    if [ -f "$tmp/stage/$id/checkpoint.bin" ] || [ -f "$tmp/stage/$id/summary.json" ]; then ids+=("$id"); else rm -rf "$tmp/stage/$id"; fi
  done
  # Keep the time series only where a figure reads them (Fig. 1e: the Sigma_yy trace at 1.6e-3
  # and 1e-5; Fig. 1f: the fixed-volume scan at 1e-5; none of the frictionless control's);
  # results and summaries stay for every job.
  local keep="(json_extract(sp.scene, '$.protocol.type') = 'fixed_normal_stress' AND json_extract(sp.scene, '$.protocol.sigma_yy') = 0.0016
             AND json_extract(sp.scene, '$.protocol.shear_rate') = 1e-05)
            OR (json_extract(sp.scene, '$.protocol.type') = 'fixed_volume' AND json_extract(sp.scene, '$.protocol.shear_rate') = 1e-05)"
  [ "$1" = fig1 ] || keep=0
  sqlite3 "$src" "DELETE FROM timeseries WHERE job_id IN (SELECT j.job_id FROM jobs j JOIN state_points sp USING (state_point_id)
    WHERE NOT ($keep))"
  # Of those kept, the columns no figure, table or write-up reads are emptied (NULL costs no
  # bytes): the off-diagonal sigma_xz and sigma_yz, the kinetic stresses, the rotational energy and
  # the CPU clock, about 40 % of the packed store. Their run averages stay in results and
  # summaries; the time series keep strain, the stresses sigma_xy, sigma_yy, sigma_xx, sigma_zz,
  # phi, z, rattlers, kinetic energy, L_y and the shear rate.
  local thin="" c
  for c in sigma_xz sigma_yz kinetic_sigma_xy kinetic_sigma_yy kinetic_sigma_xx kinetic_sigma_zz rotational_energy cpu_seconds; do
    sqlite3 "$src" "SELECT 1 FROM pragma_table_info('timeseries') WHERE name = '$c'" | grep -q 1 && thin+="${thin:+, }$c = NULL"
  done
  [ -z "$thin" ] || sqlite3 "$src" "UPDATE timeseries SET $thin"
  sqlite3 "$src" "PRAGMA wal_checkpoint(TRUNCATE); VACUUM;" > /dev/null
  # Both written beside, then renamed: an abort leaves the committed pair as it was.
  xz -9 -kfc "$src" > "$db.xz.new"
  if [ ${#ids[@]} -gt 0 ]; then
    tar -cJf "$tar.new" -C "$tmp/stage" "${ids[@]}"
  elif [ -d "$jobs" ]; then
    rm -f "$tar.new"
  else  # the job directories were never unpacked here: keep the committed checkpoints
    cp "$tar" "$tar.new" 2> /dev/null || rm -f "$tar.new"
  fi
  mv "$db.xz.new" "$db.xz"
  if [ -f "$tar.new" ]; then mv "$tar.new" "$tar"; else rm -f "$tar"; fi
  echo "[fig1] packed $db.xz ($(du -h "$db.xz" | cut -f1)) and ${#ids[@]} unfinished jobs' directories${2:+ (a snapshot of the live run: $(sqlite3 "$src" "SELECT group_concat(n || ' ' || state, ', ') FROM (SELECT state, count(*) AS n FROM jobs GROUP BY state)"))}"
}
[ -f "$OUT/inflight.tar.xz" ] && mv "$OUT/inflight.tar.xz" "$OUT/fig1.inflight.tar.xz"  # its first name
for st in $STORES; do unpack_store "$st"; done
if [ "$snapshot" = 1 ]; then
  lock_packs
  for st in $STORES; do pack_store "$st" snapshot; done
  exit 0
fi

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
  deadline=""
  [ -n "$hours" ] && deadline=$(( $(date +%s) + $(awk -v h="$hours" 'BEGIN { printf "%d", h * 3600 }') ))
  run_lane() {  # CAMPAIGN...: one after another, each until its jobs are done, all within the deadline
    local c cpid="" stop=0 left limit
    # TERM, not INT: an asynchronous subshell of a script starts with SIGINT ignored, which it may not trap
    trap 'stop=1; [ -z "$cpid" ] || kill -INT "$cpid" 2> /dev/null' TERM
    for c in "$@"; do
      [ "$stop" = 0 ] || break
      limit=()
      if [ -n "$deadline" ]; then
        left=$(( deadline - $(date +%s) ))
        [ "$left" -gt 60 ] || break
        limit=(timeout --foreground --signal=INT --kill-after=10m "$left")  # --foreground: the signal once, to the campaign only
      fi
      "${limit[@]}" nice -n 10 "$E" campaign run "campaigns/$c.json" -j "$jobs" > "$OUT/run_$c.log" 2>&1 &
      cpid=$!
      while kill -0 "$cpid" 2> /dev/null; do wait "$cpid" || true; done  # a trapped signal ends a wait early
      cpid=""
      tail -n 3 "$OUT/run_$c.log"
    done
  }
  pids=()
  for lane in "${lanes[@]}"; do
    run_lane $lane &
    pids+=($!)
  done
  trap 'kill -TERM "${pids[@]}" 2>/dev/null' INT TERM
  for p in "${pids[@]}"; do while kill -0 "$p" 2> /dev/null; do wait "$p" || true; done; done
  trap - INT TERM
  lock_packs
  for st in $STORES; do pack_store "$st"; done
fi

G=build/app/grains
$G campaign status "$DB" > "$OUT/status.txt"
# The fraction of each campaign done, the frictionless control's (its own store) in the same table.
progress_of() {  # SCHEMA: one row per campaign of that attached store
  echo "SELECT c.campaign, count(*) AS jobs, sum(j.state = 'done') AS done,
               printf('%.2f%%', 100.0 * sum(j.state = 'done') / count(*)) AS fraction
        FROM $1.campaign_jobs c JOIN $1.jobs j USING (job_id) GROUP BY c.campaign"
}
if [ -f results/fig1_frictionless.sqlite ]; then
  sqlite3 -header -column "$DB" "ATTACH 'results/fig1_frictionless.sqlite' AS f;
    $(progress_of main) UNION ALL $(progress_of f)" > "$OUT/progress.txt"
else
  sqlite3 -header -column "$DB" "$(progress_of main)" > "$OUT/progress.txt"
fi
$G query "$DB" --ensemble --campaign fig1 --columns sigma_yy,shear_rate,n,I,mu,phi,sigma_yy.mean > "$OUT/fig1_ensemble.txt" 2>&1 || true
# The table lists every point; say which jobs the curves and analyses leave out (protocol.txt).
$G analyse "$DB" --campaign fig1 --what protocol --format csv 2> /dev/null |
  awk -F, 'NR > 1 { r = $10; for (i = 11; i <= NF; ++i) r = r "," $i
                    printf "  left out of the curves: Σyy = %s at γ̇_d = %s, seed %s (job %s): %s\n", $5, $6, $4, $1, r }' \
  >> "$OUT/fig1_ensemble.txt" || true
$G query "$DB" --ensemble --campaign fig1_fixed_volume --columns phi,shear_rate,n,sigma_xy,sigma_yy,mu > "$OUT/fig1_fixed_volume_ensemble.txt" 2>&1 || true
if [ -f results/fig1_frictionless.sqlite ]; then
  $G query results/fig1_frictionless.sqlite --ensemble --columns sigma_yy,shear_rate,n,I,mu,phi > "$OUT/fig1_frictionless_ensemble.txt" 2>&1 || true
  $G analyse results/fig1_frictionless.sqlite --what slopes > "$OUT/fig1_frictionless_slopes.txt" 2>&1 || true
fi
$G analyse "$DB" --what protocol > "$OUT/protocol.txt" 2>&1 || true
$G analyse "$DB" --what flow > "$OUT/flow_exponents.txt" 2>&1 || true
$G analyse "$DB" > "$OUT/analysis.txt" 2>&1 || true
$G analyse "$DB" --format json > "$OUT/analysis.json" 2>/dev/null || true
# The paper's checkable statements (issue 15, item 5) as tables, from analysis.json and the stores.
fr=(); [ -f results/fig1_frictionless.sqlite ] && fr=(--frictionless results/fig1_frictionless.sqlite)
python3 scripts/fig1_summary.py --analysis "$OUT/analysis.json" --store "$DB" "${fr[@]}" --grains "$G" \
  > "$OUT/summary.md" && echo "[fig1] $OUT/summary.md" || echo "[fig1] summary.md: not written (above)"
plot() {  # FILE ARGS...: a figure, or a line saying why there is none yet
  local f=$1; shift
  $G plot "$DB" "$@" --out "$OUT/figs/$f" > /dev/null 2> "$OUT/figs/.err" && echo "  $OUT/figs/$f" ||
    echo "  $f: not drawn ($(head -n 1 "$OUT/figs/.err"))"
}
echo "[fig1] figures:"
plot mu_I.png --campaign fig1 --figure mu_I                      # Fig. 1a
plot mu_I_zoom.png --campaign fig1 --figure mu_I --x-range 1e-4:1e-2   # Fig. 1b: the windows' range
plot phi_I.png --campaign fig1 --figure phi_I                    # Fig. 1c,d
plot phi_I_zoom.png --campaign fig1 --figure phi_I --x-range 1e-4:1e-2 # Fig. 1d
plot fixed_rate.png --campaign fig1 --figure fixed_rate          # the lines of fixed shear rate
plot flow_curves.png --figure flow_curves --phi 0.59,0.597,0.605 # Fig. 1g,h
plot histograms.png --figure histograms --shear-rate 1e-5        # Fig. 1f: P(Sigma_xy) at fixed volume
plot histograms_log.png --figure histograms --shear-rate 1e-5 --log-x  # the same on a log axis (states decades apart)
plot timeseries.png --figure timeseries --shear-rate 1e-5        # Fig. 1f: Sigma_xy(strain)
plot sigma_yy_trace.png --figure timeseries --campaign fig1 --protocols fixed_normal_stress --quantity sigma_yy \
  --shear-rate 1e-5                                              # Fig. 1e: Sigma_yy(strain) at its set point 1.6e-3
# Fig. 1g,h as measured: the fixed-volume flow curves Sigma_xy(gdot_d), Sigma_yy(gdot_d) of the direct
# runs (the reconstruction from fixed-Sigma_yy data needs two or more Sigma_yy: flow_curves above).
csv="$OUT/figs/.fixed_volume.csv"
$G query "$DB" --ensemble --campaign fig1_fixed_volume --where 'n>=1' --columns phi,shear_rate,n,sigma_xy,sigma_yy --format csv > "$csv" 2>/dev/null || true
if [ "$(wc -l < "$csv" 2>/dev/null || echo 0)" -gt 2 ]; then
  gnuplot <<EOF_GP && echo "  $OUT/figs/fixed_volume_flow_curves.png" || echo "  fixed_volume_flow_curves.png: gnuplot failed"
set terminal pngcairo size 1100,460 enhanced font ",10"
set output "$OUT/figs/fixed_volume_flow_curves.png"
set datafile separator ","
set logscale xy
set format y "10^{%L}"
set format x "10^{%L}"
set key top left
set multiplot layout 1,2 title "fixed volume, N = 2000, mu_p = 0.5: direct runs (mean over the realisations, error bars: grains query --ensemble)"
set xlabel "shear rate {/Symbol g}_d"
set ylabel "{/Symbol S}_{xy}"
plot for [phi in "0.59 0.597 0.605"] sprintf("< awk -F, 'NR>1 && \$1==%s' $csv", phi) using 2:4:5 with yerrorlines title "{/Symbol f} = ".phi
set ylabel "{/Symbol S}_{yy}"
plot for [phi in "0.59 0.597 0.605"] sprintf("< awk -F, 'NR>1 && \$1==%s' $csv", phi) using 2:6:7 with yerrorlines title "{/Symbol f} = ".phi
unset multiplot
EOF_GP
fi
# The frictionless control (mu_p = 0), from its own store.
if [ -f results/fig1_frictionless.sqlite ]; then
  for f in mu_I phi_I; do
    $G plot results/fig1_frictionless.sqlite --figure $f --out "$OUT/figs/frictionless_$f.png" > /dev/null 2> "$OUT/figs/.err" &&
      echo "  $OUT/figs/frictionless_$f.png" || echo "  frictionless_$f.png: not drawn ($(head -n 1 "$OUT/figs/.err"))"
  done
fi
rm -f "$OUT/figs/.err" "$csv"
echo "[fig1] progress: $OUT/progress.txt; tables: $OUT/analysis.txt, $OUT/*_ensemble.txt"
