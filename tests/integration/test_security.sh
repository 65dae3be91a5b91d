#!/usr/bin/env bash
# DDS Security of the vlp pipeline (docs/security.md), on loopback:
#   usage: test_security.sh BIN_DIR SCRATCH_DIR
#
# 1. tools/make-pki makes the credentials (domains 110-113), and a rogue CA makes its own.
# 2. Credentials are checked at start (domain 112): a tampered permissions file, a
#    tampered governance, valid permissions of another identity and permissions signed
#    by the rogue CA are each refused when the participant is created; vlp-track with
#    tampered permissions exits non-zero at once.
# 3. The plain pipeline (domain 110) and the secured one (domain 111), each two simulated
#    receivers as tools/demo runs them, run at the same time under the same load; a
#    `vlp monitor` on each gives latency and loss. The secured one must meet the demo's
#    figures (tests/integration/test_demo.sh) and its latency p99 must be at most twice
#    the plain one's.
# 4. Against the running secured pipeline, vlp-security-probe plays
#    - an outsider without credentials: discovers no reader or writer, reads no fix, and
#      its forged fix, rss, noise and heading match no reader;
#    - a participant of a rogue CA: the same;
#    - the authenticated consumer "alice" (role consumer): reads fix and track (the
#      control that the probes can succeed), may not create a writer of rss, noise,
#      fix or heading, nor a reader of samples, status, rss, noise or truth;
#    - legitimate readers of fix (alice), rss (vlp-allan) and noise (vlp-track) while the
#      outsider forges those: none of its samples arrives.
# Figures are printed as "figure: ..." lines (README, "DDS Security").
set -euo pipefail

bin=${1:?BIN_DIR}
scratch=${2:?SCRATCH_DIR}
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=$(cd "$here/../.." && pwd)
seconds=${VLP_SECURITY_TEST_SECONDS:-25}
probe_s=6
max_mean_error_m=0.15
plain_domain=110 secure_domain=111 start_domain=112

