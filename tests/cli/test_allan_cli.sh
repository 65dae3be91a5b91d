#!/usr/bin/env bash
# `vlp allan` end to end: output formats, header and column handling, and every bad-input
# path (exit 1 with "file:line: message"), and NOISE.json from an RSS CSV.
# Usage: test_allan_cli.sh PATH/TO/vlp MAP.toml (the paper darkroom)
set -uo pipefail
vlp=$1 map=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
failures=0

fail() { echo "FAIL: $*"; failures=$((failures + 1)); }

# expect_ok NAME INPUT PATTERN... -- ARGS: exit 0 and stdout matches every grep -E PATTERN.
expect_ok() {
  local name=$1 input=$2; shift 2
  local patterns=()
  while [[ $1 != -- ]]; do patterns+=("$1"); shift; done
  shift
  local out
  if ! out=$(printf '%b' "$input" | "$vlp" allan "$@" 2>"$tmp/err"); then
    fail "$name: exit $? ($(cat "$tmp/err"))"; return
  fi
  for p in "${patterns[@]}"; do
    grep -Eq -- "$p" <<<"$out" || fail "$name: output lacks /$p/: $out"
  done
}

# expect_error NAME INPUT PATTERN ARGS...: exit 1, nothing on stdout, stderr matches PATTERN.
expect_error() {
  local name=$1 input=$2 pattern=$3; shift 3
  local out rc
  out=$(printf '%b' "$input" | "$vlp" allan "$@" 2>"$tmp/err"); rc=$?
  [[ $rc -eq 1 ]] || fail "$name: exit $rc, expected 1"
  [[ -z $out ]] || fail "$name: unexpected stdout: $out"
  grep -Eq -- "$pattern" "$tmp/err" || fail "$name: stderr lacks /$pattern/: $(cat "$tmp/err")"
}

hand='1\n2\n4\n7\n11\n'  # sigma(0.5 s) = sqrt(3.75), sigma(1 s) = sqrt(13) at 2 Hz

grep -q '0-based' <<<"$("$vlp" allan --help)" || fail "--help does not document the column base"

# Exactly one JSON object on one line with the hand-computed values.
expect_ok json "$hand" '^\{.*\}$' '"n":5' '"rate_hz":2\.0' \
  '"clusters":4,"error":0\.35355339059327373,"m":1,"oadev":1\.9364916731037085,"tau_s":0\.5' \
  '"clusters":2,"error":0\.5773502691896258,"m":2,"oadev":3\.605551275463989,"tau_s":1\.0' \
  '"white_noise":\{' '"ok":true' '"fit_tau_s":\[0\.5,1\.0\]' -- --rate 2 --json -
[[ $(printf '%b' "$hand" | "$vlp" allan --json - | wc -l) -eq 1 ]] || fail "json: more than one line"

expect_ok table "$hand" '5 samples at 2 Hz' '0\.5 +1 +1\.93649 +4' '1 +2 +3\.60555 +2' \
  '^white noise: N = ' -- --rate 2 -
expect_ok header "value\n$hand" '"n":5' -- --json -
expect_ok csv_column "t,LED1,LED2\n0,1,9\n1,2,9\n2,4,9\n3,7,9\n4,11,9\n" '"n":5' \
  '"oadev":1\.9364916731037085' -- --column 1 --json -
expect_ok blank_lines "1\n\n2\n4\n  \n7\n11\n" '"n":5' -- --json -
expect_ok tau_list "$hand" '"m":1,' '"m":2,' -- --rate 2 --taus 0.5,1,100 --json -
expect_ok decade "$hand" '"m":1,' '"m":2,' -- --taus decade --json -
expect_ok constant "5\n5\n5\n5\n" '"ok":false' '"message":"[^"]*constant' '"N":null' -- --json -
expect_ok not_found "$hand" 'white noise: not found: ' -- --taus 1 -

printf '%b' "$hand" >"$tmp/data.txt"
expect_ok file_arg "" '"n":5' -- --json "$tmp/data.txt"

