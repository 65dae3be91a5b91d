#!/usr/bin/env bash
# vlp calibrate on a field run with ground truth, and vlp eval field on the shared runs.
# Usage: test_calibrate_cli.sh VLP DATA_DIR (tests/data/ob-gins-vlp-1203)
set -euo pipefail
vlp=$1 data=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail=0
check() { if eval "$2"; then echo "ok: $1"; else echo "FAIL: $1"; fail=1; fi; }

# The run with ground truth is the survey; the calibrated map is what the other commands load.
"$vlp" calibrate --map "$data/room.toml" --out "$work/cal.toml" --fit gain,order --json \
  "$data/field-185802.tsv" >"$work/cal.json" 2>"$work/cal.err"
check "every LED fitted, with a standard error and a model error" \
  "jq -e '[.leds[] | select(.fitted and .gain.se > 0 and .order.se > 0 and .model_error > 0)] | length == 5' $work/cal.json >/dev/null"
check "the unknown author_* columns are named once" "grep -c author_x_m $work/cal.err | grep -qx 1"
check "calibrated map carries model_error" "grep -q '^model_error' $work/cal.toml"
"$vlp" solve --map "$work/cal.toml" "$data/field-185802.tsv" >"$work/solve.csv" 2>/dev/null
check "vlp solve loads the calibrated map" "[[ \$(grep -vc '^#' $work/solve.csv) -gt 60 ]]"

# A heading_deg column turns the estimated tilt with the carrier: a constant heading
# changes nothing, a turning one changes the tilt; the column is not warned about.
awk -F'\t' 'BEGIN{OFS="\t"} /^#/{next} NR>0 && $1=="t"{print $0, "heading_deg"; next} {print $0, 0}' \
  "$data/field-185802.tsv" >"$work/h0.tsv"
awk -F'\t' 'BEGIN{OFS="\t"} /^#/{next} $1=="t"{print $0, "heading_deg"; next} {k++; print $0, 6*k}' \
  "$data/field-185802.tsv" >"$work/h6.tsv"
"$vlp" track --map "$data/room.toml" --tilt estimate --json "$data/field-185802.tsv" >"$work/t.json" 2>/dev/null
"$vlp" track --map "$data/room.toml" --tilt estimate --json "$work/h0.tsv" >"$work/t0.json" 2>"$work/t0.err"
"$vlp" track --map "$data/room.toml" --tilt estimate --json "$work/h6.tsv" >"$work/t6.json" 2>/dev/null
check "a constant heading_deg changes no output" "cmp -s $work/t.json $work/t0.json"
check "heading_deg is not an ignored column" "! grep -q \"'heading_deg'\" $work/t0.err"
check "a turning heading_deg turns the tilt" "! cmp -s <(jq -c .tilt_deg $work/t.json) <(jq -c .tilt_deg $work/t6.json)"
"$vlp" track --map "$data/room.toml" --gain estimate --json "$data/field-185802.tsv" >"$work/tg.json" 2>/dev/null
check "--gain estimate: every row says its gain" \
  "jq -e -s 'length > 60 and all(.gain | type == \"number\" and . > 0)' $work/tg.json >/dev/null"
check "--gain fixed (the default) says none" "jq -e -s 'all(has(\"gain\") | not)' $work/t.json >/dev/null"
if "$vlp" track --map "$data/room.toml" --gain sometimes "$data/field-185802.tsv" >/dev/null 2>"$work/e6"; then
  echo "FAIL: --gain sometimes accepted"; fail=1
else check "--gain: a bad value refused and named" "grep -q sometimes $work/e6"; fi

# Refusals: a survey without truth columns, a missing map, a bad --fit.
grep -v '^#' "$data/field-185802.tsv" | cut -f1-9 >"$work/no-truth.tsv"
if "$vlp" calibrate --map "$data/room.toml" --out "$work/x.toml" "$work/no-truth.tsv" 2>"$work/e1"; then
  echo "FAIL: survey without truth accepted"; fail=1
else check "survey without truth refused with a message" "grep -qi 'true_x_m' $work/e1"; fi
# Rows whose truth cells are empty are left out, and counted in a warning naming the
# first; with none left the survey is refused and nothing written.
awk 'BEGIN { FS = OFS = "\t" } /^#/ { print; next } { n++ } n >= 20 && n <= 29 { $15 = ""; $16 = "" } { print }' \
  "$data/field-185802.tsv" >"$work/gap-survey.tsv"
