#!/usr/bin/env bash
# End-to-end check of `grains campaign submit --slurm` / `collect` against a real SLURM: starts
# munged, slurmctld and slurmd on this machine (one node, 2 CPUs, private configuration), with job
# accounting (a private MariaDB and slurmdbd) as production clusters keep it, runs a small campaign
# locally, submits the same campaign as a job array, scancels one task while its run is going,
# checks that `campaign status` reports sacct's final states of the ended tasks, collects, submits again (only what is unfinished; the cancelled run resumes from
# its checkpoint), collects, and checks that the store holds exactly the local results, bit for
# bit, with PRAGMA integrity_check clean. Then a run stopped by a real time limit (--time 1): its
# note names the time limit, and so does the note of the job its task did not reach. Then a campaign whose run fails: the failure is
# recorded with its error and attempt count. Stops the daemons it started. Fails (never skips)
# when SLURM cannot start, with the reason. Needs root. Called by .ci/run.
# Usage: scripts/slurm_test.sh [--keep]   (--keep: leave the work directory for inspection)
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
KEEP=0
[ "${1:-}" = "--keep" ] && KEEP=1

scripts/setup.sh --slurm build > /dev/null
GRAINS=$ROOT/build/app/grains
W=$(mktemp -d /tmp/grains-slurm-test.XXXXXX)
chmod 755 "$W"
source scripts/lib/slurm_local.sh
cleanup() {
  local rc=$?
  slurm_local_stop
  if [ $rc -ne 0 ] || [ $KEEP = 1 ]; then echo "[slurm-test] work directory kept: $W"; else rm -rf "$W"; fi
  exit $rc
}
trap cleanup EXIT
fail() { echo "[slurm-test] FAIL: $*" >&2; exit 1; }
step() { echo "[slurm-test] $*"; }

SLURM_LOCAL_ACCOUNTING=1 slurm_local_start "$W/slurm" || fail "the local SLURM did not start (reason above)"

cat > "$W/campaign.json" <<'EOF'
{
  "name": "slurm_check",
  "description": "SLURM end-to-end check: fixed volume, N = 500, two rates x 3 seeds, checkpoints every 0.6 s",
  "base_scene": {
    "particles": {"count": 500, "radii": [1.0, 1.4], "number_fractions": [0.5, 0.5], "seed": 1},
    "contact": {"stiffness": 1.0, "friction": 0.5, "restitution": 0.5},
    "protocol": {"type": "fixed_volume", "phi": 0.6, "shear_rate": 0.0001},
    "run": {"transient_strain": 0.2, "measure_strain": 2.0, "sample_every_strain": 0.01}
  },
  "axes": [{"path": "protocol.shear_rate", "values": [0.0001, 0.0002]}],
  "seeds": 3,
  "resources": {"threads_per_job": 1, "checkpoint_minutes": 0.01},
  "store": {"timeseries": "measured"}
}
EOF
C=$W/campaign.json
LOCAL=$W/local/store.sqlite
CLUSTER=$W/cluster/store.sqlite

step "local reference: grains campaign run"
"$GRAINS" campaign run "$C" --db "$LOCAL" -j 2 -q > /dev/null

queue_empty() { [ -z "$(squeue --me --noheader --array --format=%i)" ]; }
wait_queue_empty() {
  for _ in $(seq 1 600); do queue_empty && return 0; sleep 1; done
  squeue --me --array; fail "the SLURM queue did not empty in 10 minutes"
}
done_jobs() { sqlite3 "$1" "SELECT count(*) FROM jobs WHERE state = 'done'"; }

step "submit: 6 jobs, 2 per array task"
out=$("$GRAINS" campaign submit "$C" --slurm --db "$CLUSTER" --jobs-per-task 2 --time 00:20:00 --signal-seconds 60)
echo "$out"
echo "$out" | grep -q "submitted 6 jobs in 3 array tasks" || fail "first submit: expected 6 jobs in 3 tasks"
array=$(sqlite3 "$CLUSTER" "SELECT array_job_id FROM slurm_submissions ORDER BY submission LIMIT 1")
[ -n "$array" ] || fail "no SLURM job id recorded in the store"
[ "$(sqlite3 "$CLUSTER" "SELECT count(*) FROM slurm_tasks")" = 6 ] || fail "slurm_tasks should list 6 jobs"
[ "$(sqlite3 "$CLUSTER" "SELECT count(*) FROM jobs WHERE state = 'running' AND owner_host LIKE 'slurm:%'")" = 6 ] \
  || fail "the 6 submitted jobs should be held by their SLURM tasks"

