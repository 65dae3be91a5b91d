#!/usr/bin/env bash
# RSS CSV as the field writes it (tab / whitespace separators, comments, BOM, CRLF, unknown
# columns, per-row sigma) and maps without frequency_hz, through `vlp solve` / `vlp track`;
# vlp-demod and vlp-mcu-sim refusing such a map at start-up (before any DDS).
# Usage: test_field_input_cli.sh PATH/TO/vlp PAPER_MAP FIELD_DIR [PATH/TO/vlp-demod PATH/TO/vlp-mcu-sim]
set -uo pipefail
vlp=$1
map=$2
field=$3
demod=${4:-}
mcu_sim=${5:-}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
failures=0
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }

# same_output NAME CSV [ARGS...]: `vlp solve --json` and `vlp track --json` of CSV print
# what they print for the reference grid.csv, and nothing on stderr.
same_output() {
  local name=$1 csv=$2; shift 2
  for cmd in solve track; do
    "$vlp" "$cmd" --map "$map" --json "$@" "$csv" >"$tmp/out" 2>"$tmp/err" || fail "$name: vlp $cmd failed: $(cat "$tmp/err")"
    cmp -s "$tmp/out" "$tmp/ref_$cmd" || fail "$name: vlp $cmd output differs from the comma-separated file's"
    [[ ! -s "$tmp/err" ]] || fail "$name: vlp $cmd stderr: $(cat "$tmp/err")"
  done
}

# The reference: a comma-separated grid with truth columns, and what solve / track make of it.
"$vlp" sim --map "$map" --scenario grid --samples-per-point 1 --sigma 0.0002 --seed 5 >"$tmp/grid.csv" \
  || fail "vlp sim failed"
"$vlp" solve --map "$map" --json "$tmp/grid.csv" >"$tmp/ref_solve" || fail "reference solve failed"
"$vlp" track --map "$map" --json "$tmp/grid.csv" >"$tmp/ref_track" || fail "reference track failed"
[[ $(grep -c '"status":"ok"' "$tmp/ref_solve") -eq 25 ]] || fail "reference fixes not all ok"

# Tab-separated (rejected before with "header must start with 't'"), and whitespace-aligned.
tr ',' '\t' <"$tmp/grid.csv" >"$tmp/grid.tsv"
same_output "tab" "$tmp/grid.tsv"
awk -F, '{ line = ""; for (i = 1; i <= NF; i++) line = line " " sprintf("%13s", $i); print line }' "$tmp/grid.csv" >"$tmp/grid.txt"
same_output "whitespace" "$tmp/grid.txt"

# Comment lines, trailing comments, blank lines, a UTF-8 BOM and CRLF line ends.
{
  printf '\xEF\xBB\xBF# logged by the receiver, firmware 1.2\r\n\r\n'
  sed -n 1p "$tmp/grid.csv" | sed 's/$/  # RSS in V\r/'
  sed -n '2,13p' "$tmp/grid.csv" | sed 's/$/\r/'
  printf '# the cart stopped here\r\n   \r\n'
  sed -n '14,$p' "$tmp/grid.csv" | sed 's/$/\r/'
} >"$tmp/commented.csv"
same_output "comments, BOM, CRLF" "$tmp/commented.csv"

# CR-only line ends (classic Mac): one header line and no rows, exit 0, until refused.
tr '\n' '\r' <"$tmp/grid.csv" >"$tmp/cr.csv"
for cmd in solve track; do
  if "$vlp" "$cmd" --map "$map" "$tmp/cr.csv" >/dev/null 2>"$tmp/err"; then fail "CR line ends: vlp $cmd accepted"; fi
  grep -q "cr.csv:1: a carriage return inside a line" "$tmp/err" || fail "CR line ends: vlp $cmd: $(cat "$tmp/err")"
done
# 40000 unknown columns are one warning (the repeat check was quadratic: 83 s).
python3 -c 'import sys; n = 40000; print("t,LED1,LED2,LED3,LED4,LED5," + ",".join("c%d" % i for i in range(n))); print("0,1,1,1,1,1," + ",".join(["0"] * n))' >"$tmp/wide.csv"
"$vlp" solve --map "$map" "$tmp/wide.csv" >/dev/null 2>"$tmp/err" || fail "40000 columns: $(head -c 300 "$tmp/err")"
grep -q "ignored 40000 columns" "$tmp/err" || fail "40000 columns: $(head -c 300 "$tmp/err")"

