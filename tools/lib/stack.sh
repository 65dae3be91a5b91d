# Shell functions that start and stop the vlp streaming pipeline on one machine:
#   vlp-demod, vlp-allan, vlp-track, and per receiver i one vlp-mcu-sim (id rx<i>, on a
#   pty linked at $VLP_STACK_DIR/pty/rx<i>) feeding one vlp-acquire.
# Sourced by tools/demo, tools/bench-pipeline and tests/integration/test_demo*.sh.
#
# Settings (environment, set before calling vlp_stack_start):
#   VLP_BIN        directory of the executables (required)
#   VLP_STACK_DIR  logs/, state/ and pty/ go here (required; created)
#   VLP_DOMAIN     DDS domain id of every process (default 17)
#   VLP_MAP        room map TOML (default deploy/maps/paper-darkroom.toml)
#   VLP_RATE_HZ    RSS frames per second per receiver (default 10)
#   VLP_ALLAN_ARGS extra vlp-allan arguments, split at spaces (default none)
#   VLP_TRUTH_RATE_HZ  truth topic rate of each vlp-mcu-sim (default 20); 0: the simulators
#                  are no DDS participants at all, as real receiver MCUs are not
#   VLP_STOP_TIMEOUT_S  SIGTERM grace before SIGKILL in vlp_stack_stop (default 5)
#   VLP_SECURITY_DIR    DDS Security: a tools/make-pki output directory; each process then
#                  runs with its identity's NAME/security.xml appended to CYCLONEDDS_URI
#                  (vlp-demod, vlp-allan, vlp-track, vlp-acquire, vlp-mcu-sim)
# CYCLONEDDS_URI defaults to the loopback-only configuration of tools/.
#
# vlp_stack_start N   starts the services and N receivers; records every pid
# vlp_stack_check     returns 1 (after printing the name and log tail) if one died
# vlp_stack_stop      SIGTERM to all (receivers first), wait, SIGKILL after the timeout

VLP_ROOT=${VLP_ROOT:-$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)}
: "${CYCLONEDDS_URI:=file://$VLP_ROOT/tools/cyclonedds-loopback.xml}"
export CYCLONEDDS_URI

VLP_STACK_NAMES=()  # parallel arrays: process name, pid
VLP_STACK_PIDS=()

vlp_stack_log() { echo "[stack] $*" >&2; }

# Path of receiver i (1-based): the paper's triangle for rx1, then alternating squares
# and crosses of different insets, all inside the 5 m x 5 m room at 0.5-0.8 m/s.
vlp_stack_rx_args() {
  local i=$1
  if ((i == 1)); then
    echo "--path triangle --speed 0.5 --dwell 1"
    return
  fi
  local m lo hi
  m=$(awk -v i="$i" 'BEGIN { printf "%.2f", 0.8 + 0.15 * ((int(i / 2)) % 8) }')
  hi=$(awk -v m="$m" 'BEGIN { printf "%.2f", 5 - m }')
  lo=$m
  if ((i % 2 == 0)); then
    echo "--path waypoints --waypoints $lo,$lo;$hi,$lo;$hi,$hi;$lo,$hi --speed 0.8 --dwell 2"
  else
    echo "--path waypoints --waypoints $lo,2.5;2.5,$hi;$hi,2.5;2.5,$lo --speed 0.6 --dwell 1"
  fi
}

# vlp_stack_spawn NAME CMD...: runs CMD in the background, output to logs/NAME.log.
# With VLP_SECURITY_DIR, as the identity NAME without its -rx<i> suffix.
vlp_stack_spawn() {
  local name=$1 uri=$CYCLONEDDS_URI
  shift
  if [[ -n ${VLP_SECURITY_DIR:-} ]]; then uri+=",file://$VLP_SECURITY_DIR/${name%-rx*}/security.xml"; fi
  CYCLONEDDS_URI=$uri "$@" >"$VLP_STACK_DIR/logs/$name.log" 2>&1 &
  VLP_STACK_NAMES+=("$name")
  VLP_STACK_PIDS+=("$!")
}


