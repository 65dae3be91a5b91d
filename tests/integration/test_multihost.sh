#!/usr/bin/env bash
# The pipeline on three hosts, each a network namespace this test creates (root only):
#   usage: test_multihost.sh BIN_DIR SCRATCH_DIR
#
#   receiver host  vlp-mcu-sim (on a pty) + vlp-acquire       \
#   server host    vlp-demod, vlp-allan, vlp-track             +- veth -- bridge (its own namespace)
#   consumer host  vlp monitor                                /
#
# The hosts take the peer addresses of deploy/config/cyclonedds.xml (192.0.2.10-12, a
# documentation range) and run with that file unchanged: unicast discovery to the peers,
# multicast off, the interface chosen by its subnet. The namespaces have no route and no
# link outside themselves; they are deleted at the end, also on failure or interrupt.
#
# Checks:
# - every fix vlp-track publishes reaches the consumer host: its count equals that of a
#   witness reader on the server host itself, and the number of RSS frames (one fix each);
# - a 5 s cut of the receiver host's link (ip link set down, then up) costs exactly the
#   sample blocks sent during it and nothing else: vlp-acquire loses no serial frame and
#   does not reconnect; vlp-demod counts one gap, of as many blocks as 100 blocks/s fit in
#   the cut (between the shortest and the longest the test's timing of `ip` allows, +-1
#   block); the RSS windows (source_seq, exact block numbers) run in steps of 10 blocks
#   except one break, from the last window before the lost blocks to the first after
#   them and one window's refill; no other drop anywhere; no process restarts;
# - the latency p50 across the hosts is within 1 ms of the same pipeline's on loopback,
#   measured first in this run.
# Figures are printed as "figure: ..." lines (README, "Several hosts").
set -euo pipefail

bin=${1:?BIN_DIR}
scratch=${2:?SCRATCH_DIR}
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=$(cd "$here/../.." && pwd)
template=$root/deploy/config/cyclonedds.xml
domain=114
loopback_s=15
cut_s=5
block_rate_hz=100  # vlp-mcu-sim: 330 samples per frame at 33 kHz, one SampleBlock per frame

skip() { echo "SKIP: test_multihost: $*"; exit 77; }
[[ $(id -u) -eq 0 ]] || skip "needs root to create network namespaces (CI runs as root)"
command -v ip >/dev/null || skip "needs iproute2 (ip)"

tag=vlpmh$$
ns_br=$tag-br ns_rx=$tag-rx ns_srv=$tag-srv ns_con=$tag-con
rm -rf "$scratch"
mkdir -p "$scratch"
export VLP_BIN=$bin VLP_STACK_DIR=$scratch/loopback VLP_DOMAIN=$domain
# shellcheck source=../../tools/lib/stack.sh
source "$root/tools/lib/stack.sh"

