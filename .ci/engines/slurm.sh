#!/usr/bin/env bash
# A one-node Slurm cluster on this machine for the opt-in engine tests, without systemd.
#
#   slurm.sh install   apt-get install slurmctld slurmd slurm-client munge (idempotent)
#   slurm.sh start     munged + slurmctld + slurmd in the background; waits until the node is idle
#   slurm.sh env       prints `export SLURM_CONF=...` for the caller to eval
#   slurm.sh stop      cancels jobs, stops every daemon by its PID file; never fails
#
# Everything (config, munge key and socket, state, logs, PID files) lives in one folder,
# $SAFESWIM_SLURM_DIR (default /tmp/safeswim-slurm). The cluster uses its own munge socket
# there (AuthInfo=socket=...), so it neither needs nor disturbs a system munged.
# Run as root (CI is root): SlurmUser=root, jobs run as the submitting user.
set -euo pipefail

DIR="${SAFESWIM_SLURM_DIR:-/tmp/safeswim-slurm}"
CONF="$DIR/slurm.conf"
MUNGE_DIR="$DIR/munge"
SOCKET="$MUNGE_DIR/munge.socket"
LOG_DIR="$DIR/log"
STATE_DIR="$DIR/state"
START_TIMEOUT="${SAFESWIM_SLURM_START_TIMEOUT:-60}"
PACKAGES=(slurmctld slurmd slurm-client munge)
DAEMONS=(munged slurmctld slurmd) # start order; stop goes the other way

log() { echo "slurm.sh: $*" >&2; }
die() {
  log "error: $*"
  exit 1
}

# PID from a PID file if that process is alive and is the named program, else nothing.
live_pid() {
  local name="$1" file="$DIR/$1.pid" pid
  [ -f "$file" ] || return 1
  pid="$(cat "$file" 2>/dev/null || true)"
  [[ "$pid" =~ ^[0-9]+$ ]] || return 1
  kill -0 "$pid" 2>/dev/null || return 1
  [ "$(cat "/proc/$pid/comm" 2>/dev/null || true)" = "$name" ] || return 1
  echo "$pid"
}