rm -rf "$scratch"
mkdir -p "$scratch"
loop=${CYCLONEDDS_URI:-file://$root/tools/cyclonedds-loopback.xml}
export CYCLONEDDS_URI=$loop VLP_BIN=$bin
# shellcheck source=../../tools/lib/stack.sh
source "$root/tools/lib/stack.sh"
trap 'vlp_stack_stop' EXIT

failures=0
ok() { echo "ok: $*"; }
bad() { echo "FAIL: $*" >&2; failures=$((failures + 1)); }
fail() {  # fatal: the logs of both stacks, then exit 1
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

pki=$scratch/pki rogue=$scratch/rogue
"$root/tools/make-pki" --out "$pki" --domains 110-113 --consumer alice >"$scratch/make-pki.log" 2>&1 ||
  { cat "$scratch/make-pki.log" >&2; fail "tools/make-pki"; }
"$root/tools/make-pki" --out "$rogue" --domains 110-113 --no-services --consumer alice --consumer mallory \
  >>"$scratch/make-pki.log" 2>&1 || { cat "$scratch/make-pki.log" >&2; fail "tools/make-pki (rogue CA)"; }
ok "make-pki: CAs, $(find "$pki" -name cert.pem | wc -l) identities, governance and permissions signed"

uri_of() { echo "$loop,file://$1/security.xml"; }  # CYCLONEDDS_URI of a make-pki identity dir
probe() {  # probe IDENTITY_DIR|- ARGS...: one JSON line ("-": no credentials)
  local uri=$loop
  [[ $1 == - ]] || uri=$(uri_of "$1")
  shift
  CYCLONEDDS_URI=$uri "$bin/vlp-security-probe" "$@" 2>>"$scratch/probe-stderr.log"
}

# variant SRC DST KIND PATH: identity dir DST, SRC's credentials except that its
# security.xml names PATH as its KIND (Permissions or Governance) document.
variant() {
  mkdir -p "$2"
  sed "s#<$3>file:[^<]*#<$3>file:$4#" "$1/security.xml" >"$2/security.xml"
  grep -q "<$3>file:$4<" "$2/security.xml" || fail "variant $2: no $3 element to replace"
}

# --- 2. credentials checked at start -----------------------------------------------------
t=$scratch/tampered
mkdir -p "$t"
# alice's signed permissions, edited to let her publish fix: the signature no longer holds.
sed 's#<subscribe>#<publish><topics><topic>vlp/v2/fix</topic></topics></publish><subscribe>#' \
  "$pki/alice/permissions.p7s" >"$t/alice-permissions.p7s"
cmp -s "$pki/alice/permissions.p7s" "$t/alice-permissions.p7s" && fail "the tampering edit changed nothing"
sed 's#<data_protection_kind>ENCRYPT#<data_protection_kind>NONE#' "$pki/governance.p7s" >"$t/governance.p7s"
cmp -s "$pki/governance.p7s" "$t/governance.p7s" && fail "the governance edit changed nothing"
variant "$pki/alice" "$t/alice-p" Permissions "$t/alice-permissions.p7s"
variant "$pki/alice" "$t/alice-g" Governance "$t/governance.p7s"
variant "$pki/alice" "$t/alice-other" Permissions "$pki/vlp-track/permissions.p7s"
variant "$pki/alice" "$t/alice-rogue" Permissions "$rogue/alice/permissions.p7s"

r=$(probe "$pki/alice" --domain $start_domain --seconds 0.1 read fix)
expect "alice with her own credentials may join" "$r" '.participant == "ok" and .reader == "ok"'
for v in alice-p:"tampered permissions" alice-g:"tampered governance" \
  alice-other:"valid permissions of another identity (vlp-track)" \
  alice-rogue:"permissions signed by another permissions CA"; do
  r=$(probe "$t/${v%%:*}" --domain $start_domain --seconds 0.1 read fix)
  expect "refused at start: ${v#*:}" "$r" '.participant | startswith("refused")'
done

sed 's#<topic>vlp/v2/fix</topic>#<topic>vlp/v2/fix</topic><topic>vlp/v2/rss</topic>#' \
  "$pki/vlp-track/permissions.p7s" >"$t/track-permissions.p7s"
variant "$pki/vlp-track" "$t/track-p" Permissions "$t/track-permissions.p7s"
rc=0
CYCLONEDDS_URI=$(uri_of "$t/track-p") timeout 20 "$bin/vlp-track" --domain $start_domain \
  --map "$root/deploy/maps/paper-darkroom.toml" >"$scratch/track-tampered.log" 2>&1 || rc=$?
if ((rc != 0 && rc != 124)) && grep -q dds_create_participant "$scratch/track-tampered.log"; then
  ok "vlp-track with tampered permissions exits at start (status $rc: $(grep -m1 -o 'dds_create_participant.*' "$scratch/track-tampered.log"))"
else
  bad "vlp-track with tampered permissions: exit status $rc; log: $(tail -n 3 "$scratch/track-tampered.log")"
fi

# --- 3. the plain and the secured pipeline, same time, same load ---------------------------
export VLP_STACK_DIR=$scratch/plain VLP_DOMAIN=$plain_domain
vlp_stack_start 2
export VLP_STACK_DIR=$scratch/secure VLP_DOMAIN=$secure_domain VLP_SECURITY_DIR=$pki
vlp_stack_start 2
unset VLP_SECURITY_DIR
load_before=$(cut -d' ' -f1-3 /proc/loadavg)
"$bin/vlp" monitor --domain $plain_domain --seconds "$seconds" --live never --json \
  >"$scratch/plain-monitor.txt" 2>"$scratch/plain-monitor.err" &
plain_mon=$!
CYCLONEDDS_URI=$(uri_of "$pki/vlp-monitor") "$bin/vlp" monitor --domain $secure_domain \
  --seconds "$seconds" --live never --json >"$scratch/secure-monitor.txt" 2>"$scratch/secure-monitor.err" &
secure_mon=$!
wait $plain_mon || fail "plain monitor: $(tail -n 3 "$scratch/plain-monitor.err")"
wait $secure_mon || fail "secured monitor: $(tail -n 3 "$scratch/secure-monitor.err")"
vlp_stack_check || fail "a process of a stack died"
plain=$(tail -n 1 "$scratch/plain-monitor.txt")
secure=$(tail -n 1 "$scratch/secure-monitor.txt")
echo "plain:   $(grep '^  all' "$scratch/plain-monitor.txt" || true)"
echo "secured: $(grep '^  all' "$scratch/secure-monitor.txt" || true)"

demo_figures() {  # the checks of test_demo.sh
  local what=$1 json=$2
  expect "$what: two receivers seen" "$json" '.receivers == 2 and (.per_receiver | has("rx1") and has("rx2"))'
  expect "$what: fixes and tracks from both receivers" "$json" \
    '[.per_receiver.rx1, .per_receiver.rx2] | all(.fixes > 0 and .tracks > 0 and .errors_scored > 0)'
  expect "$what: no serial frame lost" "$json" '.frames_lost == 0'
  expect "$what: latency p99 below 200 ms" "$json" '.latency_ms_p99 != null and .latency_ms_p99 < 200'
  expect "$what: mean track error below $max_mean_error_m m" "$json" \
    "[.per_receiver[].mean_error_m] | all(. != null and . < $max_mean_error_m)"
}
demo_figures plain "$plain"
demo_figures secured "$secure"
both=$(jq -n --argjson p "$plain" --argjson s "$secure" '{plain: $p, secure: $s}')
expect "secured latency p99 at most twice the plain pipeline's" "$both" \
  '.secure.latency_ms_p99 <= 2 * .plain.latency_ms_p99'
jq -r --arg load "$load_before" '"figure: \(.plain.receivers) receivers each, \(.plain.seconds | round) s, load average before \($load): " +
  "plain latency p50 \(.plain.latency_ms_p50 * 100 | round / 100) ms p99 \(.plain.latency_ms_p99 * 100 | round / 100) ms, " +
  "secured p50 \(.secure.latency_ms_p50 * 100 | round / 100) ms p99 \(.secure.latency_ms_p99 * 100 | round / 100) ms " +
  "(p99 ratio \(.secure.latency_ms_p99 / .plain.latency_ms_p99 * 100 | round / 100)); frames lost \(.plain.frames_lost) / \(.secure.frames_lost); " +
  "fixes \(.plain.fixes) / \(.secure.fixes)"' <<<"$both"

# --- 4. forbidden reads and writes against the running secured pipeline -------------------
d=(--domain "$secure_domain" --seconds "$probe_s")
o=$scratch/probes
mkdir -p "$o"
# Probes without credentials (and those of the rogue CA) would discover and match each
# other, so each batch holds at most one reader or discoverer of each kind.
probe_pids=()
bg_probe() {  # bg_probe OUTPUT_NAME IDENTITY_DIR|- ARGS...
  local name=$1
  shift
  probe "$@" >"$o/$name" &
  probe_pids+=($!)
}
wait_probes() {
  local p
  for p in "${probe_pids[@]}"; do wait "$p" || true; done
  probe_pids=()
}
# Batch 1: what each kind of participant discovers; the legitimate readers.
bg_probe outsider-discover - "${d[@]}" discover
bg_probe rogue-discover "$rogue/mallory" "${d[@]}" discover
bg_probe alice-discover "$pki/alice" "${d[@]}" discover
bg_probe alice-read-fix "$pki/alice" "${d[@]}" read fix
bg_probe alice-read-track "$pki/alice" "${d[@]}" read track
wait_probes
# Batch 2: the outsider forges fix, rss, noise and heading while legitimate readers of
# those topics (and a rogue-CA reader of fix) watch for them.
for topic in fix rss noise heading; do bg_probe outsider-write-$topic - "${d[@]}" write $topic; done
bg_probe alice-read-fix-forged "$pki/alice" "${d[@]}" read fix
bg_probe allan-read-rss "$pki/vlp-allan" "${d[@]}" read rss
bg_probe track-read-noise "$pki/vlp-track" "${d[@]}" read noise
bg_probe rogue-read-fix "$rogue/mallory" "${d[@]}" read fix
wait_probes
# Batch 3: the outsider reads; alice over-reaches (refusals are immediate).
bg_probe outsider-read-fix - --domain $secure_domain --seconds 3 read fix
bg_probe rogue-read-track "$rogue/mallory" --domain $secure_domain --seconds 3 read track
for topic in rss noise fix heading; do bg_probe alice-write-$topic "$pki/alice" --domain $secure_domain --seconds 1 write $topic; done
for topic in samples status rss noise truth; do
  bg_probe alice-read-$topic "$pki/alice" --domain $secure_domain --seconds 1 read $topic
done
wait_probes
vlp_stack_check || fail "a process of the secured stack died during the probes"

res() { cat "$o/$1"; }
expect "outsider discovers no reader, writer or topic" "$(res outsider-discover)" \
  '.participant == "ok" and .publications == 0 and .subscriptions == 0 and .topics == []'
expect "outsider reads no fix" "$(res outsider-read-fix)" '.reader == "ok" and .samples == 0 and .max_matched_writers == 0'
expect "rogue-CA participant reads no track" "$(res rogue-read-track)" '.reader == "ok" and .samples == 0 and .max_matched_writers == 0'

for topic in fix rss noise heading; do
  expect "outsider's forged $topic matches no reader" "$(res outsider-write-$topic)" \
    '.writer == "ok" and .written > 0 and .max_matched_readers == 0'
done
expect "rogue-CA participant discovers no reader, writer or topic" "$(res rogue-discover)" \
  '.participant == "ok" and .publications == 0 and .subscriptions == 0 and .topics == []'
expect "rogue-CA participant reads no fix" "$(res rogue-read-fix)" '.samples == 0 and .max_matched_writers == 0'
expect "alice (consumer) discovers the pipeline's topics" "$(res alice-discover)" \
  '.publications > 0 and (.topics | index("vlp/v2/fix") != null)'
for topic in fix track; do
  expect "alice reads $topic from both receivers" "$(res alice-read-$topic)" \
    '.reader == "ok" and .per_receiver.rx1 > 0 and .per_receiver.rx2 > 0 and .forged_samples == 0'
done
expect "alice reads fix, none of the outsider's forged fixes" "$(res alice-read-fix-forged)" \
  '.reader == "ok" and .samples > 0 and .forged_samples == 0'

for topic in rss noise fix heading; do
  expect "alice may not write $topic" "$(res alice-write-$topic)" '.participant == "ok" and (.writer | startswith("refused"))'
done
for topic in samples status rss noise truth; do
  expect "alice may not read $topic" "$(res alice-read-$topic)" '.participant == "ok" and (.reader | startswith("refused"))'
done
expect "vlp-allan's identity reads rss, none of the outsider's forged frames" "$(res allan-read-rss)" \
  '.reader == "ok" and .samples > 0 and .forged_samples == 0'
expect "vlp-track's identity reads noise, none of the outsider's forged estimates" "$(res track-read-noise)" \
  '.reader == "ok" and .forged_samples == 0'
echo "discovery seen by the outsider: $(jq -c '{participants, publications, subscriptions}' <<<"$(res outsider-discover)")"
echo "alice refused: $(jq -r '.writer // .reader' "$o/alice-write-rss")"

vlp_stack_stop
# The services saw no forged input: a forged rss frame or noise estimate would have been
# counted by their drop counters (receiver "forged" is unknown to the map's evaluation).
if grep -l forged "$scratch"/secure/logs/*.log >/dev/null 2>&1; then
  bad "a secured service logged a forged sample: $(grep -h forged "$scratch"/secure/logs/*.log | head -n 3)"
else
  ok "no secured service logged anything from receiver \"forged\""
fi
((failures == 0)) || fail "$failures check(s) failed"
echo "all DDS Security checks passed"