"$vlp" calibrate --map "$data/room.toml" --out "$work/gap.toml" --json "$work/gap-survey.tsv" >"$work/gap-cal.json" 2>"$work/gap-cal.err"
check "survey rows without truth: left out, counted, the first named" \
  "jq -e '.survey_rows == 52' $work/gap-cal.json >/dev/null &&
   grep -q 'gap-survey.tsv:27: 10 of 62 rows without true_x_m and true_y_m left out' $work/gap-cal.err"
awk 'BEGIN { FS = OFS = "\t" } /^#/ { print; next } { n++ } n >= 2 { $15 = ""; $16 = "" } { print }' \
  "$data/field-185802.tsv" >"$work/empty-truth.tsv"
if "$vlp" calibrate --map "$data/room.toml" --out "$work/empty-truth.toml" "$work/empty-truth.tsv" >/dev/null 2>"$work/e8"; then
  echo "FAIL: a survey whose truth cells are all empty accepted"; fail=1
else check "a survey whose truth cells are all empty refused, nothing written" \
  "grep -q 'no row with true_x_m and true_y_m' $work/e8 && [[ ! -e $work/empty-truth.toml ]]"; fi
# Truth outside the room (true_z_m -5: a fitted model error of 133 % was then reported as
# an error of the output map, never written): refused, naming the line.
awk 'BEGIN { FS = OFS = "\t" } /^#/ { print; next } { n++ } n == 5 { $17 = -5 } { print }' \
  "$data/field-185802.tsv" >"$work/z-survey.tsv"
if "$vlp" calibrate --map "$data/room.toml" --out "$work/z.toml" "$work/z-survey.tsv" >/dev/null 2>"$work/e13"; then
  echo "FAIL: survey truth outside the room accepted"; fail=1
else check "survey truth outside the room refused, naming its line, nothing written" \
  "grep -q 'z-survey.tsv:12: truth (.*, -5) m is outside the map' $work/e13 && [[ ! -e $work/z.toml ]]"; fi
if "$vlp" calibrate --map "$work/none.toml" --out "$work/x.toml" "$data/field-185802.tsv" 2>"$work/e2"; then
  echo "FAIL: missing map accepted"; fail=1
else check "missing map named" "grep -q none.toml $work/e2"; fi
if "$vlp" calibrate --map "$data/room.toml" --out "$work/x.toml" --fit gain,colour "$data/field-185802.tsv" 2>"$work/e3"; then
  echo "FAIL: --fit colour accepted"; fail=1
else check "bad --fit named" "grep -q colour $work/e3"; fi
check "nothing written on refusal" "[[ ! -e $work/x.toml ]]"
if "$vlp" calibrate --map "$data/room.toml" --out "$work/x.toml" --fit gain,order,receiver "$data/field-185802.tsv" \
  2>"$work/e4"; then
  echo "FAIL: --fit order,receiver accepted"; fail=1
else check "--fit order,receiver refused: they trade off" "grep -q 'trade off' $work/e4 && [[ ! -e $work/x.toml ]]"; fi

# The receiver's own order, shared by all LEDs: fitted with its standard error, written
# into the map's [receiver], and the LEDs' residuals fall with it (on this run the
# photodiode's response is nearer cos^0.7 than cos): one constant shared by five LEDs
# lowers every one's.
"$vlp" calibrate --map "$data/room.toml" --out "$work/rx.toml" --fit gain,receiver --json \
  "$data/field-185802.tsv" >"$work/rx.json" 2>/dev/null
"$vlp" calibrate --map "$data/room.toml" --out "$work/g.toml" --json "$data/field-185802.tsv" \
  >"$work/g.json" 2>/dev/null
check "--fit gain,receiver: the receiver order with its standard error" \
  "jq -e '.ok and .receiver_order.se > 0 and (.receiver_order.value | . > 0.2 and . < 3)' $work/rx.json >/dev/null"
check "--fit gain,receiver: the order is the map's" \
  "grep -A3 '^\[receiver\]' $work/rx.toml |
     grep -q \"lambertian_order = \$(jq -r .receiver_order.value $work/rx.json | cut -c1-6)\""
check "--fit gain,receiver: a smaller residual RMS for every LED than gain alone" \
  "jq -e -s '[.[0].leds, .[1].leds] | transpose | all(.[0].residual_rms < .[1].residual_rms)' \
     $work/rx.json $work/g.json >/dev/null"

