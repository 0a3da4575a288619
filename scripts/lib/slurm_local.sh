# A one-node SLURM on this machine, for tests: munged, slurmctld and slurmd with a generated
# configuration in a private directory. Source it, then
#   slurm_local_start DIR     (exports SLURM_CONF; fails with the daemons' own log lines)
#   slurm_local_stop          (stops exactly the daemons slurm_local_start started)
# Needs root (slurmd runs jobs as their user) and Debian's slurm-wlm and munge.

slurm_local_fail() {
  echo "[slurm] cannot start the local SLURM: $*" >&2
  for f in "$SLURM_LOCAL_DIR"/log/*.log; do
    [ -f "$f" ] && { echo "--- $f" >&2; tail -n 20 "$f" >&2; }
  done
  slurm_local_stop
  return 1
}

slurm_local_wait_pid() {  # FILE SECONDS: wait for a daemon's pid file and its process
  local i
  for i in $(seq 1 "$(( $2 * 10 ))"); do
    if [ -s "$1" ] && kill -0 "$(cat "$1")" 2>/dev/null; then return 0; fi
    sleep 0.1
  done
  return 1
}

slurm_local_start() {
  SLURM_LOCAL_DIR=$(realpath -m "$1")
  [ "$(id -u)" -eq 0 ] || { echo "[slurm] the local SLURM needs root (slurmd starts jobs as their user)" >&2; return 1; }
  for b in munged slurmctld slurmd sbatch squeue scontrol; do
    command -v "$b" > /dev/null || { echo "[slurm] $b not found: install slurm-wlm and munge (scripts/setup.sh --slurm)" >&2; return 1; }
  done
  mkdir -p "$SLURM_LOCAL_DIR"/{state,spool,log,run,munge}
  chmod 755 "$SLURM_LOCAL_DIR"
  local host cpus
  host=$(hostname -s)
  cpus=${SLURM_LOCAL_CPUS:-2}

  # munge: a private key and socket, so a munged already running on the machine is left alone.
  chown munge:munge "$SLURM_LOCAL_DIR/munge"
  chmod 700 "$SLURM_LOCAL_DIR/munge"
  dd if=/dev/urandom of="$SLURM_LOCAL_DIR/munge/munge.key" bs=1024 count=1 status=none
  chown munge:munge "$SLURM_LOCAL_DIR/munge/munge.key"
  chmod 400 "$SLURM_LOCAL_DIR/munge/munge.key"
  local sock="$SLURM_LOCAL_DIR/munge/munge.socket"
  runuser -u munge -- munged --key-file="$SLURM_LOCAL_DIR/munge/munge.key" --socket="$sock" \
    --pid-file="$SLURM_LOCAL_DIR/munge/munged.pid" --log-file="$SLURM_LOCAL_DIR/munge/munged.log" \
    --seed-file="$SLURM_LOCAL_DIR/munge/munged.seed" --force \
    || { cat "$SLURM_LOCAL_DIR/munge/munged.log" >&2 2>/dev/null; slurm_local_fail "munged did not start"; return 1; }
  slurm_local_wait_pid "$SLURM_LOCAL_DIR/munge/munged.pid" 10 || { slurm_local_fail "munged did not write its pid file"; return 1; }

  # Ports of our own, so a SLURM already on the machine is not disturbed.
  local port=${SLURM_LOCAL_PORT:-$(( 20000 + RANDOM % 20000 ))}
  cat > "$SLURM_LOCAL_DIR/slurm.conf" <<EOF
ClusterName=grainstest
SlurmctldHost=$host
SlurmctldPort=$port
SlurmdPort=$(( port + 1 ))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$sock
CredType=cred/munge
StateSaveLocation=$SLURM_LOCAL_DIR/state
SlurmdSpoolDir=$SLURM_LOCAL_DIR/spool
SlurmctldPidFile=$SLURM_LOCAL_DIR/run/slurmctld.pid
SlurmdPidFile=$SLURM_LOCAL_DIR/run/slurmd.pid
SlurmctldLogFile=$SLURM_LOCAL_DIR/log/slurmctld.log
SlurmdLogFile=$SLURM_LOCAL_DIR/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SlurmdParameters=config_overrides
ReturnToService=2
KillWait=30
MinJobAge=600
SchedulerParameters=sched_interval=2
NodeName=$host CPUs=$cpus State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
  export SLURM_CONF="$SLURM_LOCAL_DIR/slurm.conf"
  slurmctld -f "$SLURM_CONF" -c || { slurm_local_fail "slurmctld exited"; return 1; }
  slurm_local_wait_pid "$SLURM_LOCAL_DIR/run/slurmctld.pid" 20 || { slurm_local_fail "slurmctld is not running"; return 1; }
  slurmd -f "$SLURM_CONF" || { slurm_local_fail "slurmd exited"; return 1; }
  slurm_local_wait_pid "$SLURM_LOCAL_DIR/run/slurmd.pid" 20 || { slurm_local_fail "slurmd is not running"; return 1; }
  local i state=""
  for i in $(seq 1 60); do
    state=$(sinfo -h -N -o '%T' 2>/dev/null | head -n 1)
    case "$state" in idle|mixed|allocated) echo "[slurm] node $host $state (SLURM_CONF=$SLURM_CONF)"; return 0 ;; esac
    sleep 0.5
  done
  slurm_local_fail "node $host did not become idle (state '$state')"
  return 1
}

slurm_local_stop() {
  [ -n "${SLURM_LOCAL_DIR:-}" ] || return 0
  local f pid
  for f in run/slurmd.pid run/slurmctld.pid munge/munged.pid; do
    [ -s "$SLURM_LOCAL_DIR/$f" ] || continue
    pid=$(cat "$SLURM_LOCAL_DIR/$f")
    kill -TERM "$pid" 2>/dev/null || continue
    for _ in $(seq 1 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "$pid" 2>/dev/null || true
  done
  return 0
}