expect_ok comments "# recorded 2026-12-18\n# rate 2 Hz\nvalue\n1\n# between\n2\n4\n7\n11\n" '"n":5' -- --json -
expect_ok bom_header "\xEF\xBB\xBFvalue\n$hand" '"n":5' -- --json -
expect_error malformed_first "1e-9x\n1\n2\n4\n" '<stdin>:1: .1e-9x. is not a number' -
expect_error dash_first "-\n1\n2\n4\n" '<stdin>:1: .-. is not a number' -
expect_error negative_column "$hand" '--column: must be >= 0' --column=-1 -
expect_error directory "" "$tmp: is a directory" "$tmp"
expect_error device "" "/dev/zero: not a regular file" /dev/zero
expect_error not_a_number "1\n2\nabc\n4\n" '^vlp allan: <stdin>:3: .abc. is not a number' -
expect_error header_not_first "1\nvalue\n2\n4\n" '<stdin>:2: .value. is not a number' -
expect_error nan "1\nnan\n2\n4\n" '<stdin>:2: value must be finite' -
expect_error inf "1\n2\n4\n-inf\n" '<stdin>:4: value must be finite' -
expect_error empty_cell "t,a\n1,\n2,3\n" '<stdin>:2: .. is not a number' --column 1 -
expect_error no_column "t,a\n1,2\n3,4\n" '<stdin>:2: no column 2' --column 2 -
expect_error too_few "1\n2\n" '<stdin>: 2 samples; at least 3' -
expect_error empty_input "" '<stdin>: 0 samples' -
expect_error unreadable "" "$tmp/missing.txt: cannot open file" "$tmp/missing.txt"
expect_error bad_tau "$hand" "--taus: 'x' is not a positive number" --taus 1,x -
expect_error negative_tau "$hand" "--taus: '-1' is not a positive number" --taus=-1 -
expect_error tau_too_long "$hand" '--taus: no tau fits 5 samples at 1 Hz' --taus 3 -
expect_error bad_rate "$hand" '--rate: must be finite and > 0' --rate 0 -
expect_error nan_rate "$hand" '--rate: must be finite and > 0' --rate nan -

# With a map: NOISE.json of an RSS CSV, each LED's sigma(tau0) over the first --still-s
# seconds (LED1 there 1, 2, 4, 7, 11: sqrt(3.75)), then the receiver moves (not used).
# LED3 has two readings in those rows, LED4 and LED5 no column: no sigma, each named.
printf 't,LED1,LED2,LED3\n0,1,0.5,0.2\n1,2,0.5,\n2,4,0.6,\n3,7,0.5,0.3\n4,11,0.6,\n5,100,3,1\n6,300,9,2\n' >"$tmp/rss.csv"
if "$vlp" allan --map "$map" --still-s 4 --noise-out "$tmp/noise.json" --json "$tmp/rss.csv" >"$tmp/out" 2>"$tmp/err"; then
  python3 - "$tmp/noise.json" "$tmp/out" <<'PY' || fail "noise-out: $(cat "$tmp/noise.json") $(cat "$tmp/out")"
import json, math, sys
noise, report = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
assert sorted(noise) == ["LED1", "LED2"], noise
assert abs(noise["LED1"] - math.sqrt(3.75)) < 1e-12 and abs(noise["LED2"] - math.sqrt(0.00375)) < 1e-12, noise
assert report["rows"] == 5 and [l["readings"] for l in report["leds"]] == [5, 5, 2, 0, 0], report
PY
  for led in LED3 LED4 LED5; do grep -q "$led: .* readings in the still rows, no sigma" "$tmp/err" || fail "$led not named: $(cat "$tmp/err")"; done
  "$vlp" solve --map "$map" --noise "$tmp/noise.json" "$tmp/rss.csv" >/dev/null 2>&1 || fail "vlp solve does not read the NOISE.json"
else
  fail "allan --map --noise-out: $(cat "$tmp/err")"
fi
"$vlp" allan --map "$map" --noise-out "$tmp/all.json" "$tmp/rss.csv" >/dev/null 2>&1 || fail "allan --map, all rows"
grep -q '"LED1"' "$tmp/all.json" || fail "all rows: $(cat "$tmp/all.json")"
expect_error map_without_out "" '--map: needs --noise-out' --map "$map" "$tmp/rss.csv"
expect_error still_zero "" '--still-s: must be a number > 0' --map "$map" --noise-out "$tmp/x.json" --still-s 0 "$tmp/rss.csv"
expect_error no_led_enough "" 'no LED has 3 readings in the first 0.5 s' --map "$map" --noise-out "$tmp/x.json" \
  --still-s 0.5 "$tmp/rss.csv"
# A time that steps back among the still rows is refused, naming the line (rows from
# before the first counted as still: 20 of a 2 s moving file once).
printf 't,LED1,LED2,LED3\n2,1,0.5,0.2\n1,2,0.5,0.3\n0,4,0.6,0.2\n' >"$tmp/back.csv"
expect_error time_back "" 'back.csv:3: the time steps back in the still rows' --map "$map" --noise-out "$tmp/x.json" \
  --still-s 4 "$tmp/back.csv"
[[ ! -e $tmp/x.json ]] || fail "a refused run wrote its NOISE.json"

if [[ $failures -ne 0 ]]; then echo "$failures failure(s)"; exit 1; fi
echo "all vlp allan CLI checks passed"
