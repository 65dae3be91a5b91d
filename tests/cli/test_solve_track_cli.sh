#!/usr/bin/env bash
# `vlp sim | vlp solve` and `vlp track` end to end, and their bad-input paths (exit 1, one
# line naming file:line where there is one). Usage: test_solve_track_cli.sh PATH/TO/vlp MAP
set -uo pipefail
vlp=$1
map=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
failures=0
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }

# expect_error NAME PATTERN CMD...: exit 1 and stderr matching PATTERN.
expect_error() {
  local name=$1 pattern=$2; shift 2
  "$@" >"$tmp/out" 2>"$tmp/err"
  local rc=$?
  [[ $rc -eq 1 ]] || fail "$name: exit $rc, expected 1"
  grep -Eq -- "$pattern" "$tmp/err" || fail "$name: stderr lacks /$pattern/: $(cat "$tmp/err")"
  [[ $(wc -l <"$tmp/err") -eq 1 ]] || fail "$name: expected one line on stderr: $(cat "$tmp/err")"
}

# A noisy grid with truth columns; noiseless-enough fixes land near the truth.
"$vlp" sim --map "$map" --scenario grid --samples-per-point 2 --sigma 0.0002 --seed 3 >"$tmp/grid.csv" \
  || fail "vlp sim failed"
grep -q '^t,LED1,LED2,LED3,LED4,LED5,true_x_m,true_y_m$' <<<"$(head -1 "$tmp/grid.csv")" || fail "sim header: $(head -1 "$tmp/grid.csv")"
[[ $(wc -l <"$tmp/grid.csv") -eq 51 ]] || fail "sim rows: $(wc -l <"$tmp/grid.csv")"

echo '{"LED1": 0.0002, "LED2": 0.0002, "LED3": 0.0002, "LED4": 0.0002, "LED5": 0.0002}' >"$tmp/noise.json"
"$vlp" solve --map "$map" --noise "$tmp/noise.json" --json "$tmp/grid.csv" >"$tmp/fixes" || fail "solve failed"
[[ $(wc -l <"$tmp/fixes") -eq 50 ]] || fail "one fix per row expected"
bad=$(grep -vc '"status":"ok"' "$tmp/fixes")
[[ $bad -eq 0 ]] || fail "$bad fixes not ok"
worst=$(grep -o '"error_m":[0-9.e-]*' "$tmp/fixes" | cut -d: -f2 | sort -g | tail -1)
awk -v w="$worst" 'BEGIN { exit !(w < 0.05) }' || fail "worst fix error $worst m"
# Into a file first: `| grep -q` would close the pipe early and fail the writer with SIGPIPE.
"$vlp" solve --map "$map" --solver lm "$tmp/grid.csv" >"$tmp/lm" || fail "lm solve failed"
[[ $(grep -c ' ok' "$tmp/lm") -eq 50 ]] || fail "lm table output: $(head -3 "$tmp/lm")"

# Missing LEDs and NaN: a status per row, never a crash.
printf 't,LED1,LED2,LED3,LED4,LED5\n0,0.02,,0.1,,\n1,nan,0.03,0.1,0.02,0.02\n' >"$tmp/sparse.csv"
"$vlp" solve --map "$map" --json "$tmp/sparse.csv" >"$tmp/sparse" || fail "sparse solve failed"
sed -n 1p "$tmp/sparse" | grep -q '"status":"too_few_leds"' || fail "row 1: $(sed -n 1p "$tmp/sparse")"
sed -n 2p "$tmp/sparse" | grep -q '"status":"ok"' || fail "row 2: $(sed -n 2p "$tmp/sparse")"

# Tracking the triangle.
"$vlp" sim --map "$map" --scenario triangle --sigma 0.0003 --seed 4 >"$tmp/tri.csv" || fail "sim triangle"
"$vlp" track --map "$map" --noise "$tmp/noise.json" --json "$tmp/tri.csv" >"$tmp/track" || fail "track failed"
mean=$(grep -o '"error_m":[0-9.e-]*' "$tmp/track" | cut -d: -f2 | awk '{s+=$1; n++} END {print s/n}')
awk -v m="$mean" 'BEGIN { exit !(m < 0.1) }' || fail "mean track error $mean m"
grep -q '"vx_mps"' "$tmp/track" || fail "track output lacks velocity"

