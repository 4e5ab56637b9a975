#!/usr/bin/env bash
# A local Ray head with token authentication for the opt-in engine tests.
#
#   ray.sh install   venv $SAFESWIM_RAY_VENV (default /opt/safeswim-ray) with ray[default]==$RAY_VERSION
#   ray.sh start     `ray start --head --block` in the background, token auth on, waits for the Jobs API
#   ray.sh env       prints SAFESWIM_RAY_ADDRESS and SAFESWIM_RAY_TOKEN_FILE export lines to eval
#   ray.sh stop      stops the head by its PID file and checks nothing of it is left; never fails
#
# Everything (token, session folders, logs, PID file) lives in $SAFESWIM_RAY_DIR
# (default /tmp/safeswim-ray), which is also Ray's --temp-dir; ~/.ray is not touched.
# All of Ray listens on 127.0.0.1 only (--node-ip-address, --dashboard-host).
set -euo pipefail

RAY_VERSION="2.61.0"
VENV="${SAFESWIM_RAY_VENV:-/opt/safeswim-ray}"
DIR="${SAFESWIM_RAY_DIR:-/tmp/safeswim-ray}"
PORT="${SAFESWIM_RAY_DASHBOARD_PORT:-8265}"
ADDRESS="http://127.0.0.1:$PORT"
TOKEN_FILE="$DIR/token"
PID_FILE="$DIR/ray.pid"
START_LOG="$DIR/ray-start.log"
START_TIMEOUT="${SAFESWIM_RAY_START_TIMEOUT:-90}"

log() { echo "ray.sh: $*" >&2; }
die() {
  log "error: $*"
  exit 1
}

installed_version() {
  [ -x "$VENV/bin/python" ] && [ -x "$VENV/bin/ray" ] || return 1
  # The dashboard (Jobs API) needs the [default] extra: aiohttp and friends.
  "$VENV/bin/python" -c 'import importlib.metadata as m, aiohttp, aiohttp_cors, opencensus, prometheus_client; print(m.version("ray"))' 2>/dev/null
}

cmd_install() {
  local have t0
  if have="$(installed_version)" && [ "$have" = "$RAY_VERSION" ]; then
    log "already installed: ray[default]==$RAY_VERSION in $VENV"
    return 0
  fi
  t0=$SECONDS
  local py="${SAFESWIM_RAY_PYTHON:-python3}"
  if [ ! -x "$VENV/bin/python" ]; then
    log "creating venv $VENV with $py ($("$py" --version 2>&1))"
    if ! "$py" -m venv "$VENV"; then
      # Debian's own python3 needs python3-venv for ensurepip.
      log "venv failed; installing python3-venv and using /usr/bin/python3"
      rm -rf "$VENV"
      export DEBIAN_FRONTEND=noninteractive
      apt-get install -y -q python3-venv || {
        apt-get update -q
        apt-get install -y -q python3-venv
      }
      /usr/bin/python3 -m venv "$VENV"
    fi
  fi
  log "pip install ray[default]==$RAY_VERSION (about 110 MB of wheels)"
  "$VENV/bin/python" -m pip install -q --disable-pip-version-check --progress-bar off "ray[default]==$RAY_VERSION"
  have="$(installed_version)" || die "ray[default] does not import after install"
  [ "$have" = "$RAY_VERSION" ] || die "installed ray $have, wanted $RAY_VERSION"
  log "installed ray[default]==$RAY_VERSION in $VENV in $((SECONDS - t0))s"
}

# PID from the PID file if that process is alive and is our `ray start`, else nothing.
live_pid() {
  local pid
  [ -f "$PID_FILE" ] || return 1
  pid="$(cat "$PID_FILE" 2>/dev/null || true)"
  [[ "$pid" =~ ^[0-9]+$ ]] || return 1
  kill -0 "$pid" 2>/dev/null || return 1
  local args
  args="$({ tr '\0' ' ' <"/proc/$pid/cmdline"; } 2>/dev/null || true)"
  [[ "$args" == *"ray start --head"* ]] || return 1
  echo "$pid"
}

