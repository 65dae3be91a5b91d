#!/usr/bin/env bash
# `vlp plot` end to end: each kind from the tool's own outputs (vlp sim, allan, solve,
# track) to SVG and PNG; an SVG must be well-formed XML holding its axis labels and
# legend (matplotlib keeps SVG text as text), a PNG a PNG of a sensible size; `vlp eval
# paper --plots` writes its seven figures. Bad input
# exits 1 with a message and writes no file. Usage: test_plot_cli.sh PATH/TO/vlp MAP
set -uo pipefail
vlp=$1
map=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
failures=0
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }
cd "$tmp" || exit 1

# The inputs: a static minute for Allan, a lap of the triangle for tracks and errors.
"$vlp" sim --scenario static --at 2,2 --seconds 60 --sigma 0.001 >static.csv || exit 1
"$vlp" allan --rate 10 --column 1 --json static.csv >led1.json || exit 1
"$vlp" allan --rate 10 --column 3 --json static.csv >led3.json || exit 1
"$vlp" sim --scenario triangle --sigma 0.001 >tri.csv || exit 1
"$vlp" track --map "$map" --json tri.csv >track.jsonl || exit 1
"$vlp" solve --map "$map" --json tri.csv >solve.jsonl || exit 1

# svg_has FILE TEXT...: FILE is well-formed SVG and contains every TEXT.
svg_has() {
  local f=$1; shift
  /usr/bin/python3 -c 'import sys, xml.etree.ElementTree as E; r = E.parse(sys.argv[1]).getroot(); sys.exit(r.tag != "{http://www.w3.org/2000/svg}svg")' "$f" ||
    { fail "$f: not well-formed SVG"; return; }
  for t in "$@"; do grep -qF -- "$t" "$f" || fail "$f: no '$t'"; done
  echo "ok: $f"
}
png_ok() {
  file "$1" | grep -q 'PNG image data, [0-9]\{3,4\} x [0-9]\{3,4\}' || fail "$1: not a PNG: $(file "$1")"
  echo "ok: $1"
}
run() {  # run ARGS...: vlp plot must succeed
  "$vlp" plot "$@" 2>err.txt || fail "vlp plot $*: exit $? ($(cat err.txt))"
}

run allan led1.json led3.json --label LED1 --label LED3 --title "static at (2, 2)" -o allan.svg
svg_has allan.svg "tau [s]" "overlapping Allan deviation" "LED1" "LED3 white noise N=" "static at (2, 2)"
n=$(jq -r '.white_noise.N' led1.json)
grep -qF "LED1 white noise N=$(printf '%.3g' "$n")" allan.svg || fail "allan.svg: the fit line is not labelled with N=$n"
run allan led1.json -o allan.png
png_ok allan.png

run track --map "$map" --truth tri.csv track.jsonl solve.jsonl --label EKF --label ALSQ -o track.svg
svg_has track.svg "x [m]" "y [m]" "truth" "EKF" "ALSQ" "LED3" "walls"
run track track.jsonl -o track.png
png_ok track.png

run cdf solve.jsonl track.jsonl --label "ALSQ fixes" --label "EKF" -o cdf.svg
fixes=$(jq -s '[.[] | select(.error_m != null)] | length' solve.jsonl)
svg_has cdf.svg "position error [m]" "CDF" "ALSQ fixes (n=$fixes)"
jq '.error_m // empty' solve.jsonl >errors.txt
run cdf errors.txt -o cdf.png
png_ok cdf.png

run hdop-map --map "$map" --grid 20 -o hdop.svg
svg_has hdop.svg "HDOP (Eq. 27)" "x [m]" "LED1"
run hdop-map --map "$map" --quantity crlb --sigma 0.002 --grid 20 -o crlb.png
png_ok crlb.png

# vlp eval paper --plots: the paper's figures, from a short study (2 fixes a location).
"$vlp" eval paper --trials 2 --plots paper >paper.txt 2>err.txt || fail "eval paper --plots: exit $? ($(cat err.txt))"
grep -q "Table VII" paper.txt || fail "eval paper --plots: the tables are missing from its output"
svg_has paper/fig7.svg "Fig. 7" "HDOP" "MPE before de-noising" "MPE after de-noising" "location"
svg_has paper/allan.svg "tau [s]" "LED1 white noise N=" "LED5"
for t in IV V VI; do
  svg_has paper/cdf-table-$t.svg "Table $t" "before (R = I) (n=" "after (R from Allan) (n=" "position error [m]"
done
svg_has paper/cdf-table-VII.svg "Table VII" "moving average (n=" "wavelet (n=" "after (R from Allan) (n="
svg_has paper/trajectory.svg "Dynamic test" "truth" "EKF, R = I" "EKF, R from Allan" "LED3"
touch file-not-dir
"$vlp" eval paper --trials 2 --plots file-not-dir >/dev/null 2>err.txt && fail "eval --plots onto a file: exit 0"
grep -q "cannot create the directory" err.txt || fail "eval --plots onto a file: $(cat err.txt)"

# Bad input: exit 1, a message, no output file.
# expect_error NAME PATTERN ARGS...
expect_error() {
  local name=$1 pattern=$2; shift 2
  rm -f out.svg out.png
  "$vlp" plot "$@" >out.txt 2>err.txt
  local rc=$?
  [[ $rc == 1 ]] || fail "$name: exit $rc, expected 1"
  grep -Eq -- "$pattern" err.txt || fail "$name: stderr lacks /$pattern/: $(cat err.txt)"
  [[ ! -e out.svg && ! -e out.png ]] || fail "$name: wrote an output file"
  echo "ok: $name"
}
echo '{"points": [' >broken.json
echo '{"no": "points"}' >other.json
printf '{"x_m": 1, "y_m": 2}\nnot json\n' >bad.jsonl
printf '{"t": 0, "x_m": 1}\n' >noerr.jsonl
expect_error "not JSON" "broken.json: not valid JSON" allan broken.json -o out.svg
expect_error "not allan output" "other.json: not the output of .vlp allan --json" allan other.json -o out.svg
expect_error "missing file" "nothere.json" allan nothere.json -o out.svg
expect_error "bad extension" "must end in .svg or .png" allan led1.json -o out.pdf
expect_error "a bad JSON line" "bad.jsonl:2: not valid JSON" track bad.jsonl -o out.svg
expect_error "no positions" "noerr.jsonl: no positions" track noerr.jsonl -o out.svg
# A line nested 100000 deep overflowed the stack (the value was copied recursively).
python3 -c 'print("[" * 100000 + "]" * 100000)' >deep.jsonl
expect_error "JSON nested too deep" "deep.jsonl:1: not valid JSON: nested deeper than 64" cdf deep.jsonl -o out.svg
expect_error "no errors" "noerr.jsonl: no errors" cdf noerr.jsonl -o out.svg
expect_error "truth without a map" "--truth needs --map" track track.jsonl --truth tri.csv -o out.svg
expect_error "bad grid" "--grid must be 2-200" hdop-map --map "$map" --grid 1 -o out.svg
VLP_PYTHON=/nonexistent/python3 "$vlp" plot allan led1.json -o out.svg 2>err.txt && fail "no python: exit 0"
grep -q "/nonexistent/python3 not found" err.txt || fail "no python: $(cat err.txt)"
mkdir ro && chmod 555 ro
if [[ $(id -u) != 0 ]]; then
  expect_error "unwritable output" "cannot write|failed" allan led1.json -o ro/out.svg
fi

((failures == 0)) || { echo "$failures failure(s)"; exit 1; }
echo "all vlp plot checks passed"