# Bad input.
printf 't,LED1,LED2,LED3\n0,0.1,abc,0.2\n' >"$tmp/badcell.csv"
expect_error "bad cell" "badcell.csv:2: 'abc' is not a number" "$vlp" solve --map "$map" "$tmp/badcell.csv"
# A number a double cannot hold was "not a number"; control bytes are shown, not sent.
printf 't,LED1,LED2,LED3\n0,0.1,1e400,0.2\n' >"$tmp/huge.csv"
expect_error "a cell beyond a double" "huge.csv:2: '1e400' is beyond the range of a double" "$vlp" solve --map "$map" "$tmp/huge.csv"
printf 't,LED1,LED2,LED3\n0,0.1,a\001b,0.2\n' >"$tmp/ctl.csv"
expect_error "control byte in a cell" "ctl.csv:2: 'a.x01b' is not a number" "$vlp" track --map "$map" "$tmp/ctl.csv"
# Rows out of time order, or sharing a time: tracked (in time order), and said once each.
awk -F, -v OFS=, 'NR == 4 { $1 = 0.05 } NR == 6 { $1 = prev } { prev = $1; print }' "$tmp/grid.csv" >"$tmp/order.csv"
"$vlp" track --map "$map" "$tmp/order.csv" >"$tmp/out" 2>"$tmp/err" || fail "rows out of order: exit $?"
grep -q "order.csv:4: 1 rows with a time before the previous row's (the first here): tracked in time order" "$tmp/err" \
  || fail "rows out of order: $(cat "$tmp/err")"
grep -q "order.csv:6: 1 rows with the time of the row before" "$tmp/err" || fail "rows sharing a time: $(cat "$tmp/err")"
[[ $(grep -vc '^ *t ' "$tmp/out") -eq $(($(wc -l <"$tmp/grid.csv") - 1)) ]] || fail "rows out of order: not every row tracked"
printf 't,LED1,LED9,LED1\n' >"$tmp/badcol.csv"
expect_error "repeated column" "badcol.csv:1: column 'LED1' repeated" "$vlp" solve --map "$map" "$tmp/badcol.csv"
printf 't,LED1,LED2\n0,0.1\n' >"$tmp/short.csv"
expect_error "short row" "short.csv:2: expected 3 cells" "$vlp" track --map "$map" "$tmp/short.csv"
expect_error "missing csv" "nope.csv: cannot open" "$vlp" solve --map "$map" "$tmp/nope.csv"
printf '[room]\nname = "x"\n' >"$tmp/bad.toml"
expect_error "bad map" "bad.toml:[0-9]+:" "$vlp" solve --map "$tmp/bad.toml" "$tmp/grid.csv"
echo '{"LED7": 0.1}' >"$tmp/n1.json"
expect_error "noise unknown led" "'LED7' is not an LED of the map" "$vlp" solve --map "$map" --noise "$tmp/n1.json" "$tmp/grid.csv"
echo '{"LED1": -1}' >"$tmp/n2.json"
expect_error "noise negative" "must be finite and > 0" "$vlp" track --map "$map" --noise "$tmp/n2.json" "$tmp/grid.csv"
echo '{"LED1": ' >"$tmp/n3.json"
expect_error "noise not json" "not valid JSON" "$vlp" solve --map "$map" --noise "$tmp/n3.json" "$tmp/grid.csv"
# A number beyond a double (an exception without the file's name), and sigmas the
# solvers would have left out unsaid (their squares are 0 or inf).
echo '{"LED1": 1e400}' >"$tmp/n4.json"
expect_error "noise 1e400" "n4.json: not valid JSON" "$vlp" solve --map "$map" --noise "$tmp/n4.json" "$tmp/grid.csv"
echo '{"LED1": 5e-324}' >"$tmp/n5.json"
expect_error "noise 5e-324" "n5.json: 'LED1': sigma .* is beyond what R can hold" \
  "$vlp" solve --map "$map" --noise "$tmp/n5.json" "$tmp/grid.csv"
