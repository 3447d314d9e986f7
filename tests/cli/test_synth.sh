#!/bin/bash
# SPDX-License-Identifier: MIT
# mocap synth on a real walk: phases printed, outputs named as documented, the same
# seed the same bytes, --count variations differ, footsteps from JSON kept, and errors
# that name the file and line and leave an existing result untouched.
set -u
B=$MOCAP_DATA/bvh
[ -r "$B/bandai1_walk_normal_001.bvh" ] || { echo "SKIP: shared BVH data not in $B"; exit 77; }
fail() { echo "FAIL: $*"; exit 1; }
T=$TMPDIR
data=$B/bandai1_walk_normal_001.bvh

"$MOCAP" synth --help | grep -q -- '--steps' || fail "--help does not list the options"
"$MOCAP" synth -o "$T/x.bvh" 2>/dev/null; [ $? -eq 2 ] || fail "missing --data is not a usage error"

"$MOCAP" synth --data "$data" --phases >"$T/ph" || fail "--phases failed"
grep -q "left-flat" "$T/ph" && grep -q "right-flat" "$T/ph" || fail "no left/right phases printed"
[ "$(grep -c '^  left \|^  right' "$T/ph")" -ge 10 ] || fail "fewer than 10 footsteps in 6.5 s"

"$MOCAP" synth --data "$data" --seconds 2 --rounds 1 --seed 5 -o "$T/a.bvh" 2>"$T/log" ||
	{ cat "$T/log"; fail "synth failed"; }
cat "$T/log"
grep -q "^Frames: *60" "$T/a.bvh" || fail "2 s at 30 fps is not 60 frames"
grep -q "(0 of [0-9]* frames off)" "$T/log" || fail "footsteps not met"
"$MOCAP" synth --data "$data" --seconds 2 --rounds 1 --seed 5 --count 2 -o "$T/v.bvh" 2>/dev/null ||
	fail "--count run failed"
cmp -s "$T/a.bvh" "$T/v-1.bvh" || fail "the same seed gave other bytes"
cmp -s "$T/v-1.bvh" "$T/v-2.bvh" && fail "two variations are the same motion"
[ -e "$T/v.bvh" ] && fail "v.bvh written with --count 2"
ls -a "$T" | grep -q '\.tmp' && fail "temporary files left behind"

# Footsteps from JSON: the motion lasts until the last one ends (1.6 s = 48 frames).
cat >"$T/steps.json" <<'J'
{"steps": [
  {"foot": "right", "pos": [0.8, 12.4, -410.8], "start": 0.0, "duration": 0.35},
  {"foot": "left", "pos": [1.3, 11.9, -343.4], "start": 0.33, "duration": 0.5},
  {"foot": "right", "pos": [0.9, 12.4, -274.9], "start": 0.87, "duration": 0.5},
  {"foot": "left", "pos": [0.8, 12.5, -206.0], "start": 1.4, "duration": 0.2}
]}
J
"$MOCAP" synth --data "$data" --steps "$T/steps.json" --rounds 1 -o "$T/s.bvh" 2>"$T/log" ||
	{ cat "$T/log"; fail "synth --steps failed"; }
grep -q "^Frames: *48" "$T/s.bvh" || fail "the steps' 1.6 s are not 48 frames"
grep -q "4 footsteps.*(0 of [0-9]* frames off)" "$T/log" || { cat "$T/log"; fail "JSON steps not met"; }

# A broken steps file: file:line in one message, exit 1, the old result kept.
printf '{"steps": [\n  {"foot": "middle", "pos": [0, 0, 0], "start": 0, "duration": 1}\n]}\n' >"$T/bad.json"
cp "$T/a.bvh" "$T/keep.bvh"
"$MOCAP" synth --data "$data" --steps "$T/bad.json" -o "$T/a.bvh" 2>"$T/err"
[ $? -eq 1 ] || fail "a bad steps file does not fail with 1"
grep -q "bad.json:2: foot must be" "$T/err" || { cat "$T/err"; fail "error does not name file and line"; }
cmp -s "$T/a.bvh" "$T/keep.bvh" || fail "a failed run changed the existing output"
# Found by trying what the steps fuzzer accepted: a step at 1e300 s became a garbage
# frame number and the synthesis aborted on an exabyte allocation; --seconds 1e300 was an
# undefined double-to-size_t conversion. Now one line each, exit 1, output kept.
printf '{"steps": [\n {"foot": "left", "pos": [0, 0, 0], "start": 1e300, "duration": 1}]}\n' >"$T/huge.json"
"$MOCAP" synth --data "$data" --steps "$T/huge.json" -o "$T/a.bvh" 2>"$T/err"
[ $? -eq 1 ] || fail "a step at 1e300 s does not fail with 1"
[ "$(wc -l <"$T/err")" -eq 1 ] && grep -q "huge.json:2: a step must end within 1e6 s" "$T/err" ||
	{ cat "$T/err"; fail "huge step: want one line naming file and line"; }
"$MOCAP" synth --data "$data" --seconds 1e300 -o "$T/a.bvh" 2>"$T/err"
[ $? -eq 1 ] || fail "--seconds 1e300 does not fail with 1"
grep -q "at most 1000000" "$T/err" || { cat "$T/err"; fail "--seconds 1e300: no limit named"; }
cmp -s "$T/a.bvh" "$T/keep.bvh" || fail "a failed run changed the existing output"
"$MOCAP" synth --data "$T/nope.bvh" -o "$T/a.bvh" 2>"$T/err" && fail "missing data accepted"
grep -q "nope.bvh" "$T/err" || fail "missing data file not named"
exit 0