step "scancel one task while its run is going (after its first checkpoint)"
victim=""
for _ in $(seq 1 300); do
  for task in 0 1 2; do
    state=$(squeue --me --noheader --array --format=%T --jobs="${array}_${task}" 2>/dev/null || true)
    [ "$state" = RUNNING ] || continue
    for entry in $(sed -n "$((task + 1))p" "$W/cluster/store.jobs/slurm/submit-1.tasks"); do
      id=${entry%%:*}   # job id:seed:state point
      d=$W/cluster/store.jobs/$id
      if [ -f "$d/checkpoint.bin" ] && [ ! -f "$d/summary.json" ]; then victim=$task; victim_job=$id; break 2; fi
    done
  done
  [ -n "$victim" ] && break
  sleep 0.2
done
if [ -z "$victim" ]; then
  squeue --me --array || true
  for d in "$W"/cluster/store.jobs/*/; do echo "  $(basename "$d"): $(ls "$d" | tr '\n' ' ')"; done
  fail "no running task wrote a checkpoint within 60 s (queue and job directories above)"
fi
status_out=$("$GRAINS" campaign status "$C" --db "$CLUSTER")
echo "$status_out" | grep -q "on SLURM:.*RUNNING" || { echo "$status_out"; fail "campaign status does not show the RUNNING tasks"; }
scancel "${array}_${victim}"
step "cancelled task ${array}_${victim} during job ${victim_job:0:12}"
wait_queue_empty

step "campaign status: sacct's final states of the ended, uncollected tasks"
# The cancelled task held 2 jobs, the other two tasks 4; slurmctld reports to slurmdbd
# asynchronously, so a task may read "ended, not collected" for a moment.
expected="on SLURM: 2 CANCELLED, not collected, 4 COMPLETED, not collected"
for _ in $(seq 1 60); do
  status_out=$("$GRAINS" campaign status "$C" --db "$CLUSTER")
  echo "$status_out" | grep -q "$expected" && break
  sleep 0.5
done
echo "$status_out" | grep "on SLURM:" || true
echo "$status_out" | grep -q "$expected" \
  || { echo "$status_out"; fail "campaign status should show sacct's CANCELLED (2 jobs) and COMPLETED (4 jobs)"; }

step "collect"
"$GRAINS" campaign collect "$C" --db "$CLUSTER"
[ "$(sqlite3 "$CLUSTER" "SELECT state FROM jobs WHERE job_id = '$victim_job'")" = pending ] \
  || fail "the cancelled job should be pending (to resume), not $(sqlite3 "$CLUSTER" "SELECT state FROM jobs WHERE job_id = '$victim_job'")"
[ -f "$W/cluster/store.jobs/$victim_job/checkpoint.bin" ] || fail "the cancelled job's checkpoint is gone"
note=$(sqlite3 "$CLUSTER" "SELECT error FROM job_runs WHERE job_id = '$victim_job' AND outcome = 'interrupted'")
echo "  its run's note: $note"
echo "$note" | grep -q "scancel; sacct: CANCELLED" || fail "the interrupted run's note should name scancel from sacct's CANCELLED: $note"
n_done=$(done_jobs "$CLUSTER")
[ "$n_done" -lt 6 ] || fail "all 6 jobs done although one task was cancelled"
again=$("$GRAINS" campaign collect "$C" --db "$CLUSTER")
echo "$again" | grep -q "collected 0 done, 0 failed, 0 interrupted" || fail "a second collect changed something: $again"

step "submit again: only the $((6 - n_done)) unfinished jobs"
out=$("$GRAINS" campaign submit "$C" --slurm --db "$CLUSTER" --jobs-per-task 2 --time 00:20:00 --signal-seconds 60)
echo "$out"
echo "$out" | grep -q "submitted $((6 - n_done)) job" || fail "second submit should submit $((6 - n_done)) jobs"
wait_queue_empty
"$GRAINS" campaign collect "$C" --db "$CLUSTER"
[ "$(done_jobs "$CLUSTER")" = 6 ] || fail "expected 6 done jobs after the resubmission, got $(done_jobs "$CLUSTER")"
out=$("$GRAINS" campaign submit "$C" --slurm --db "$CLUSTER")
echo "$out" | grep -q "nothing to submit" || fail "a third submit should find nothing to submit: $out"

step "the cancelled job resumed from its checkpoint"
runs=$(sqlite3 "$CLUSTER" "SELECT group_concat(outcome || ':' || resumed, ' ') FROM (SELECT outcome, resumed FROM job_runs WHERE job_id = '$victim_job' ORDER BY run)")
echo "  runs of ${victim_job:0:12}: $runs"
[ "$runs" = "interrupted:0 done:1" ] || fail "expected one interrupted run then one resumed done run"

step "same results as the local scheduler, bit for bit"
q="SELECT job_id, quantity, printf('%.17g', mean), printf('%.17g', stderr), printf('%.17g', effective_samples) FROM results ORDER BY job_id, quantity"
diff <(sqlite3 "$LOCAL" "$q") <(sqlite3 "$CLUSTER" "$q") > "$W/results.diff" || { head -20 "$W/results.diff"; fail "results differ from the local run"; }
[ "$(sqlite3 "$CLUSTER" "SELECT count(DISTINCT job_id) FROM results")" = 6 ] || fail "results should cover 6 jobs"
qt="SELECT job_id, count(*), printf('%.17g', sum(strain)) FROM timeseries GROUP BY job_id ORDER BY job_id"
diff <(sqlite3 "$LOCAL" "$qt") <(sqlite3 "$CLUSTER" "$qt") > /dev/null || fail "time series differ from the local run"
for db in "$LOCAL" "$CLUSTER"; do
  [ "$(sqlite3 "$db" "PRAGMA integrity_check")" = ok ] || fail "PRAGMA integrity_check of $db"
done

step "a real time limit: --time 1 --signal-seconds 40 on a task of two runs of minutes"
# slurmctld sends the warning (SIGUSR1 to the task shell, sbatch --signal=B:USR1@40) at one of
# its periodic checks after the limit less 40 s; the first run checkpoints, the task ends by
# itself before the limit (sacct: COMPLETED) and leaves its stop record. Collect's notes must
# name the time limit for both jobs: the one it stopped and the one it did not reach.
sed -e 's/"name": "slurm_check"/"name": "slurm_time_limit"/' -e 's/"measure_strain": 2.0/"measure_strain": 50/' \
    -e 's/"values": \[0.0001, 0.0002\]/"values": [0.0001]/' -e 's/"seeds": 3/"seeds": 2/' "$C" > "$W/time_limit.json"
"$GRAINS" campaign submit "$W/time_limit.json" --slurm --db "$CLUSTER" --jobs-per-task 2 --time 1 --signal-seconds 40 > /dev/null
wait_queue_empty
"$GRAINS" campaign collect "$W/time_limit.json" --db "$CLUSTER" > /dev/null
tl_jobs=$(sqlite3 "$CLUSTER" "SELECT job_id FROM campaign_jobs WHERE campaign = 'slurm_time_limit'")
[ "$(echo "$tl_jobs" | wc -l)" = 2 ] || fail "the time-limit campaign should have 2 jobs: $tl_jobs"
tl_job= unreached_job=
for j in $tl_jobs; do
  if [ -f "$W/cluster/store.jobs/$j/exit_status" ]; then tl_job=$j; else unreached_job=$j; fi
done
[ -n "$tl_job" ] && [ -n "$unreached_job" ] || fail "one job should have run (with a record) and one not: $tl_jobs"
for j in $tl_job $unreached_job; do
  [ "$(sqlite3 "$CLUSTER" "SELECT state FROM jobs WHERE job_id = '$j'")" = pending ] \
    || fail "job ${j:0:12} of the task stopped by the time limit should be pending"
done
[ -f "$W/cluster/store.jobs/$tl_job/checkpoint.bin" ] || fail "the job stopped by the time limit has no checkpoint"
# slurmctld checks time limits every 30 s, so the warning comes 20-50 s into the task, before the
# limit: the run must have had it (the record's third field), not only SLURM's kill at the limit.
record=$(cat "$W/cluster/store.jobs/$tl_job/exit_status")
echo "  its task's record: $record"
[ "$(echo "$record" | awk '{print $1 " " $3}')" = "143 USR1" ] \
  || fail "the run should have had the time-limit warning (SIGUSR1) and checkpointed (exit 143): $record"
task=$(echo "$record" | awk '{print $2}')
[ "$(cat "$W/cluster/store.jobs/slurm/stops/$task" 2>/dev/null)" = USR1 ] \
  || fail "task $task should have left its stop record (USR1) in store.jobs/slurm/stops"
note=$(sqlite3 "$CLUSTER" "SELECT error FROM job_runs WHERE job_id = '$tl_job' AND outcome = 'interrupted'")
echo "  its run's note: $note"
echo "$note" | grep -q "time limit: the task had its warning signal" \
  || fail "the run stopped by the time limit should say so: $note"
note=$(sqlite3 "$CLUSTER" "SELECT error FROM job_runs WHERE job_id = '$unreached_job' AND outcome = 'interrupted'")
echo "  the unreached job's note: $note"
echo "$note" | grep -q "stopped before it reached this job (time limit: the task had its warning signal" \
  || fail "the job the task did not reach should name the time limit: $note"

step "a failing run: its error and attempt count are kept"
cat > "$W/failing.json" <<'EOF'
{
  "name": "slurm_failure",
  "description": "a run that goes unstable (dt near the validation limit, fast shear at phi = 0.62)",
  "base_scene": {
    "particles": {"count": 200, "radii": [1.0, 1.4], "number_fractions": [0.5, 0.5], "seed": 1},
    "contact": {"stiffness": 1.0, "friction": 0.5, "restitution": 0.5},
    "protocol": {"type": "fixed_volume", "phi": 0.62, "shear_rate": 0.2},
    "run": {"dt": 0.46, "transient_strain": 0.2, "measure_strain": 0.5, "sample_every_strain": 0.1}
  },
  "axes": [{"path": "protocol.shear_rate", "values": [0.2]}],
  "seeds": 1
}
EOF
for attempt in 1 2; do
  "$GRAINS" campaign submit "$W/failing.json" --slurm --db "$CLUSTER" --time 5 --signal-seconds 60 > /dev/null
  wait_queue_empty
  "$GRAINS" campaign collect "$W/failing.json" --db "$CLUSTER" > /dev/null 2>&1
  row=$(sqlite3 "$CLUSTER" "SELECT j.state || '|' || j.attempts FROM jobs j JOIN campaign_jobs c USING (job_id) WHERE c.campaign = 'slurm_failure'")
  [ "$row" = "failed|$attempt" ] || fail "after attempt $attempt the failing job should be failed|$attempt, got $row"
done
err=$(sqlite3 "$CLUSTER" "SELECT error FROM jobs j JOIN campaign_jobs c USING (job_id) WHERE c.campaign = 'slurm_failure'")
echo "$err" | grep -q "exit code 3" || fail "the error should name exit code 3: $err"
echo "$err" | grep -q "unstable" || fail "the error should keep the run's diagnosis: $err"
"$GRAINS" campaign status "$W/failing.json" --db "$CLUSTER" | grep -q "attempts 2" || fail "campaign status should show the attempts"
[ "$(sqlite3 "$CLUSTER" "PRAGMA integrity_check")" = ok ] || fail "PRAGMA integrity_check after the failures"

step "PASS: SLURM campaign equals the local one (6 jobs, one task cancelled and resumed), a time limit named, failures recorded"