vlp_stack_start() {
  local n=${1:?receiver count}
  : "${VLP_BIN:?VLP_BIN: directory of the vlp executables}"
  : "${VLP_STACK_DIR:?VLP_STACK_DIR: directory for logs, state and ptys}"
  VLP_DOMAIN=${VLP_DOMAIN:-17}
  VLP_MAP=${VLP_MAP:-$VLP_ROOT/deploy/maps/paper-darkroom.toml}
  VLP_RATE_HZ=${VLP_RATE_HZ:-10}
  local exe
  for exe in vlp-demod vlp-allan vlp-track vlp-acquire vlp-mcu-sim vlp; do
    [[ -x $VLP_BIN/$exe ]] || { vlp_stack_log "missing $VLP_BIN/$exe (build it first)"; return 1; }
  done
  mkdir -p "$VLP_STACK_DIR/logs" "$VLP_STACK_DIR/state" "$VLP_STACK_DIR/pty"
  local d=(--domain "$VLP_DOMAIN")
  vlp_stack_spawn vlp-demod "$VLP_BIN/vlp-demod" "${d[@]}" --map "$VLP_MAP" --rate-hz "$VLP_RATE_HZ"
  local allan_args=()
  IFS=' ' read -r -a allan_args <<<"${VLP_ALLAN_ARGS:-}"
  vlp_stack_spawn vlp-allan "$VLP_BIN/vlp-allan" "${d[@]}" --rate-hz "$VLP_RATE_HZ" \
    --state-dir "$VLP_STACK_DIR/state" "${allan_args[@]}"
  vlp_stack_spawn vlp-track "$VLP_BIN/vlp-track" "${d[@]}" --map "$VLP_MAP"
  local i link args
  for ((i = 1; i <= n; i++)); do
    link=$VLP_STACK_DIR/pty/rx$i
    rm -f "$link"
    IFS=' ' read -r -a args <<<"$(vlp_stack_rx_args "$i")"
    vlp_stack_spawn "vlp-mcu-sim-rx$i" "$VLP_BIN/vlp-mcu-sim" "${d[@]}" --map "$VLP_MAP" \
      --id "rx$i" --link "$link" --seed "$i" --truth-rate-hz "${VLP_TRUTH_RATE_HZ:-20}" "${args[@]}"
    vlp_stack_spawn "vlp-acquire-rx$i" "$VLP_BIN/vlp-acquire" "${d[@]}" --device "$link" --receiver-id "rx$i"
  done
  vlp_stack_log "started ${#VLP_STACK_PIDS[@]} processes (domain $VLP_DOMAIN, $n receivers, logs in $VLP_STACK_DIR/logs)"
}

# vlp_stack_fail MESSAGE: for tests: prints FAIL and the tail of every log, exits 1.
vlp_stack_fail() {
  echo "FAIL: $*" >&2
  local f
  for f in "$VLP_STACK_DIR"/logs/*.log; do
    echo "--- $(basename "$f") (last lines)" >&2
    tail -n 8 "$f" >&2
  done
  exit 1
}

vlp_stack_alive() {
  local pid=$1 state
  kill -0 "$pid" 2>/dev/null || return 1
  state=$(awk '{ print $3 }' "/proc/$pid/stat" 2>/dev/null) || return 1
  [[ $state != Z ]]
}

vlp_stack_check() {
  local k dead=0
  for k in "${!VLP_STACK_PIDS[@]}"; do
    if ! vlp_stack_alive "${VLP_STACK_PIDS[$k]}"; then
      local name=${VLP_STACK_NAMES[$k]} rc=0
      wait "${VLP_STACK_PIDS[$k]}" 2>/dev/null || rc=$?
      vlp_stack_log "$name (pid ${VLP_STACK_PIDS[$k]}) died early, exit status $rc; last lines of its log:"
      tail -n 15 "$VLP_STACK_DIR/logs/$name.log" | sed 's/^/    /' >&2
      dead=1
    fi
  done
  return $dead
}

# Waits until every pid in $@ is gone or timeout_s passed; prints the ones left.
vlp_stack_wait_gone() {
  local timeout_s=$1 pid left
  shift
  local deadline=$((SECONDS + timeout_s))
  while :; do
    left=()
    for pid in "$@"; do
      if vlp_stack_alive "$pid"; then left+=("$pid"); fi
    done
    if ((${#left[@]} == 0 || SECONDS >= deadline)); then break; fi
    sleep 0.1
  done
  echo "${left[*]}"
}

vlp_stack_stop() {
  if ((${#VLP_STACK_PIDS[@]} == 0)); then return 0; fi
  local k pids=() left
  # Receivers first (their last frames drain into the services), services last.
  for ((k = ${#VLP_STACK_PIDS[@]} - 1; k >= 0; k--)); do
    pids+=("${VLP_STACK_PIDS[$k]}")
    kill -TERM "${VLP_STACK_PIDS[$k]}" 2>/dev/null || true
  done
  left=$(vlp_stack_wait_gone "${VLP_STOP_TIMEOUT_S:-5}" "${pids[@]}")
  if [[ -n $left ]]; then
    for k in "${!VLP_STACK_PIDS[@]}"; do
      if [[ " $left " == *" ${VLP_STACK_PIDS[$k]} "* ]]; then
        vlp_stack_log "${VLP_STACK_NAMES[$k]} ignored SIGTERM for ${VLP_STOP_TIMEOUT_S:-5} s: SIGKILL"
      fi
    done
    # shellcheck disable=SC2086
    kill -KILL $left 2>/dev/null || true
  fi
  for k in "${!VLP_STACK_PIDS[@]}"; do wait "${VLP_STACK_PIDS[$k]}" 2>/dev/null || true; done
  VLP_STACK_NAMES=()
  VLP_STACK_PIDS=()
}