cleanup() {
  vlp_stack_stop
  local ns
  for ns in "$ns_rx" "$ns_srv" "$ns_con" "$ns_br"; do ip netns del "$ns" 2>/dev/null || true; done
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

failures=0
ok() { echo "ok: $*"; }
bad() { echo "FAIL: $*" >&2; failures=$((failures + 1)); }
fail() {
  echo "FAIL: $*" >&2
  local f
  for f in "$scratch"/*/logs/*.log; do
    [[ -f $f ]] || continue
    echo "--- ${f#"$scratch"/} (last lines)" >&2
    tail -n 8 "$f" >&2
  done
  exit 1
}
expect() {  # expect DESCRIPTION JSON JQ_BOOLEAN
  if jq -e "$3" >/dev/null 2>&1 <<<"$2"; then ok "$1"; else bad "$1: $2"; fi
}

# --- the template's addresses -------------------------------------------------------------
net=$(grep -o '<NetworkInterface address="[0-9.]*"' "$template" | cut -d'"' -f2)
mapfile -t peers < <(grep -o '<Peer address="[0-9.]*"' "$template" | cut -d'"' -f2)
[[ $net == *.0 ]] || fail "$template: NetworkInterface address '$net' is not a subnet (host part 0)"
((${#peers[@]} >= 3)) || fail "$template: want at least 3 <Peer> addresses, found ${#peers[@]}"
addr_rx=${peers[0]} addr_srv=${peers[1]} addr_con=${peers[2]}
for a in "$addr_rx" "$addr_srv" "$addr_con"; do
  [[ ${a%.*}.0 == "$net" ]] || fail "$template: peer $a is not in $net/24"
done

# --- the namespaces first: where they cannot be made, skip before running anything --------
for ns in "$ns_br" "$ns_rx" "$ns_srv" "$ns_con"; do
  ip netns add "$ns" || skip "cannot create network namespaces here (ip netns add $ns failed)"
  ip -n "$ns" link set lo up
  # No IPv6: no router solicitations or MLD reports, nothing but vlp's unicast on the wire.
  ip netns exec "$ns" sysctl -qw net.ipv6.conf.all.disable_ipv6=1 net.ipv6.conf.default.disable_ipv6=1 2>/dev/null || true
done
# --- 1. reference: the same pipeline (one receiver) on loopback, in this run ---------------
vlp_stack_start 1
"$bin/vlp" monitor --domain $domain --seconds $loopback_s --live never --json >"$scratch/loopback-monitor.txt" ||
  fail "loopback monitor"
vlp_stack_check || fail "a process of the loopback stack died"
vlp_stack_stop
loopback=$(tail -n 1 "$scratch/loopback-monitor.txt")
expect "loopback reference: fixes, no frame lost" "$loopback" '.per_receiver.rx1.fixes > 0 and .frames_lost == 0'

# --- 2. three hosts on a bridge -----------------------------------------------------------
ip -n "$ns_br" link add br0 type bridge
ip -n "$ns_br" link set br0 up
host_ns() { case $1 in rx) echo "$ns_rx" ;; srv) echo "$ns_srv" ;; con) echo "$ns_con" ;; esac; }
for h in rx srv con; do
  ns=$(host_ns $h)
  addr_var=addr_$h
  ip -n "$ns" link add eth0 type veth peer name "$h" netns "$ns_br"
  ip -n "$ns_br" link set "$h" master br0 up
  ip -n "$ns" addr add "${!addr_var}/24" dev eth0
  ip -n "$ns" link set eth0 multicast off up
done
# Only the connected subnet is reachable from a host; the bridge namespace has no address.
for h in rx srv con; do
  routes=$(ip -n "$(host_ns $h)" -4 route show)
  [[ $routes == "$net/24 dev eth0 "* && $(wc -l <<<"$routes") -eq 1 ]] ||
    fail "host $h: unexpected routes: $routes"
done
[[ -z $(ip -n "$ns_br" -4 addr show scope global) ]] || fail "the bridge namespace has an IPv4 address"
ok "three hosts $addr_rx, $addr_srv, $addr_con on a bridge, no route elsewhere"

# Per host: the template unchanged, plus a trace of the configuration Cyclone applied.
for h in rx srv con; do
  cat >"$scratch/trace-$h.xml" <<EOF
<CycloneDDS xmlns="https://cdds.io/config"><Domain Id="any"><Tracing>
  <Verbosity>config</Verbosity><OutputFile>$scratch/cdds-$h-\${CYCLONEDDS_PID}.log</OutputFile>
</Tracing></Domain></CycloneDDS>
EOF
done
uri_of() { echo "file://$template,file://$scratch/trace-$1.xml"; }
on() {  # on HOST NAME CMD...: CMD in HOST's namespace with HOST's configuration
  local h=$1 name=$2
  shift 2
  CYCLONEDDS_URI=$(uri_of "$h") vlp_stack_spawn "$name" ip netns exec "$(host_ns "$h")" "$@"
}

export VLP_STACK_DIR=$scratch/hosts
mkdir -p "$VLP_STACK_DIR/logs" "$VLP_STACK_DIR/state" "$VLP_STACK_DIR/pty"
map=$root/deploy/maps/paper-darkroom.toml
d=(--domain "$domain")
watch_s=30
on srv vlp-demod "$bin/vlp-demod" "${d[@]}" --map "$map" --rate-hz 10
on srv vlp-allan "$bin/vlp-allan" "${d[@]}" --rate-hz 10 --state-dir "$VLP_STACK_DIR/state"
on srv vlp-track "$bin/vlp-track" "${d[@]}" --map "$map"
# Two readers of every fix: the consumer host's monitor and a witness on the server host.
CYCLONEDDS_URI=$(uri_of con) ip netns exec "$ns_con" "$bin/vlp" monitor "${d[@]}" --seconds $watch_s \
  --live never --json >"$scratch/hosts-monitor.txt" 2>"$scratch/hosts-monitor.err" &
monitor=$!
CYCLONEDDS_URI=$(uri_of srv) ip netns exec "$ns_srv" "$bin/vlp-security-probe" "${d[@]}" --seconds $watch_s \
  read fix >"$scratch/witness.json" 2>"$scratch/witness.err" &
witness=$!
# And of every RSS frame: their source_seq (the last block of each window) shows which
# windows exist.
CYCLONEDDS_URI=$(uri_of srv) ip netns exec "$ns_srv" "$bin/vlp-security-probe" "${d[@]}" --seconds $watch_s \
  read rss >"$scratch/witness-rss.json" 2>"$scratch/witness-rss.err" &
witness_rss=$!
sleep 2
read -r -a path <<<"$(vlp_stack_rx_args 1)"
on rx vlp-mcu-sim "$bin/vlp-mcu-sim" "${d[@]}" --map "$map" --id rx1 --link "$VLP_STACK_DIR/pty/rx1" --seed 1 "${path[@]}"
on rx vlp-acquire "$bin/vlp-acquire" "${d[@]}" --device "$VLP_STACK_DIR/pty/rx1" --receiver-id rx1
load_before=$(cut -d' ' -f1-3 /proc/loadavg)
sleep 10
vlp_stack_check || fail "a process died before the cut"

# The link is surely down from t1 to t2, and at most from t0 to t3: the kernel brings
# the carrier up after `link set up` returns (a work queue that a loaded machine runs
# late, once 0.5 s), so t3 is when the interface reports state UP.
t0=$(date +%s%N)
ip -n "$ns_rx" link set eth0 down
t1=$(date +%s%N)
sleep $cut_s
t2=$(date +%s%N)
ip -n "$ns_rx" link set eth0 up
for _ in $(seq 500); do
  [[ $(ip -n "$ns_rx" -o link show eth0) == *"state UP"* ]] && break
  sleep 0.01
done
t3=$(date +%s%N)
cut_min_ms=$(((t2 - t1) / 1000000)) cut_max_ms=$(((t3 - t0) / 1000000))
echo "link of the receiver host down for $cut_min_ms..$cut_max_ms ms"
sleep 10
vlp_stack_check || fail "a process died after the cut"
# The receiver host stops first; its last fixes drain to both readers before they end.
rx_pids=()
for k in "${!VLP_STACK_NAMES[@]}"; do
  case ${VLP_STACK_NAMES[$k]} in vlp-mcu-sim | vlp-acquire) rx_pids+=("${VLP_STACK_PIDS[$k]}") ;; esac
done
kill -TERM "${rx_pids[@]}"
wait $monitor || fail "consumer monitor: $(tail -n 3 "$scratch/hosts-monitor.err")"
wait $witness || fail "witness: $(tail -n 3 "$scratch/witness.err")"
wait $witness_rss || fail "rss witness: $(tail -n 3 "$scratch/witness-rss.err")"
vlp_stack_stop  # the services log their drop totals when they stop
hosts=$(tail -n 1 "$scratch/hosts-monitor.txt")
witness_json=$(cat "$scratch/witness.json")
echo "hosts: $(grep '^  all' "$scratch/hosts-monitor.txt" || true)"

# --- checks -------------------------------------------------------------------------------
traces=("$scratch"/cdds-*.log)
((${#traces[@]} >= 6)) || fail "expected a Cyclone trace per process, found ${#traces[@]}"
if grep -L 'selected interfaces: eth0' "${traces[@]}" | grep -q .; then
  bad "a process did not select eth0 by its subnet: $(grep -L 'selected interfaces: eth0' "${traces[@]}")"
else
  ok "every process selected its host's eth0 by the subnet $net (${#traces[@]} traces)"
fi
if grep -h 'AllowMulticast/#text' "${traces[@]}" | grep -qv ': false'; then
  bad "multicast allowed somewhere: $(grep -h 'AllowMulticast/#text' "${traces[@]}" | sort -u)"
else
  ok "multicast off in every process"
fi

rss_json=$(cat "$scratch/witness-rss.json")
all=$(jq -n --argjson m "$hosts" --argjson w "$witness_json" --argjson r "$rss_json" '{m: $m, w: $w, r: $r}')
expect "fixes reached the consumer host" "$hosts" '.per_receiver.rx1.fixes > 100'
expect "every fix delivered: the consumer host got as many as the server host's own reader, one per RSS frame" \
  "$all" '.m.per_receiver.rx1.fixes == .w.per_receiver.rx1 and .w.per_receiver.rx1 == .r.per_receiver.rx1'
expect "the fixes are right across hosts (ALSQ mean error below 0.15 m)" "$hosts" '.per_receiver.rx1.fix_mean_error_m < 0.15'
expect "no serial frame lost (AcquireStatus across the hosts)" "$hosts" \
  '.per_receiver.rx1.frames_lost == 0 and .frames_lost == 0 and .per_receiver.rx1.reopen_count == 0'

# The cut's cost, from vlp-demod's counter: one gap, blocks g..M-1 never arrived.
demod_log=$scratch/hosts/logs/vlp-demod.log
gaps=$(grep -o 'dropped (seq_gap): [0-9]* in total' "$demod_log" | grep -o '[0-9]*' || echo 0)
read -r g m < <(grep -o 'dropped (seq_gap): rx1: expected block [0-9]*, got [0-9]*' "$demod_log" |
  head -n 1 | sed 's/.*expected block \([0-9]*\), got \([0-9]*\)/\1 \2/') || true
g=${g:-0} m=${m:-0}
lost_blocks=$((m - g))
lo_blocks=$((cut_min_ms * block_rate_hz / 1000 - 1)) hi_blocks=$(((cut_max_ms * block_rate_hz + 999) / 1000 + 1))
if [[ $gaps == 1 ]] && ((lost_blocks >= lo_blocks && lost_blocks <= hi_blocks)); then
  ok "vlp-demod: one gap, blocks $g..$((m - 1)) ($lost_blocks) lost in a $cut_min_ms..$cut_max_ms ms cut ($lo_blocks..$hi_blocks allowed)"
else
  bad "vlp-demod: $gaps gap(s), $lost_blocks blocks lost, $lo_blocks..$hi_blocks expected: $(grep 'dropped' "$demod_log" | head -n 3)"
fi
# Every RSS window exists except those the gap removed: windows of 10 blocks throughout,
# one break from the last window before block g to the first after the refill, M + 9.
expect "RSS windows: every one but those the lost blocks held (one break, to block $((m + 9)))" "$rss_json" \
  ".seq_breaks.rx1.step == 10 and (.seq_breaks.rx1.breaks | length == 1) and
   .seq_breaks.rx1.breaks[0].to == $((m + 9)) and .seq_breaks.rx1.breaks[0].from >= $((g - 10)) and
   .seq_breaks.rx1.breaks[0].from <= $((g - 1))"
for svc in vlp-demod vlp-track vlp-acquire; do
  other=$(grep 'in total' "$scratch/hosts/logs/$svc.log" | grep -v 'seq_gap' || true)
  if [[ -z $other ]]; then ok "$svc: no other drop"; else bad "$svc: $other"; fi
done
# vlp-allan closes its Allan segment at a gap in the frames' times (the cut, and any
# late host timestamp under load): reported, not judged.
echo "vlp-allan: $(grep -h 'in total' "$scratch/hosts/logs/vlp-allan.log" | sed 's/.*info: //' | paste -sd';' -)"
gap_ms=$(jq '[.source_gaps.rx1.gaps_ms[]] | max // 0 | round' <<<"$witness_json")
restarts=0
for svc in vlp-demod vlp-allan vlp-track vlp-acquire; do
  restarts=$((restarts + $(grep -c 'running (' "$scratch/hosts/logs/$svc.log" || true)))
done
expect "no process restarted: each service started once, the receiver kept its connection" \
  "$(jq -n --argjson r "$restarts" --argjson m "$hosts" '{r: $r, m: $m}')" '.r == 4'

lat=$(jq -n --argjson h "$hosts" --argjson l "$loopback" '{h: $h.latency_ms_p50, l: $l.latency_ms_p50,
  h99: $h.latency_ms_p99, l99: $l.latency_ms_p99, te: ($h.per_receiver.rx1.mean_error_m * 1000 | round / 1000),
  tmax: ($h.per_receiver.rx1.max_error_m * 1000 | round / 1000), fe: ($h.per_receiver.rx1.fix_mean_error_m * 1000 | round / 1000)}')
expect "latency p50 across hosts within 1 ms of loopback's" "$lat" '.h != null and .l != null and (.h - .l | fabs) <= 1'
jq -r --arg load "$load_before" --arg cut "$cut_min_ms..$cut_max_ms" --arg lost "$lost_blocks" --arg gap "$gap_ms" \
  '"figure: load average before \($load): latency p50 \(.h * 100 | round / 100) ms p99 \(.h99 * 100 | round / 100) ms across hosts, " +
   "\(.l * 100 | round / 100) / \(.l99 * 100 | round / 100) ms on loopback; a \($cut) ms cut cost \($lost) sample blocks and a \($gap) ms gap in the fixes; track error after it mean \(.te) m, max \(.tmax) m (fixes \(.fe) m)"' <<<"$lat"

((failures == 0)) || fail "$failures check(s) failed"
echo "all several-hosts checks passed"