echo '{"LED2": 1e308}' >"$tmp/n6.json"
expect_error "noise 1e308" "n6.json: 'LED2': sigma .* is beyond what R can hold" \
  "$vlp" track --map "$map" --noise "$tmp/n6.json" "$tmp/grid.csv"
# A UTF-8 BOM at the start of the map, the noise JSON and the CSV is read like none;
# a directory as an input says so (issue 9 point 6).
{ printf '\xEF\xBB\xBF'; cat "$map"; } >"$tmp/bom-map.toml"
{ printf '\xEF\xBB\xBF'; cat "$tmp/noise.json"; } >"$tmp/bom-noise.json"
{ printf '\xEF\xBB\xBF'; cat "$tmp/grid.csv"; } >"$tmp/bom-grid.csv"
"$vlp" solve --map "$tmp/bom-map.toml" --noise "$tmp/bom-noise.json" --json "$tmp/bom-grid.csv" >"$tmp/bom-fixes" \
  || fail "solve with BOMs failed"
cmp -s "$tmp/fixes" "$tmp/bom-fixes" || fail "BOMs changed the fixes"
"$vlp" track --map "$tmp/bom-map.toml" "$tmp/bom-grid.csv" >/dev/null || fail "track with BOMs failed"
expect_error "map is a directory" "$tmp: is a directory" "$vlp" solve --map "$tmp" "$tmp/grid.csv"
expect_error "csv is a device" "/dev/zero: not a regular file" "$vlp" track --map "$map" /dev/zero
expect_error "eval trials" "--trials must be at least 2" "$vlp" eval paper --trials 1

# vlp eval track: the tracker against its fixes on a simulated walk. A row per R and gap;
# a gap loses its frames (3 s at 10 Hz, 2 runs: 60), the track beats its fixes at 10 Hz,
# nothing is ok far off or outside the room.
"$vlp" eval track --paths triangle --rates 10 --seeds 2 --gaps 0,3 --json >"$tmp/et.json" || fail "eval track failed"
python3 - "$tmp/et.json" <<'PY' || fail "eval track: $(cat "$tmp/et.json")"
import json, sys
rows = json.load(open(sys.argv[1]))["rows"]
assert [(r["r"], r["gap_s"]) for r in rows] == [("allan", 0), ("allan", 3), ("scaled", 0), ("scaled", 3)], rows
for a, b in (rows[0:2], rows[2:4]):
    assert a["frames"] == a["tracked"] and b["frames"] == a["frames"] - 60, (a, b)
for r in rows:
    assert r["ratio"] < 1.0 and r["ok_far"] == 0 and r["outside"] == 0 and r["fixes_ok"] > 0.9 * r["frames"], r
PY
"$vlp" eval track --paths triangle --rates 10 --seeds 1 >"$tmp/et.txt" || fail "eval track (table) failed"
[[ $(grep -c '^triangle ' "$tmp/et.txt") -eq 2 ]] || fail "eval track table: $(cat "$tmp/et.txt")"
for bad in "--paths nowhere" "--rates 0" "--rates nan" "--seeds 0" "--gaps -1" "--gaps nan" "--r equal"; do
  # shellcheck disable=SC2086
  if "$vlp" eval track $bad >"$tmp/out" 2>"$tmp/err"; then fail "eval track $bad accepted"; fi
  grep -q -- "${bad%% *}" "$tmp/err" || fail "eval track $bad: the option not named: $(cat "$tmp/err")"
done

if [[ $failures -eq 0 ]]; then echo "1 passed, 0 failed"; else echo "0 passed, 1 failed"; exit 1; fi