# Unknown columns: ignored, with one warning naming them all, once.
awk -F, -v OFS=, 'NR == 1 { print $0, "temp_c", "sigma_LED9", "note"; next } { print $0, 21.5, 0.1, "walking" }' \
  "$tmp/grid.csv" >"$tmp/extra.csv"
for cmd in solve track; do
  "$vlp" "$cmd" --map "$map" --json "$tmp/extra.csv" >"$tmp/out" 2>"$tmp/err" || fail "extra columns: vlp $cmd failed: $(cat "$tmp/err")"
  cmp -s "$tmp/out" "$tmp/ref_$cmd" || fail "extra columns: vlp $cmd output differs"
  [[ $(wc -l <"$tmp/err") -eq 1 ]] || fail "extra columns: vlp $cmd: expected one warning line: $(cat "$tmp/err")"
  grep -q "^vlp $cmd: warning: .*extra.csv:1: ignored 3 columns .*'temp_c', 'sigma_LED9', 'note'$" "$tmp/err" \
    || fail "extra columns: vlp $cmd warning: $(cat "$tmp/err")"
done

# Per-row sigma_<LED id> columns are read, not refused (their values: tests/test_tool_io.cpp).
awk -F, -v OFS=, 'NR == 1 { print $0, "sigma_LED1", "sigma_LED3"; next } { print $0, 0.0002, (NR % 2 ? "" : 0.0003) }' \
  "$tmp/grid.csv" >"$tmp/sigma.csv"
"$vlp" solve --map "$map" --json "$tmp/sigma.csv" >"$tmp/out" 2>"$tmp/err" || fail "sigma columns: $(cat "$tmp/err")"
[[ $(grep -c '"status":"ok"' "$tmp/out") -eq 25 && ! -s "$tmp/err" ]] || fail "sigma columns: $(head -2 "$tmp/out") $(cat "$tmp/err")"
# And used: every row giving each LED's sigma is solved and tracked as with --noise giving
# the same sigmas (they were read, validated and then dropped: the output was that of no
# sigma at all).
awk -F, -v OFS=, 'NR == 1 { print $0, "sigma_LED1", "sigma_LED2", "sigma_LED3", "sigma_LED4", "sigma_LED5"; next }
                  { print $0, 0.0002, 0.0002, 0.0002, 0.0002, 0.0002 }' "$tmp/grid.csv" >"$tmp/allsigma.csv"
echo '{"LED1": 0.0002, "LED2": 0.0002, "LED3": 0.0002, "LED4": 0.0002, "LED5": 0.0002}' >"$tmp/noise.json"
for cmd in solve track; do
  "$vlp" "$cmd" --map "$map" --json "$tmp/allsigma.csv" >"$tmp/row-sigma" 2>/dev/null || fail "row sigma: vlp $cmd failed"
  "$vlp" "$cmd" --map "$map" --json --noise "$tmp/noise.json" "$tmp/grid.csv" >"$tmp/file-sigma" 2>/dev/null
  "$vlp" "$cmd" --map "$map" --json "$tmp/grid.csv" >"$tmp/no-sigma" 2>/dev/null
  cmp -s "$tmp/row-sigma" "$tmp/file-sigma" || fail "row sigma: vlp $cmd differs from --noise with the same sigmas"
  cmp -s "$tmp/file-sigma" "$tmp/no-sigma" && fail "row sigma: vlp $cmd: --noise changes nothing here, the check proves nothing"
done
awk -F, -v OFS=, 'NR == 1 { print $0, "sigma_LED2"; next } { print $0, (NR == 7 ? -0.1 : 0.1) }' "$tmp/grid.csv" >"$tmp/badsigma.csv"
"$vlp" solve --map "$map" "$tmp/badsigma.csv" >/dev/null 2>"$tmp/err"
[[ $? -eq 1 ]] || fail "negative sigma accepted"
grep -q "badsigma.csv:7: 'sigma_LED2' must be finite and > 0, got '-0.1'" "$tmp/err" || fail "bad sigma: $(cat "$tmp/err")"

