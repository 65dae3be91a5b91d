#!/usr/bin/env bash
# Record and replay on the demo pipeline (tools/lib/stack.sh, two receivers):
#   1. `vlp record` every topic of the running pipeline (DDS domain 141) for
#      $VLP_RECORD_SECONDS (default 12; the README's figure is 30);
#   2. `vlp replay` its rss and noise into a fresh vlp-track on domain 142, recording
#      that vlp-track's fixes;
#   3. every live fix must come out of the fresh vlp-track again, identical in every
#      field but time_ns (when it was computed);
#   4. the recording must pass the reference MCAP reader (@mcap/core) with every message
#      decoded by Foxglove's IDL decoder from the embedded schema, field by field equal
#      to vlp's own decoding (tests/mcap/check_mcap.mjs).
#   usage: test_demo_record.sh BIN_DIR SCRATCH_DIR
#
# The one exception to step 3 is not the recording's: a live vlp-track reads noise and
# RSS on two topics, and vlp-allan publishes an estimate computed from RSS frame k
# about 0.3 ms after frame k, so whether frame k's fix used the old or the new sigma
# depends on which of the two the live vlp-track took first (docs/record-replay.md).
# Those frames, one per noise estimate that changed a sigma, are left out and counted
# (and where one of them came out different, that receiver's later fixes, which its
# online model-error estimate links to it, are held to 1 mm instead of every digit);
# vlp-allan runs with a publication period longer than the test so that each LED's
# sigma changes at most once (its first good estimate) instead of every second.
set -euo pipefail

bin=${1:?BIN_DIR}
scratch=${2:?SCRATCH_DIR}
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=$(cd "$here/../.." && pwd)
seconds=${VLP_RECORD_SECONDS:-12}
live_domain=141
replay_domain=142

export VLP_BIN=$bin VLP_STACK_DIR=$scratch VLP_DOMAIN=$live_domain
# (VLP_ALLAN_ARGS= in the environment runs vlp-allan as the demo does, to count the races.)
export VLP_ALLAN_ARGS=${VLP_ALLAN_ARGS-"--publish-period-s 1000000 --min-change 1000000"}
rm -rf "$scratch"
mkdir -p "$scratch"
# shellcheck source=../../tools/lib/stack.sh
source "$root/tools/lib/stack.sh"
trap 'vlp_stack_stop' EXIT
fail() { vlp_stack_fail "$@"; }
command -v node >/dev/null && command -v npm >/dev/null || fail "node and npm are needed (tools/install-deps)"

# 1. Live.
vlp_stack_start 2
recorded=$("$bin/vlp" record -o "$scratch/live.mcap" --seconds "$seconds" --domain "$live_domain")
echo "recorded: $recorded"
vlp_stack_check || fail "a process of the stack died"
vlp_stack_stop

# 2. Replay into a fresh vlp-track.
mkdir -p "$scratch/logs"
vlp_stack_spawn vlp-track-replay "$bin/vlp-track" --domain "$replay_domain" --map "$VLP_MAP"
vlp_stack_spawn vlp-record-replay "$bin/vlp" record -o "$scratch/replayed.mcap" --topics fix \
  --domain "$replay_domain"
recorder_pid=${VLP_STACK_PIDS[-1]}
# vlp replay waits for vlp-track's readers; give the fresh vlp-track and its recorder
# the same time to discover each other (fix is volatile: unmatched, a fix is lost).
sleep 2
replayed=$("$bin/vlp" replay "$scratch/live.mcap" --topics rss,noise --domain "$replay_domain" --wait 10)
echo "replayed: $replayed"
jq -e '.sent == .messages and .interrupted == false and .write_timeouts == {}' >/dev/null <<<"$replayed" ||
  fail "the replay did not send everything"