# A survey that cannot determine what is asked (one run's path for gain, order and
# position): the constants it would trade into values no lamp has (negative order, a
# lamp outside the room) are refused per LED, and the map written stays loadable.
paste <(cut -f1,5-9 "$data/VLP_2022123_171728.txt") <(cut -f2-4 "$data/ground_truth_2022123_171728.txt") |
  { printf 't\tLED1\tLED2\tLED3\tLED4\tLED5\ttrue_x_m\ttrue_y_m\ttrue_z_m\n'; cat; } >"$work/171728.tsv"
"$vlp" calibrate --map "$data/room.toml" --out "$work/wild.toml" --fit gain,order,position --json \
  "$work/171728.tsv" >"$work/wild.json" 2>/dev/null || true
check "unphysical fits refused and named" \
  "jq -e '[.leds[] | select(.fitted | not) | select(.message | test(\"not positive|outside the room\"))] | length >= 1' $work/wild.json >/dev/null"
check "the map with the refused LEDs left nominal loads" "\"$vlp\" solve --map $work/wild.toml $work/171728.tsv >/dev/null 2>&1"
# Two survey files are two recordings (the model error cross-validated file by file).
"$vlp" calibrate --map "$data/room.toml" --out "$work/two.toml" --fit gain,receiver --json \
  "$work/171728.tsv" "$data/field-185802.tsv" >"$work/two.json" 2>/dev/null
check "two survey files: the rows of both, both named in the map" \
  "jq -e '.ok and .survey_rows == 122' $work/two.json >/dev/null && grep -q '171728.tsv, .*field-185802.tsv' $work/two.toml"

# vlp eval field: every row of every run positioned by the tracker, none outside the room.
"$vlp" eval field "$data" --json --rows "$work/rows.csv" >"$work/field.json" 2>/dev/null
others='(.runs | length) == 3 and all(.runs[]; . as $r | ($r.calibrated_on | split(",") | length) == 2 and ($r.calibrated_on | contains($r.run) | not))'
check "three runs, each calibrated on the two others" "jq -e '$others' $work/field.json >/dev/null"
check "tracker: a position for every row" "jq -e 'all(.runs[]; .track.without_position == 0 and .track.rows >= 60)' $work/field.json >/dev/null"
check "tracker: no position outside the room" "jq -e 'all(.runs[]; .track.outside_room == 0)' $work/field.json >/dev/null"
# Issue 6: no output more than 0.5 m from the truth is reported ok (2 were, on the tilted
# run, before the tracker chose among a fix's suspects).
check "tracker: nothing reported ok more than 0.5 m off" "jq -e 'all(.runs[]; .track.ok_far == 0)' $work/field.json >/dev/null"
# Nor is a fix with the model error, the tracker's own (5 were before ambiguous fixes
# stopped counting as ok).
check "model-error fixes: nothing reported ok more than 0.5 m off" \
  "jq -e 'all(.runs[]; .model_error.ok_far == 0)' $work/field.json >/dev/null"
# Their ellipse holds the truth about as often as it says: it widens where the residuals
# exceed R (the variance factor). By Eq. 25 alone it held 81 / 82 / 98 % of the rows.
check "model-error fixes: the truth inside the 95 % ellipse in 90 % of the rows of every run" \
  "jq -e 'all(.runs[]; .model_error.inside_95 >= 0.9)' $work/field.json >/dev/null"