# A map without frequency_hz: solving and tracking recorded RSS need none.
grep -v '^frequency_hz' "$map" >"$tmp/nofreq.toml"
grep -q frequency_hz "$tmp/nofreq.toml" && fail "nofreq.toml still has a frequency"
for cmd in solve track; do
  "$vlp" "$cmd" --map "$tmp/nofreq.toml" --json "$tmp/grid.csv" >"$tmp/out" 2>"$tmp/err" || fail "no frequency: vlp $cmd: $(cat "$tmp/err")"
  cmp -s "$tmp/out" "$tmp/ref_$cmd" || fail "no frequency: vlp $cmd output differs from the full map's"
done

# What demodulates says it needs the frequencies, naming the file, line, LED and key, and
# exits before it creates any DDS entity (were it to start anyway: loopback only, and the
# timeout ends it).
export CYCLONEDDS_URI=${CYCLONEDDS_URI:-file://$(dirname "$0")/../../tools/cyclonedds-loopback.xml}
check_refuses() {
  local name=$1; shift
  timeout 10 "$@" >"$tmp/out" 2>"$tmp/err"
  local rc=$?
  [[ $rc -eq 2 ]] || fail "$name: exit $rc, expected 2 (configuration error): $(cat "$tmp/err")"
  grep -q "nofreq.toml:[0-9]*: 'led\[0\].frequency_hz': LED 'LED1': frequency_hz is required to demodulate" "$tmp/err" \
    || fail "$name: stderr: $(cat "$tmp/err")"
}
check_refuses_1() {  # the vlp tool: exit 1
  "$@" >"$tmp/out" 2>"$tmp/err"
  local rc=$?
  [[ $rc -eq 1 ]] || fail "vlp sim --raw: exit $rc, expected 1"
  grep -q "nofreq.toml:[0-9]*: 'led\[0\].frequency_hz': LED 'LED1': frequency_hz is required to demodulate" "$tmp/err" \
    || fail "vlp sim --raw: stderr: $(cat "$tmp/err")"
}
check_refuses_1 "$vlp" sim --map "$tmp/nofreq.toml" --raw --seconds 0.01
if [[ -n $demod ]]; then
  check_refuses vlp-demod "$demod" --map "$tmp/nofreq.toml"
  check_refuses vlp-mcu-sim "$mcu_sim" --map "$tmp/nofreq.toml" --truth-rate-hz 0 --duration 1
else
  echo "services not built: vlp-demod / vlp-mcu-sim checks skipped"
fi

# A real field recording (tests/data/ob-gins-vlp-1203/NOTES.md): tab separated, # comments, the
# authors' solution in ignored columns, per-row sigma, truth; its map has no frequency_hz.
rec="$field/field-185802.tsv"
"$vlp" solve --map "$field/room.toml" --json "$rec" >"$tmp/field" 2>"$tmp/err" || fail "field solve: $(cat "$tmp/err")"
[[ $(grep -c '"status":"ok"' "$tmp/field") -eq 62 ]] || fail "field: $(grep -vc '"status":"ok"' "$tmp/field") of 62 fixes not ok"
grep -q "ignored 3 columns .*'author_x_m', 'author_y_m', 'author_z_m'$" "$tmp/err" || fail "field warning: $(cat "$tmp/err")"
# The columns reach the right LEDs: the fixes land where the truth is (the authors' own
# solution of this run: 0.102 m mean).
mean=$(grep -o '"error_m":[0-9.e-]*' "$tmp/field" | cut -d: -f2 | awk '{ s += $1; n++ } END { print n ? s / n : 99 }')
awk -v m="$mean" 'BEGIN { exit !(m < 0.2) }' || fail "field mean error $mean m"
"$vlp" track --map "$field/room.toml" --json "$rec" >"$tmp/field" 2>/dev/null || fail "field track failed"
[[ $(wc -l <"$tmp/field") -eq 62 ]] || fail "field track: $(wc -l <"$tmp/field") lines for 62 rows"

if [[ $failures -eq 0 ]]; then echo "1 passed, 0 failed"; else echo "0 passed, 1 failed"; exit 1; fi