sleep 1  # the last fixes reach the recorder
kill -TERM "$recorder_pid"
left=$(vlp_stack_wait_gone 10 "$recorder_pid")
[[ -z $left ]] || fail "vlp record did not stop on SIGTERM"
vlp_stack_stop

# 3. The fixes.
"$bin/vlp" replay "$scratch/live.mcap" --print --json >"$scratch/live.jsonl"
"$bin/vlp" replay "$scratch/replayed.mcap" --print --topics fix >"$scratch/replayed.jsonl"
verdict=$(jq -n -c --slurpfile live "$scratch/live.jsonl" --slurpfile rep "$scratch/replayed.jsonl" '
  def key: "\(.receiver_id)@\(.source_time_ns)";        # of a fix: the frame it came from
  def frame: "\(.receiver_id)@\(.window_end_time_ns)";  # of an RSS frame
  ($live | map(select(.topic == "vlp/v2/rss"))) as $rss
  | ($rss | map(.message | frame) | INDEX(.)) as $frames
  # The frame each good noise estimate raced: its receiver'"'"'s last frame published before it.
  | [ $live[] | select(.topic == "vlp/v2/noise" and .message.ok) as $n
      | [ $rss[] | select(.message.receiver_id == $n.message.receiver_id and .publish_time < $n.publish_time) ]
      | max_by(.publish_time) | select(. != null) | .message | frame ]
    | unique as $raced
  | ($live | map(select(.topic == "vlp/v2/fix") | .message | del(.time_ns))) as $lf
  | ($rep | map(.message | del(.time_ns)) | INDEX(key)) as $rf
  # A raced frame whose fix came out different fed a different residual to vlp-track'"'"'s
  # online model-error estimate, which weighs every later fix of that receiver: from
  # there on its fixes can differ in the last digits, and must agree to 1 mm.
  | ([ $lf[] | select((key | IN($raced[])) and $rf[key] != null and $rf[key] != .) ]
     | group_by(.receiver_id) | map({(.[0].receiver_id): (map(.source_time_ns) | min)}) | add // {}) as $diverged
  | def after: $diverged[.receiver_id] != null and .source_time_ns > $diverged[.receiver_id];
    [ $lf[] | select($frames[key] != null and (key | IN($raced[]) | not)) ] as $wanted
  | [ $wanted[] | select(after | not) ] as $want
  | [ $wanted[] | select(after) ] as $later
  | def close($r): $r != null and $r.status == .status and $r.leds_used == .leds_used
      and (($r.x_m - .x_m) | fabs) < 1e-3 and (($r.y_m - .y_m) | fabs) < 1e-3;
  { live_fixes: ($lf | length),
      compared: ($wanted | length),
      identical: ([ $want[] | select($rf[key] == .) ] | length),
      exact_expected: ($want | length),
      missing: ([ $wanted[] | select($rf[key] == null) | key ] | .[:5]),
      different: ([ $want[] | select($rf[key] != null and $rf[key] != .) | key ] | .[:5]),
      after_divergence: ($later | length),
      after_divergence_close: ([ $later[] | . as $l | select($l | close($rf[$l | key])) ] | length),
      raced_frames: ($raced | length),
      raced_identical: ([ $lf[] | select(key | IN($raced[])) | select($rf[key] == .) ] | length),
      replayed_without_live_frame: ([ $rf | keys[] | select($frames[.] == null) ] | length) }')
echo "fixes: $verdict"
check() {  # check DESCRIPTION JQ_BOOLEAN
  jq -e "$2" >/dev/null <<<"$verdict" || fail "$1 ($verdict)"
  echo "ok: $1"
}
check "fixes recorded from both receivers at 10 Hz" ".live_fixes >= $((seconds * 2 * 10 * 9 / 10))"
check "every live fix replayed identically (but the frames that raced a noise update)" \
  '.identical == .exact_expected and .missing == [] and .different == []'
check "after a raced frame that differed, that receiver's fixes agree to 1 mm" \
  '.after_divergence_close == .after_divergence'
if [[ -n $VLP_ALLAN_ARGS ]]; then
  check "at most one raced frame per LED and receiver" '.raced_frames <= 10'
fi
check "nearly every live fix compared" '.compared >= .live_fixes - .raced_frames - 4'
check "no replayed fix from a frame that was not recorded" '.replayed_without_live_frame == 0'

# 4. The reference reader.
node_dir=$bin/../tests/mcap-node
mkdir -p "$node_dir"
if ! cmp -s "$root/tests/mcap/package-lock.json" "$node_dir/package-lock.json" || [[ ! -d $node_dir/node_modules ]]; then
  cp "$root/tests/mcap/package.json" "$root/tests/mcap/package-lock.json" "$node_dir/"
  npm ci --prefer-offline --prefix "$node_dir" --no-audit --no-fund --loglevel=error >&2 || fail "npm ci of tests/mcap failed"
fi
cp "$root/tests/mcap/check_mcap.mjs" "$node_dir/"
expect=()
while IFS= read -r kv; do expect+=(--expect "$kv"); done < <(jq -r '.topics | to_entries[] | "\(.key)=\(.value)"' <<<"$recorded")
checked=$(node "$node_dir/check_mcap.mjs" "$scratch/live.mcap" --compare "$scratch/live.jsonl" "${expect[@]}") ||
  fail "the reference MCAP reader rejects the recording"
echo "reference reader: $checked"
jq -e --argjson n "$(jq .messages <<<"$recorded")" '.messages == $n and .compared == $n' >/dev/null <<<"$checked" ||
  fail "the reference reader does not see every message"
echo "ok: the reference MCAP reader reads and decodes all $(jq .messages <<<"$recorded") messages"

# 5. Damaged files: refused whole (nothing published), or a cut-off one replayed up to
#    its last complete chunk.
size=$(stat -c %s "$scratch/live.mcap")
total=$(jq .messages <<<"$recorded")
head -c $((size / 2)) "$scratch/live.mcap" >"$scratch/cut.mcap"
cut_lines=$("$bin/vlp" replay "$scratch/cut.mcap" --print 2>"$scratch/cut.err" | wc -l)
grep -q "ends early" "$scratch/cut.err" && ((cut_lines > 0 && cut_lines < total)) ||
  fail "a cut-off recording ($cut_lines of $total messages): $(cat "$scratch/cut.err")"
echo "ok: a recording cut in half replays its $cut_lines complete messages"
cp "$scratch/live.mcap" "$scratch/flipped.mcap"
printf '\x5a' | dd of="$scratch/flipped.mcap" bs=1 seek=$((size / 3)) conv=notrunc status=none
if "$bin/vlp" replay "$scratch/flipped.mcap" --domain "$replay_domain" --wait 0 >/dev/null 2>"$scratch/flipped.err"; then
  fail "a recording with a flipped byte was replayed"
fi
grep -q "offset [0-9]*: .*\(CRC mismatch\|past the end\|bytes, \)" "$scratch/flipped.err" ||
  fail "no offset and reason for a flipped byte: $(cat "$scratch/flipped.err")"
echo "ok: a flipped byte is refused: $(cat "$scratch/flipped.err")"
echo "not a recording" >"$scratch/text.mcap"
if "$bin/vlp" replay "$scratch/text.mcap" --print 2>"$scratch/text.err"; then fail "a text file was replayed"; fi
grep -q "not an MCAP file" "$scratch/text.err" || fail "text file: $(cat "$scratch/text.err")"
if "$bin/vlp" record -o "$scratch/no/such/dir.mcap" --seconds 1 2>"$scratch/nodir.err"; then
  fail "vlp record wrote into a missing directory"
fi
grep -q "cannot create" "$scratch/nodir.err" || fail "unwritable output: $(cat "$scratch/nodir.err")"
echo "ok: a text file and an unwritable output are one-line errors"
