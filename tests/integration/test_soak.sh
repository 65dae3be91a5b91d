#!/usr/bin/env bash
# tools/soak for 90 s (8 receivers, a hostile peer churning 1000 ids/s on samples and rss
# and one flooding an id with 3400 RSS frames/s) on loopback DDS domain 170:
#   usage: test_soak.sh BIN_DIR SCRATCH_DIR
# Every honest receiver is seen and gets fixes at >= 95% of the 10 Hz frame rate, none of
# their frames is lost (serial, sample blocks, rate limits), the worst honest latency p99
# is below 200 ms, and vlp-demod, vlp-allan and vlp-track stay under 120 MB and grow less
# than 10% between 60 s in and the end (issue 9 targets; the README has a longer run). Not
# from 20 s: under the id churn the services' heaps still grow for about a minute as they
# fragment to their steady state (0.3 MB every 10 s, README), and a low sample at 20 s
# read as 12-14 % growth.
set -euo pipefail
bin=${1:?BIN_DIR}
scratch=${2:?SCRATCH_DIR}
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
export VLP_SOAK_DIR=$scratch
out=$("$here/../../tools/soak" --receivers 8 --seconds 90 --settle 60 --domain 170 --bin "$bin" --json 2>&1) || {
  echo "$out"; echo "FAIL: tools/soak failed"; exit 1; }
echo "$out" | grep -v '^{'
r=$(tail -n 1 <<<"$out")
fail=0
check() {
  if ! jq -e "$1" <<<"$r" >/dev/null; then echo "FAIL: $2 ($(jq -c "$3" <<<"$r"))"; fail=1; fi
}
check '.honest_seen == 8' "every honest receiver seen" '.honest_seen'
check '.alive' "every process alive" '.alive'
check '.frames_lost == 0' "no frame of an honest receiver lost" '{serial_frames_lost, demod_blocks_lost, rate_limited_honest}'
check '.min_fix_rate_hz >= 9.5' "fixes at the full rate" '.min_fix_rate_hz'
check '.latency_ms_p99 < 200' "latency p99" '.latency_ms_p99'
check '.services_max_mb < 120' "services under 120 MB" '.memory'
check '.services_max_growth < 0.10' "services grow < 10%" '.memory'
((fail == 0)) && echo "soak: all targets met"
exit "$fail"