api_ok() {
  local code
  code="$(curl -s -o /dev/null -w '%{http_code}' --max-time 5 \
    -H "Authorization: Bearer $(cat "$TOKEN_FILE")" "$ADDRESS/$1" 2>/dev/null || true)"
  [ "$code" = "200" ]
}

print_logs() {
  echo "----- $START_LOG (last 60 lines)" >&2
  tail -n 60 "$START_LOG" >&2 2>/dev/null || true
  local f
  for f in "$DIR"/session_latest/logs/{dashboard.log,dashboard.err,gcs_server.err,raylet.err,dashboard_JobHead.err}; do
    [ -s "$f" ] || continue
    echo "----- $f (last 30 lines)" >&2
    tail -n 30 "$f" >&2 || true
  done
}

cmd_start() {
  [ -x "$VENV/bin/ray" ] || die "no Ray in $VENV: run '$0 install' first"
  command -v curl >/dev/null || die "curl is needed"
  local t0=$SECONDS pid
  mkdir -p "$DIR"
  if pid="$(live_pid)"; then
    log "already running (pid $pid)"
  else
    rm -f "$PID_FILE"
    if curl -s -o /dev/null --max-time 2 "$ADDRESS/" 2>/dev/null; then
      die "something already listens on $ADDRESS (another Ray?); stop it or set SAFESWIM_RAY_DASHBOARD_PORT"
    fi
    if [ ! -s "$TOKEN_FILE" ]; then
      # `ray get-auth-token --generate` writes ~/.ray/auth_token; a private HOME keeps root's alone.
      mkdir -p "$DIR/home"
      HOME="$DIR/home" RAY_AUTH_MODE=token "$VENV/bin/ray" get-auth-token --generate >"$TOKEN_FILE.tmp" 2>"$DIR/get-auth-token.log" ||
        {
          cat "$DIR/get-auth-token.log" >&2
          die "ray get-auth-token --generate failed"
        }
      chmod 600 "$TOKEN_FILE.tmp"
      mv "$TOKEN_FILE.tmp" "$TOKEN_FILE"
      rm -rf "$DIR/home"
    fi
    [ -s "$TOKEN_FILE" ] || die "empty token file $TOKEN_FILE"
    # setsid: one new session whose leader is the `ray start --block` process; its PID goes to
    # the PID file before exec, so the file names exactly that process. Drain timeout 0: SIGTERM
    # tears the node down at once instead of draining for 30 s. Jobs run in $DIR as cwd and
    # inherit this environment.
    (
      cd "$DIR"
      export RAY_AUTH_MODE=token RAY_AUTH_TOKEN_PATH="$TOKEN_FILE" RAY_USAGE_STATS_ENABLED=0 \
        RAY_GRACEFUL_SHUTDOWN_DRAIN_TIMEOUT_S=0 RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0
      exec setsid bash -c 'echo $$ >"$0"; exec "$@"' "$PID_FILE" \
        "$VENV/bin/ray" start --head --block --node-ip-address=127.0.0.1 --num-cpus="$(nproc)" \
        --include-dashboard=true --dashboard-host=127.0.0.1 --dashboard-port="$PORT" \
        --disable-usage-stats --temp-dir="$DIR"
    ) </dev/null >"$START_LOG" 2>&1 &
    local i
    for i in $(seq 1 50); do
      [ -s "$PID_FILE" ] && break
      sleep 0.1
    done
    log "started ray start --head --block (pid $(cat "$PID_FILE" 2>/dev/null || echo '?'))"
  fi
  # Ready when the dashboard answers with the token and the Jobs API lists jobs.
  while ! { api_ok api/version && api_ok api/jobs/; }; do
    if ! live_pid >/dev/null; then
      print_logs
      cmd_stop
      die "ray start exited during start"
    fi
    if [ $((SECONDS - t0)) -ge "$START_TIMEOUT" ]; then
      print_logs
      cmd_stop
      die "the Jobs API at $ADDRESS did not answer within ${START_TIMEOUT}s"
    fi
    sleep 0.5
  done
  log "Ray up in $((SECONDS - t0))s: $ADDRESS, token in $TOKEN_FILE"
}