print_logs() {
  local f
  for f in "$LOG_DIR"/*; do
    [ -f "$f" ] || continue
    echo "----- $f (last 40 lines)" >&2
    tail -n 40 "$f" >&2 || true
  done
  if command -v sinfo >/dev/null 2>&1 && [ -f "$CONF" ]; then
    echo "----- sinfo" >&2
    SLURM_CONF="$CONF" timeout 10 sinfo -N -l >&2 2>&1 || true
  fi
}

cmd_install() {
  local missing=() p
  for p in "${PACKAGES[@]}"; do
    [ "$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null || true)" = "install ok installed" ] || missing+=("$p")
  done
  if [ "${#missing[@]}" -eq 0 ]; then
    log "already installed: ${PACKAGES[*]} ($(slurmd -V 2>/dev/null || true))"
    return 0
  fi
  export DEBIAN_FRONTEND=noninteractive
  local need_update=0 policy
  for p in "${missing[@]}"; do
    # (no `| grep -q` here: with pipefail its early exit fails the pipeline by SIGPIPE)
    policy="$(apt-cache policy "$p" 2>/dev/null || true)"
    [[ "$policy" =~ Candidate:\ [^\(] ]] || need_update=1
  done
  if [ "$need_update" -eq 1 ]; then
    log "apt-get update (not installable from the current package lists: ${missing[*]})"
    apt-get update -q
  fi
  log "apt-get install ${missing[*]}"
  if ! apt-get install -y -q --no-install-recommends "${missing[@]}"; then
    log "install failed; apt-get update and one more try"
    apt-get update -q
    apt-get install -y -q --no-install-recommends "${missing[@]}"
  fi
  log "installed: $(slurmd -V)"
}

write_conf() {
  local host cpus mem_mb
  host="$(hostname -s)"
  [ -n "$host" ] || die "hostname -s is empty"
  cpus="$(nproc)"
  mem_mb="$(awk '/^MemTotal:/ { printf "%d", $2 / 1024 * 0.9 }' /proc/meminfo)"
  [ "$mem_mb" -gt 0 ] || mem_mb=1000
  cat >"$CONF" <<EOF
# Written by .ci/engines/slurm.sh: a one-node test cluster, no systemd, cgroups or accounting.
ClusterName=safeswim
SlurmctldHost=${host}(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=${SOCKET}
StateSaveLocation=${STATE_DIR}/slurmctld
SlurmdSpoolDir=${STATE_DIR}/slurmd
SlurmctldPidFile=${STATE_DIR}/slurmctld.daemon.pid
SlurmdPidFile=${STATE_DIR}/slurmd.daemon.pid
SlurmctldLogFile=${LOG_DIR}/slurmctld.log
SlurmdLogFile=${LOG_DIR}/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
MpiDefault=none
SwitchType=switch/none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SlurmdParameters=config_overrides
ReturnToService=2
MinJobAge=300
KillWait=5
InactiveLimit=0
SlurmctldTimeout=30
SlurmdTimeout=30
MailProg=/bin/true
NodeName=${host} NodeAddr=127.0.0.1 NodeHostname=${host} CPUs=${cpus} RealMemory=${mem_mb} State=UNKNOWN
PartitionName=debug Nodes=${host} Default=YES MaxTime=INFINITE State=UP
EOF
}

# Start "$@" in the background as daemon $name (foreground mode), output to its log, PID to its file.
spawn() {
  local name="$1"
  shift
  "$@" </dev/null >>"$LOG_DIR/$name.out" 2>&1 &
  echo "$!" >"$DIR/$name.pid"
  log "started $name (pid $!)"
}

cmd_start() {
  command -v slurmctld >/dev/null && command -v slurmd >/dev/null && command -v munged >/dev/null ||
    die "Slurm or munge is not installed: run '$0 install' first"
  [ "$(id -u)" -eq 0 ] || die "start needs root (SlurmUser=root)"
  local t0=$SECONDS n running=0
  for n in "${DAEMONS[@]}"; do live_pid "$n" >/dev/null && running=$((running + 1)); done
  if [ "$running" -eq "${#DAEMONS[@]}" ]; then
    log "already running in $DIR"
  else
    [ "$running" -eq 0 ] || {
      log "some daemons are running, some not: restarting"
      cmd_stop
    }
    # Fresh state each start: no jobs or node state carried over from an earlier run.
    rm -rf "$STATE_DIR" "$LOG_DIR"
    mkdir -p "$DIR" "$MUNGE_DIR" "$LOG_DIR" "$STATE_DIR/slurmctld" "$STATE_DIR/slurmd"
    chmod 755 "$DIR" "$MUNGE_DIR" # munged wants its socket's folder searchable by all
    rm -f "$SOCKET" "$SOCKET.lock"
    if [ ! -s "$MUNGE_DIR/munge.key" ]; then
      if command -v mungekey >/dev/null; then
        mungekey --create --keyfile="$MUNGE_DIR/munge.key"
      else
        dd if=/dev/urandom of="$MUNGE_DIR/munge.key" bs=1024 count=1 status=none
      fi
    fi
    chown root:root "$MUNGE_DIR/munge.key"
    chmod 600 "$MUNGE_DIR/munge.key"
    write_conf

    # munged as root works (0.5.15 needs no --force for it); -F keeps it in the foreground.
    spawn munged munged --foreground --socket="$SOCKET" --key-file="$MUNGE_DIR/munge.key" \
      --pid-file="$MUNGE_DIR/munged.daemon.pid" --seed-file="$MUNGE_DIR/munged.seed" \
      --log-file="$LOG_DIR/munged.log"
    local i
    for i in $(seq 1 50); do
      [ -S "$SOCKET" ] && munge -n -S "$SOCKET" 2>/dev/null | unmunge -S "$SOCKET" >/dev/null 2>&1 && break
      live_pid munged >/dev/null || { print_logs; die "munged exited"; }
      sleep 0.2
    done
    munge -n -S "$SOCKET" | unmunge -S "$SOCKET" >/dev/null || { print_logs; die "munge does not answer on $SOCKET"; }

    spawn slurmctld slurmctld -D -f "$CONF"
    spawn slurmd slurmd -D -f "$CONF" -N "$(hostname -s)"
  fi

  export SLURM_CONF="$CONF"
  local state="" node
  node="$(hostname -s)"
  while :; do
    for n in "${DAEMONS[@]}"; do
      live_pid "$n" >/dev/null || {
        print_logs
        die "$n exited during start"
      }
    done
    state="$(timeout 10 sinfo -h -n "$node" -o '%T' 2>/dev/null | head -n1 || true)"
    [ "$state" = "idle" ] && break
    if [ $((SECONDS - t0)) -ge "$START_TIMEOUT" ]; then
      print_logs
      die "node $node not idle after ${START_TIMEOUT}s (state: '${state:-none}')"
    fi
    sleep 0.5
  done
  log "cluster up in $((SECONDS - t0))s: node $node idle, SLURM_CONF=$CONF"
}

cmd_env() {
  echo "export SLURM_CONF=$CONF"
}

# TERM, up to 10 s, then KILL. Never fails.
stop_pid() {
  local name="$1" pid="$2" i
  kill -TERM "$pid" 2>/dev/null || return 0
  for i in $(seq 1 50); do
    kill -0 "$pid" 2>/dev/null || {
      log "stopped $name (pid $pid)"
      return 0
    }
    sleep 0.2
  done
  log "$name (pid $pid) ignored TERM for 10 s: KILL"
  kill -KILL "$pid" 2>/dev/null || true
}

cmd_stop() {
  set +e
  local n pid i
  if live_pid slurmctld >/dev/null && [ -f "$CONF" ]; then
    # Cancel every job first: slurmstepd and the job's processes are not children of slurmd.
    local jobs
    jobs="$(SLURM_CONF="$CONF" timeout 10 squeue -h -o '%A' 2>/dev/null)"
    if [ -n "$jobs" ]; then
      log "cancelling jobs: $(echo $jobs)"
      # shellcheck disable=SC2086
      SLURM_CONF="$CONF" timeout 10 scancel $jobs 2>/dev/null
      for i in $(seq 1 50); do
        [ -z "$(SLURM_CONF="$CONF" timeout 5 squeue -h -o '%A' 2>/dev/null)" ] && break
        sleep 0.2
      done
    fi
  fi
  for ((i = ${#DAEMONS[@]} - 1; i >= 0; i--)); do
    n="${DAEMONS[$i]}"
    if pid="$(live_pid "$n")"; then
      stop_pid "$n" "$pid"
    fi
    rm -f "$DIR/$n.pid"
  done
  # Job step daemons (and their job processes) left behind, e.g. after slurmctld died: they are
  # not children of slurmd, but they keep our slurmd.log open, which tells them from others.
  local stepds=() victims=() all fds
  for pid in $(pgrep -x slurmstepd 2>/dev/null); do
    fds="$(ls -l "/proc/$pid/fd" 2>/dev/null || true)"
    [[ "$fds" == *"-> $DIR/"* ]] && stepds+=("$pid")
  done
  if [ "${#stepds[@]}" -gt 0 ]; then
    all="$(ps -eo pid=,ppid= 2>/dev/null)"
    victims=("${stepds[@]}")
    for ((i = 0; i < ${#victims[@]}; i++)); do # breadth-first over the children
      victims+=($(awk -v p="${victims[$i]}" '$2 == p { print $1 }' <<<"$all"))
    done
    log "killing leftover job step daemons and their processes: ${victims[*]}"
    kill -KILL "${victims[@]}" 2>/dev/null
  fi
  rm -f "$SOCKET" "$SOCKET.lock"
  set -e
  return 0
}

case "${1:-}" in
install) cmd_install ;;
start) cmd_start ;;
env) cmd_env ;;
stop) cmd_stop ;;
*)
  echo "usage: $0 install|start|env|stop   (folder: \$SAFESWIM_SLURM_DIR, default /tmp/safeswim-slurm)" >&2
  exit 2
  ;;
esac
