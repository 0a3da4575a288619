# A one-node SLURM on this machine, for tests: munged, slurmctld and slurmd with a generated
# configuration in a private directory. Source it, then
#   slurm_local_start DIR     (exports SLURM_CONF; fails with the daemons' own log lines)
#   slurm_local_stop          (stops exactly the daemons slurm_local_start started)
# With SLURM_LOCAL_ACCOUNTING=1 it also keeps job accounting, as production clusters do, so that
# sacct answers: a private MariaDB (its own data directory, socket and port on 127.0.0.1) and
# slurmdbd, with the cluster registered before slurmctld starts.
# Needs root (slurmd runs jobs as their user) and Debian's slurm-wlm and munge; accounting also
# needs slurmdbd and mariadb-server (scripts/setup.sh --slurm installs all of them).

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
  local accounting=${SLURM_LOCAL_ACCOUNTING:-0} b
  local needed="munged slurmctld slurmd sbatch squeue scontrol"
  [ "$accounting" = 1 ] && needed="$needed slurmdbd sacctmgr sacct mariadbd mariadb-install-db mariadb"
  for b in $needed; do
    command -v "$b" > /dev/null || { echo "[slurm] $b not found: install slurm-wlm, munge, slurmdbd and mariadb-server (scripts/setup.sh --slurm)" >&2; return 1; }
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

  # Ports of our own, so a SLURM already on the machine is not disturbed: slurmctld, slurmd, and
  # with accounting slurmdbd and MariaDB.
  local port=${SLURM_LOCAL_PORT:-$(( 20000 + RANDOM % 20000 ))}
  local accounting_conf="AccountingStorageType=accounting_storage/none"
  if [ "$accounting" = 1 ]; then
    slurm_local_start_accounting "$host" "$(( port + 2 ))" "$(( port + 3 ))" "$sock" || return 1
    accounting_conf="AccountingStorageType=accounting_storage/slurmdbd
AccountingStorageHost=$host
AccountingStoragePort=$(( port + 2 ))
AccountingStoragePass=$sock"   # for slurmdbd, the munge socket to use
  fi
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
$accounting_conf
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
  if [ "$accounting" = 1 ]; then
    sacctmgr -i add cluster grainstest > "$SLURM_LOCAL_DIR/log/sacctmgr.log" 2>&1 \
      || { cat "$SLURM_LOCAL_DIR/log/sacctmgr.log" >&2; slurm_local_fail "sacctmgr could not register the cluster"; return 1; }
  fi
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

# MariaDB and slurmdbd for slurm_local_start (HOST DBD_PORT DB_PORT MUNGE_SOCKET). slurmdbd reads
# slurmdbd.conf from the directory of SLURM_CONF.
slurm_local_start_accounting() {
  local host=$1 dbd_port=$2 db_port=$3 sock=$4 db="$SLURM_LOCAL_DIR/mariadb"
  mkdir -p "$db/data" "$db/run"
  chown -R mysql:mysql "$db"
  mariadb-install-db --no-defaults --user=mysql --datadir="$db/data" --auth-root-authentication-method=socket \
    --skip-test-db > "$SLURM_LOCAL_DIR/log/mariadb-install.log" 2>&1 \
    || { cat "$SLURM_LOCAL_DIR/log/mariadb-install.log" >&2; slurm_local_fail "mariadb-install-db failed"; return 1; }
  # Its error log is opened after it becomes mysql: the file is made for it.
  install -o mysql -g mysql -m 644 /dev/null "$SLURM_LOCAL_DIR/log/mariadb.log"
  mariadbd --no-defaults --user=mysql --datadir="$db/data" --socket="$db/run/mysqld.sock" --port="$db_port" \
    --bind-address=127.0.0.1 --skip-name-resolve --pid-file="$db/run/mysqld.pid" \
    --log-error="$SLURM_LOCAL_DIR/log/mariadb.log" --innodb-buffer-pool-size=32M > /dev/null 2>&1 &
  # Its pid as started (mariadbd does not fork), so slurm_local_stop finds it even if it never
  # wrote its own pid file.
  echo $! > "$SLURM_LOCAL_DIR/run/mariadbd.pid"
  local i
  for i in $(seq 1 300); do
    [ -S "$db/run/mysqld.sock" ] && break
    kill -0 "$(cat "$SLURM_LOCAL_DIR/run/mariadbd.pid")" 2>/dev/null || { slurm_local_fail "MariaDB exited"; return 1; }
    sleep 0.1
  done
  [ -S "$db/run/mysqld.sock" ] || { slurm_local_fail "MariaDB did not open its socket in 30 s"; return 1; }
  mariadb --no-defaults --socket="$db/run/mysqld.sock" -u root -e \
    "CREATE USER 'slurm'@'127.0.0.1' IDENTIFIED BY 'grainstest'; GRANT ALL ON slurm_acct_db.* TO 'slurm'@'127.0.0.1';" \
    || { slurm_local_fail "could not create MariaDB's slurm user"; return 1; }
  cat > "$SLURM_LOCAL_DIR/slurmdbd.conf" <<EOF
AuthType=auth/munge
AuthInfo=socket=$sock
DbdHost=$host
DbdPort=$dbd_port
SlurmUser=root
StorageType=accounting_storage/mysql
StorageHost=127.0.0.1
StoragePort=$db_port
StorageUser=slurm
StoragePass=grainstest
StorageLoc=slurm_acct_db
PidFile=$SLURM_LOCAL_DIR/run/slurmdbd.pid
LogFile=$SLURM_LOCAL_DIR/log/slurmdbd.log
EOF
  chmod 600 "$SLURM_LOCAL_DIR/slurmdbd.conf"
  SLURM_CONF="$SLURM_LOCAL_DIR/slurm.conf" slurmdbd || { slurm_local_fail "slurmdbd exited"; return 1; }
  slurm_local_wait_pid "$SLURM_LOCAL_DIR/run/slurmdbd.pid" 30 || { slurm_local_fail "slurmdbd is not running"; return 1; }
  # Ready once it listens (it creates its tables first).
  for i in $(seq 1 300); do
    (exec 3<> "/dev/tcp/$host/$dbd_port") 2> /dev/null && return 0
    sleep 0.1
  done
  slurm_local_fail "slurmdbd does not listen on port $dbd_port"
  return 1
}

slurm_local_stop() {
  [ -n "${SLURM_LOCAL_DIR:-}" ] || return 0
  local f pid
  for f in run/slurmd.pid run/slurmctld.pid run/slurmdbd.pid run/mariadbd.pid munge/munged.pid; do
    [ -s "$SLURM_LOCAL_DIR/$f" ] || continue
    pid=$(cat "$SLURM_LOCAL_DIR/$f")
    kill -TERM "$pid" 2>/dev/null || continue
    for _ in $(seq 1 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "$pid" 2>/dev/null || true
  done
  return 0
}