cmd_env() {
  echo "export SAFESWIM_RAY_ADDRESS=$ADDRESS"
  echo "export SAFESWIM_RAY_TOKEN_FILE=$TOKEN_FILE"
}

# PIDs of processes left from our head: its session (setsid); or carrying our token path in their
# environment, which every process Ray starts inherits, job entrypoints included (they run in a
# session of their own); or naming our temp folder on their command line.
leftovers() {
  local sid="$1" pid s args envs
  while read -r pid s; do
    [ "$pid" = "$$" ] && continue
    if [ -n "$sid" ] && [ "$s" = "$sid" ]; then
      echo "$pid"
      continue
    fi
    envs="$({ tr '\0' '\n' <"/proc/$pid/environ"; } 2>/dev/null || true)"
    if [[ $'\n'"$envs"$'\n' == *$'\n'"RAY_AUTH_TOKEN_PATH=$TOKEN_FILE"$'\n'* ]]; then
      echo "$pid"
      continue
    fi
    args="$({ tr '\0' ' ' <"/proc/$pid/cmdline"; } 2>/dev/null || true)"
    case "$args" in *"$DIR/session_"* | *"--temp-dir=$DIR"*) echo "$pid" ;; esac
  done < <(ps -eo pid=,sid= 2>/dev/null)
}

describe() { # PID... -> "PID(name) ..."
  local p out=""
  for p in "$@"; do out+="$p($({ cat "/proc/$p/comm"; } 2>/dev/null || echo gone)) "; done
  echo "$out"
}

wait_gone() { # wait_gone SECONDS PID...: 0 when all are gone
  local n=$(($1 * 5)) p alive
  shift
  while :; do
    alive=0
    for p in "$@"; do kill -0 "$p" 2>/dev/null && alive=1; done
    [ "$alive" -eq 0 ] && return 0
    n=$((n - 1))
    [ "$n" -gt 0 ] || return 1
    sleep 0.2
  done
}

cmd_stop() {
  set +e
  local pid="" sid="" rest
  pid="$(live_pid)"
  # Session id = the leader's PID. Used only while that PID is our head or is free: the kernel
  # does not hand out a PID again while processes of its session remain.
  [ -f "$PID_FILE" ] && sid="$(cat "$PID_FILE" 2>/dev/null)"
  [[ "$sid" =~ ^[0-9]+$ ]] || sid=""
  if [ -n "$sid" ] && [ -z "$pid" ] && kill -0 "$sid" 2>/dev/null; then sid=""; fi
  if [ -n "$pid" ]; then
    kill -TERM "$pid" 2>/dev/null
    if wait_gone 20 "$pid"; then
      log "stopped ray start --block (pid $pid)"
    else
      log "ray start (pid $pid) ignored TERM for 20 s: KILL"
      kill -KILL "$pid" 2>/dev/null
    fi
  fi
  rest="$(leftovers "$sid")"
  if [ -n "$rest" ]; then
    # shellcheck disable=SC2086
    log "left behind after the head stopped, TERM: $(describe $rest)"
    kill -TERM $rest 2>/dev/null
    # shellcheck disable=SC2086
    wait_gone 10 $rest || kill -KILL $rest 2>/dev/null
    sleep 0.5
    rest="$(leftovers "$sid")"
  fi
  if [ -n "$rest" ] && [ -x "$VENV/bin/ray" ]; then
    log "processes still remain ($(describe $rest)): falling back to 'ray stop --force'"
    "$VENV/bin/ray" stop --force >&2 2>&1
  fi
  rm -f "$PID_FILE"
  set -e
  return 0
}

case "${1:-}" in
install) cmd_install ;;
start) cmd_start ;;
env) cmd_env ;;
stop) cmd_stop ;;
*)
  echo "usage: $0 install|start|env|stop   (venv: \$SAFESWIM_RAY_VENV, folder: \$SAFESWIM_RAY_DIR)" >&2
  exit 2
  ;;
esac