# Without a room.toml, eval field uses its built-in copy of this one: the same results,
# the run calibrated on nothing (on the nominal map) included.
mkdir "$work/no-room"
for f in "$data"/*; do [[ $(basename "$f") == room.toml ]] || ln -s "$(realpath "$f")" "$work/no-room/"; done
"$vlp" eval field "$data" --calibrate-on VLP_2022123_185802.txt --json >"$work/with-room.json" 2>/dev/null
"$vlp" eval field "$work/no-room" --calibrate-on VLP_2022123_185802.txt --json >"$work/built-in.json" 2>/dev/null
check "without room.toml: the built-in room gives the same results" \
  "cmp -s <(jq -S 'del(.map)' $work/with-room.json) <(jq -S 'del(.map)' $work/built-in.json)"
# Under the defaults no fix is ambiguous; with the tilted receiver taken as level some are.
"$vlp" eval field "$data" --tilt level --rows "$work/level-rows.csv" >/dev/null 2>&1
check "--rows: an ambiguous fix more than 0.5 m off says why" \
  "awk -F, 'NR > 1 && \$13 == \"ambiguous\" && \$16 > 0.5 { n++; if (\$0 !~ /not identifiable/) bad++ }
            END { exit !(n > 0 && bad == 0) }' $work/level-rows.csv"
# --rows: one line per row of every run, the same errors as the summary.
check "--rows: a header and a line for every row" \
  "[[ \$(head -1 $work/rows.csv | cut -d, -f1-5) == run,t_s,true_x_m,true_y_m,track_status && \$(( \$(wc -l <$work/rows.csv) - 1 )) -eq \$(jq '.all.track.rows' $work/field.json) ]]"
check "the rows each estimator reports ok, none for the authors' solution (it gives no status)" \
  "jq -e '[.runs[], .all] | all(.track.ok > 0 and .track.ok <= .track.rows and .model_error.ok <= .model_error.rows
     and .authors.ok == null and .authors.ok_far == null)' $work/field.json >/dev/null"
check "--rows: every degraded tracker row says why, in the last column" \
  "[[ \$(head -1 $work/rows.csv | awk -F, '{ print \$NF }') == track_message ]] &&
   awk -F, 'NR > 1 && \$5 == \"degraded\" { n++; if (\$NF == \"\") bad++ } END { exit !(n > 0 && bad == 0) }' $work/rows.csv"
check "--rows: its tracker errors give the summary's mean" \
  "awk -F, -v m=\$(jq '.all.track.mean_m' $work/field.json) 'NR > 1 { s += \$10; n++ } END { exit !(n > 0 && (s / n - m) ^ 2 < 1e-12) }' $work/rows.csv"
# Issue 6: weighting by R with the model error is never worse than equal weights. It
# failed on the tilted and clean runs while the model error was one independent part per
# LED; with the shared gain and tilt measured apart (noise_model.hpp) it holds, under the
# defaults and with gains alone fitted under per-row survey tilts.
check "model-error R no worse than equal weights on every run" \
  "jq -e 'all(.runs[]; .model_error.mean_m <= .equal.mean_m)' $work/field.json >/dev/null"
"$vlp" eval field "$data" --fit gain --survey-tilt 0.05 --json >"$work/gain.json" 2>/dev/null
check "--fit gain --survey-tilt 0.05: model-error R no worse than equal weights on every run" \
  "jq -e 'all(.runs[]; .model_error.mean_m <= .equal.mean_m)' $work/gain.json >/dev/null"
# Each run calibrated on one other run alone: the same, on all six pairs.
for one in VLP_2022123_171728.txt VLP_2022123_171955.txt VLP_2022123_185802.txt; do
  "$vlp" eval field "$data" --calibrate-on "$one" --json >"$work/on-$one.json" 2>/dev/null
  check "calibrated on $one alone: model-error R no worse than equal weights on the other runs" \
    "jq -e 'all(.runs[] | select(.calibrated_on != \"\"); .model_error.mean_m <= .equal.mean_m)' $work/on-$one.json >/dev/null"
  # The run calibrated on nothing is positioned on the nominal map, whose model_error
  # (0.1) says how far its constants are trusted. Without it the online estimate started
  # at 0 and stayed low: on the tilted run 3 tracker outputs were ok > 0.5 m off, the
  # truth inside the tracker's 95 % ellipse in 15 % of the rows, and the model-error
  # fixes were worse than equal weights on all three runs.
  check "$one on the nominal map: nothing ok > 0.5 m off, the truth in the 95 % ellipse in 90 % of the rows" \
    "jq -e '.runs[] | select(.calibrated_on == \"\") | .track.ok_far == 0 and .model_error.ok_far == 0 and
       .track.inside_95 >= 0.9 and .model_error.inside_95 >= 0.9' $work/on-$one.json >/dev/null"
  check "$one on the nominal map: model-error R no worse than equal weights" \
    "jq -e '.runs[] | select(.calibrated_on == \"\") | .model_error.mean_m <= .equal.mean_m' $work/on-$one.json >/dev/null"
done
# The same for a user who tracks the tilted run on the nominal map.
paste <(cut -f1,5-9 "$data/VLP_2022123_171955.txt") <(cut -f2-3 "$data/ground_truth_2022123_171955.txt") |
  { printf 't\tLED1\tLED2\tLED3\tLED4\tLED5\ttrue_x_m\ttrue_y_m\n'; cat; } >"$work/171955.tsv"
"$vlp" track --map "$data/room.toml" --tilt estimate --json "$work/171955.tsv" >"$work/nominal.json" 2>/dev/null
check "vlp track on the nominal map: every row, nothing ok > 0.5 m off" \
  "jq -e -s 'length == 60 and all(.error_m | type == \"number\") and all(.status != \"ok\" or .error_m <= 0.5)' \
     $work/nominal.json >/dev/null"
# vlp solve --tilt estimate on the tilted run, calibrated on the two others: the fixes
# gain on the level ones. Under a tilt prior of 0.05 they did not (0.147 m and 0.147 m);
# at the tracker's 0.1 they are 0.109 m. On the level run estimating costs nothing.
"$vlp" solve --map "$work/two.toml" --tilt estimate --json "$work/171955.tsv" >"$work/s-est.json" 2>/dev/null
"$vlp" solve --map "$work/two.toml" --json "$work/171955.tsv" >"$work/s-map.json" 2>/dev/null
mean_error='map(.error_m // empty) | add / length'
check "vlp solve --tilt estimate on the tilted run: 15 % below the level fixes' mean error" \
  "jq -e -n --slurpfile e $work/s-est.json --slurpfile m $work/s-map.json \
     '(\$e | $mean_error) < 0.85 * (\$m | $mean_error)' >/dev/null"
"$vlp" calibrate --map "$data/room.toml" --out "$work/not-clean.toml" --fit gain,receiver \
  "$work/171728.tsv" "$work/171955.tsv" >/dev/null 2>&1
"$vlp" solve --map "$work/not-clean.toml" --tilt estimate --json "$data/field-185802.tsv" >"$work/c-est.json" 2>/dev/null
"$vlp" solve --map "$work/not-clean.toml" --json "$data/field-185802.tsv" >"$work/c-map.json" 2>/dev/null
check "vlp solve --tilt estimate on the level run: within 5 % of the level fixes' mean error" \
  "jq -e -n --slurpfile e $work/c-est.json --slurpfile m $work/c-map.json \
     '(\$e | $mean_error) <= 1.05 * (\$m | $mean_error)' >/dev/null"
# A user's first command, vlp solve at its defaults on the nominal map: over the three
# runs its model-error fixes are better than equal weights (0.127 against 0.139 m). Before
# the map gave the receiver's tilt error (model_tilt_error) they were worse on each run
# (0.205 m over the three); the level run alone still is (0.101 against 0.082 m).
for run in "$work/171728.tsv" "$work/171955.tsv" "$data/field-185802.tsv"; do
  "$vlp" solve --map "$data/room.toml" --json "$run" 2>/dev/null
done >"$work/first.json"
for run in "$work/171728.tsv" "$work/171955.tsv" "$data/field-185802.tsv"; do
  "$vlp" solve --map "$data/room.toml" --noise-model paper --json "$run" 2>/dev/null
done >"$work/first-equal.json"
check "vlp solve's defaults on the nominal map: below equal weights' mean error over the three runs" \
  "jq -e -n --slurpfile e $work/first.json --slurpfile m $work/first-equal.json \
     '(\$e | $mean_error) < (\$m | $mean_error)' >/dev/null"
# Given each run's white noise, the Allan deviation at tau0 of its first 21 rows (the
# receiver still; `vlp allan --map --noise-out`, as vlp eval field takes it), the nominal
# map's model error beats equal weights on every run: what the level run loses above is
# the white sigma the fixes estimate without it (0.101 against 0.082 m; with it 0.081).
for run in "$work/171728.tsv" "$work/171955.tsv" "$data/field-185802.tsv"; do
  "$vlp" allan --map "$data/room.toml" --still-s 20 --noise-out "$work/static-noise.json" "$run" >/dev/null 2>&1
  "$vlp" solve --map "$data/room.toml" --noise "$work/static-noise.json" --json "$run" >"$work/with-noise.json" 2>/dev/null
  "$vlp" solve --map "$data/room.toml" --noise-model paper --json "$run" >"$work/run-equal.json" 2>/dev/null
  check "vlp solve on the nominal map with the static rows' Allan sigma: below equal weights on $(basename "$run")" \
    "jq -e -n --slurpfile e $work/with-noise.json --slurpfile m $work/run-equal.json \
       '(\$e | $mean_error) < (\$m | $mean_error)' >/dev/null"
done
if "$vlp" solve --map "$data/room.toml" --tilt estimate --tilt-sigma 0 "$work/171955.tsv" >/dev/null 2>"$work/e8"; then
  echo "FAIL: --tilt-sigma 0 accepted"; fail=1
else check "--tilt-sigma 0 refused, the flag named" "grep -q -- --tilt-sigma $work/e8"; fi
# A looser ok: more of the rows ok (2 of 60 at the default 0.15 m, 59 at 0.3), still
# none far off; a sigma that is not positive is refused, named.
"$vlp" track --map "$data/room.toml" --tilt estimate --max-ok-sigma-m 0.3 --json "$work/171955.tsv" \
  >"$work/loose.json" 2>/dev/null
check "--max-ok-sigma-m 0.3: more rows ok than at the default, none > 0.5 m off" \
  "[[ \$(jq -s 'map(select(.status == \"ok\")) | length' $work/loose.json) -gt \
      \$(jq -s 'map(select(.status == \"ok\")) | length' $work/nominal.json) ]] &&
   jq -e -s 'all(.status != \"ok\" or .error_m <= 0.5)' $work/loose.json >/dev/null"
if "$vlp" track --map "$data/room.toml" --max-ok-sigma-m 0 "$work/171955.tsv" >/dev/null 2>"$work/e7"; then
  echo "FAIL: --max-ok-sigma-m 0 accepted"; fail=1
else check "--max-ok-sigma-m 0 refused, the key named" "grep -q max_ok_sigma_m $work/e7"; fi
# And the blocked run, level, at vlp track's defaults. At rows 58-59 three of the five
# lamps are shadowed: the fix finds no position inside the room, and the track, moved
# 1.4 m by the shadowed LEDs the gate let through, said ok.
paste <(cut -f1,5-9 "$data/VLP_2022123_171728.txt") <(cut -f2-3 "$data/ground_truth_2022123_171728.txt") |
  { printf 't\tLED1\tLED2\tLED3\tLED4\tLED5\ttrue_x_m\ttrue_y_m\n'; cat; } >"$work/171728.tsv"
"$vlp" track --map "$data/room.toml" --json "$work/171728.tsv" >"$work/blocked.json" 2>/dev/null
check "vlp track on the nominal map, the blocked run: every row, nothing ok > 0.5 m off" \
  "jq -e -s 'length == 60 and all(.error_m | type == \"number\") and all(.status != \"ok\" or .error_m <= 0.5)' \
     $work/blocked.json >/dev/null"
check "the calibrated map's shared model error: a common gain and a tilt, in the JSON and the map" \
  "jq -e '.model_gain_error > 0 and .model_tilt_error > 0' $work/two.json >/dev/null &&
   grep -A6 '^\[receiver\]' $work/two.toml | grep -q '^model_gain_error = ' &&
   grep -A6 '^\[receiver\]' $work/two.toml | grep -q '^model_tilt_error = '"
# The default calibration fits each run's receiver order on the other runs.
check "every run: a receiver order fitted on the others, with its standard error" \
  "jq -e 'all(.runs[]; .receiver_order.se > 0 and (.receiver_order.value | . > 0.2 and . < 3))' \
     $work/field.json >/dev/null"
# Issue 6 targets, each run calibrated on the two others: mean horizontal error at most
# 0.10 m on the blocked and the tilted run, 0.08 m on the clean one.
target='{"LEDs blocked": 0.10, "tilted": 0.10, "no blockage": 0.08}'
check "tracker: the issue's mean-error targets on every run (0.10 / 0.10 / 0.08 m)" \
  "jq -e --argjson t '$target' '[.runs[] | . as \$r | \$t | to_entries[] as \$e
     | select(\$r.description | test(\$e.key)) | \$r.track.mean_m <= \$e.value] | length == 3 and all' \
     $work/field.json >/dev/null"
check "the tracker's common gain is estimated by default, --gain fixed turns it off" \
  "jq -e '.gain == \"estimate\"' $work/field.json >/dev/null &&
   \"$vlp\" eval field $data --gain fixed --json 2>/dev/null | jq -e '.gain == \"fixed\"' >/dev/null"
check "tracker: all runs below the authors' own mean error" \
  "jq -e '.all.track.mean_m < .all.authors.mean_m' $work/field.json >/dev/null"
# --calibrate-on: every run calibrated on one run alone; that run on the nominal map.
"$vlp" eval field "$data" --calibrate-on VLP_2022123_185802.txt --json >"$work/one.json" 2>/dev/null
check "--calibrate-on: the others on that run, it on the nominal constants" \
  "jq -e '[.runs[] | .calibrated_on] == [\"VLP_2022123_185802.txt\", \"VLP_2022123_185802.txt\", \"\"]' \
     $work/one.json >/dev/null"
check "--calibrate-on: a position for every row, none outside the room" \
  "jq -e 'all(.runs[]; .track.without_position == 0 and .track.outside_room == 0)' $work/one.json >/dev/null"
if "$vlp" eval field "$data" --calibrate-on VLP_nope.txt >/dev/null 2>"$work/e5"; then
  echo "FAIL: --calibrate-on an unknown run accepted"; fail=1
else check "--calibrate-on an unknown run refused and named" "grep -q VLP_nope.txt $work/e5"; fi
check "each run's gyro turns the tracker's tilt" "jq -e 'all(.runs[]; .gyro)' $work/field.json >/dev/null"
"$vlp" eval field "$data" --no-gyro --json >"$work/nogyro.json" 2>/dev/null
check "--no-gyro: no run uses it" "jq -e 'all(.runs[]; .gyro | not)' $work/nogyro.json >/dev/null"
"$vlp" eval field "$data" --accel --json >"$work/accel.json" 2>/dev/null
check "--accel: every run's tilt from its accelerometer, on a calibrated mounting" \
  "jq -e 'all(.runs[]; .accel and (.mount_tilt_deg | length) == 2) and ([.runs[] | select(.accel)] | length) == 3' $work/accel.json >/dev/null"
check "--accel: no position outside the room, one for every row" \
  "jq -e 'all(.runs[]; .track.outside_room == 0 and .track.without_position == 0)' $work/accel.json >/dev/null"
# A run whose ground truth has a gap (rows 31-40 of the tilted run removed): those rows
# are tracked as recorded, not dropped (before, they were left out unsaid and the tracker
# saw a 10 s gap), and the summary scores the 50 rows with truth and says so.
mkdir "$work/gt-gap"
for f in "$data"/*; do [[ $(basename "$f") == ground_truth_2022123_171955.txt ]] || ln -s "$(realpath "$f")" "$work/gt-gap/"; done
awk '/^#/ || !NF { print; next } { if (++n <= 30 || n > 40) print }' "$data/ground_truth_2022123_171955.txt" \
  >"$work/gt-gap/ground_truth_2022123_171955.txt"
"$vlp" eval field "$work/gt-gap" --json --rows "$work/gap-rows.csv" >"$work/gap.json" 2>/dev/null
check "a ground-truth gap: 50 rows scored, 10 without truth counted" \
  "jq -e '.runs[1].track.rows == 50 and .runs[1].rows_without_truth == 10 and
          ([.runs[0], .runs[2]] | all(.rows_without_truth == 0))' $work/gap.json >/dev/null"
check "a ground-truth gap: every row of the run tracked, those without truth too" \
  "awk -F, '\$1 == \"VLP_2022123_171955.txt\" { n++; if (\$6 + 0 == \$6 && \$6 != \"nan\") pos++; if (\$3 == \"nan\") gap++ }
            END { exit !(n == 60 && pos == 60 && gap == 10) }' $work/gap-rows.csv"
"$vlp" eval field "$work/gt-gap" >"$work/gap.txt" 2>/dev/null
check "a ground-truth gap: the summary says so" \
  "grep -q '^VLP_2022123_171955.txt .*: 50 rows with ground truth (10 more without: tracked, not scored)' $work/gap.txt"
mkdir "$work/empty-run"
for f in "$data"/*; do [[ $(basename "$f") == VLP_2022123_171955.txt ]] || ln -s "$(realpath "$f")" "$work/empty-run/"; done
printf '# no rows\n' >"$work/empty-run/VLP_2022123_171955.txt"
if "$vlp" eval field "$work/empty-run" >/dev/null 2>"$work/e6"; then
  echo "FAIL: a run without rows accepted"; fail=1
else check "a run without rows refused and named" "grep -q 'VLP_2022123_171955.txt: no rows' $work/e6"; fi
# A run without a static start has no Allan sigma: the summary says so, and that its
# Eq. 22 column is then the equal weights' fix (it was "from the first 1 static rows").
mkdir "$work/no-static"
for f in "$data"/*; do [[ $(basename "$f") == VLP_2022123_185802.txt ]] || ln -s "$(realpath "$f")" "$work/no-static/"; done
awk '/^#/ || !NF { print; next } { if (++n > 21) print }' "$data/VLP_2022123_185802.txt" >"$work/no-static/VLP_2022123_185802.txt"
"$vlp" eval field "$work/no-static" >"$work/no-static.txt" 2>/dev/null
check "a run without a static start: no Allan sigma, said" \
  "grep -q '^VLP_2022123_185802.txt .*; no Allan sigma (its static start: 1 row): the Eq. 22 fix is C_R I;' $work/no-static.txt"
# A recording cut short mid-line: refused, naming the file and the line.
mkdir "$work/cut-run"
for f in "$data"/*; do [[ $(basename "$f") == VLP_2022123_171955.txt ]] || ln -s "$(realpath "$f")" "$work/cut-run/"; done
head -c -40 "$data/VLP_2022123_171955.txt" >"$work/cut-run/VLP_2022123_171955.txt"
if "$vlp" eval field "$work/cut-run" >/dev/null 2>"$work/e7"; then
  echo "FAIL: a run cut mid-line accepted"; fail=1
else check "a run cut mid-line refused, naming its line" \
  "grep -q 'VLP_2022123_171955.txt:60: 8 columns, 14 expected' $work/e7"; fi
# A map with fewer LEDs than the run's columns: refused (its LED5 was read as LED1's
# std, 62 cells flagged as blocked in the run without blockage). A time that is not
# finite: refused, naming the line.
mkdir "$work/four-leds" "$work/nan-time"
for f in "$data"/*; do
  [[ $(basename "$f") == room.toml ]] || ln -s "$(realpath "$f")" "$work/four-leds/"
  [[ $(basename "$f") == VLP_2022123_171955.txt ]] || ln -s "$(realpath "$f")" "$work/nan-time/"
done
awk '/^\[\[led\]\]/ { n++ } n < 5 { print }' "$data/room.toml" >"$work/four-leds/room.toml"
if "$vlp" eval field "$work/four-leds" >/dev/null 2>"$work/e9"; then
  echo "FAIL: a map with fewer LEDs than the run accepted"; fail=1
else check "a map with fewer LEDs than the run's columns refused" "grep -q '14 columns, 12 expected' $work/e9"; fi
awk 'BEGIN { OFS = "\t" } !/^#/ && NF { if (++n == 5) $1 = "nan" } { print }' "$data/VLP_2022123_171955.txt" \
  >"$work/nan-time/VLP_2022123_171955.txt"
if "$vlp" eval field "$work/nan-time" >/dev/null 2>"$work/e10"; then
  echo "FAIL: a time that is not finite accepted"; fail=1
else check "a time that is not finite refused, naming its line" \
  "grep -q 'VLP_2022123_171955.txt:5: the time is not finite' $work/e10"; fi
# A time that repeats (or steps back) and an IMU sample that is not finite: refused,
# naming the line (the rows were tracked as given, and one NaN accelerometer sample
# changed the --accel results unsaid). A FIFO named README.md is not read (it hung).
mkdir "$work/same-time" "$work/nan-imu" "$work/fifo-readme"
for f in "$data"/*; do
  [[ $(basename "$f") == VLP_2022123_171955.txt ]] || ln -s "$(realpath "$f")" "$work/same-time/"
  [[ $(basename "$f") == 20221203_171958_imu.txt ]] || ln -s "$(realpath "$f")" "$work/nan-imu/"
  [[ $(basename "$f") == README.md ]] || ln -s "$(realpath "$f")" "$work/fifo-readme/"
done
awk 'BEGIN { OFS = "\t" } !/^#/ && NF { if (++n == 7) $1 = prev; prev = $1 } { print }' \
  "$data/VLP_2022123_171955.txt" >"$work/same-time/VLP_2022123_171955.txt"
if "$vlp" eval field "$work/same-time" >/dev/null 2>"$work/e11"; then
  echo "FAIL: a repeated time accepted"; fail=1
else check "a repeated time refused, naming its line" \
  "grep -q 'VLP_2022123_171955.txt:7: time .* does not follow the previous row' $work/e11"; fi
awk '!/^#/ && NF { if (++n == 100) $2 = "nan" } { print }' "$data/20221203_171958_imu.txt" \
  >"$work/nan-imu/20221203_171958_imu.txt"
if "$vlp" eval field "$work/nan-imu" --accel >/dev/null 2>"$work/e12"; then
  echo "FAIL: an IMU sample that is not finite accepted"; fail=1
else check "an IMU sample that is not finite refused, naming its line" \
  "grep -q \"20221203_171958_imu.txt:$(awk '!/^#/ && NF { if (++n == 100) { print NR; exit } }' "$data/20221203_171958_imu.txt"): 'nan' is not a finite number\" $work/e12"; fi
mkfifo "$work/fifo-readme/README.md"
check "a FIFO named README.md does not hang vlp eval field" \
  "timeout 60 $vlp eval field $work/fifo-readme >$work/fifo.txt 2>/dev/null && grep -q '^VLP_2022123_171955.txt' $work/fifo.txt"
check "blockage counted against the authors' flags" "jq -e '.runs[0].blockage.flagged == 34' $work/field.json >/dev/null"
exit $fail
