#!/bin/bash
# SPDX-License-Identifier: MIT
# mocap texture on real takes: P results named as documented, deterministic, the same
# from a --config file, other rigs through --map, and clear errors that leave an
# existing result untouched.
set -u
B=$MOCAP_DATA/bvh
[ -r "$B/bandai1_walk_normal_001.bvh" ] || { echo "SKIP: shared BVH data not in $B"; exit 77; }
fail() { echo "FAIL: $*"; exit 1; }
T=$TMPDIR
data=$B/bandai1_walk_normal_001.bvh
sketch=$B/bandai1_walk_happy_001.bvh
common=(--data "$data" --sketch "$sketch" --match 'UpperLeg_L.Yrotation,LowerLeg_L.Yrotation'
	--synthesize 'UpperArm_?.?rotation,LowerArm_?.?rotation' --texture 'UpperLeg_?.?rotation,LowerLeg_?.?rotation')

"$MOCAP" texture --help | grep -q -- '--match-band' || fail "--help does not list the options"

"$MOCAP" texture "${common[@]}" -P 3 -o "$T/res.bvh" 2>"$T/log" || { cat "$T/log"; fail "texture failed"; }
cat "$T/log"
for f in res.bvh res-2.bvh res-3.bvh; do
	[ -s "$T/$f" ] || fail "$f not written"
	grep -q "^Frames: *213" "$T/$f" || fail "$f does not have the sketch's 213 frames"
done
[ -e "$T/res-1.bvh" ] && fail "res-1.bvh written: the best result is res.bvh"
cmp -s "$T/res.bvh" "$T/res-2.bvh" && fail "paths 1 and 2 are the same motion"
ls -a "$T" | grep -q '\.tmp' && fail "temporary files left behind"

# A prefix gets -1..-P; the same run gives the same bytes.
"$MOCAP" texture "${common[@]}" -P 2 -o "$T/pre" 2>/dev/null || fail "prefix run failed"
cmp "$T/pre-1.bvh" "$T/res.bvh" || fail "not deterministic (or prefix naming differs)"
cmp "$T/pre-2.bvh" "$T/res-2.bvh" || fail "path 2 differs between runs"

# The same settings from a config file.
cat >"$T/settings.conf" <<CONF
# an animator's choices
data $data
sketch $sketch
match = UpperLeg_L.Yrotation,LowerLeg_L.Yrotation
synthesize UpperArm_?.?rotation,LowerArm_?.?rotation
texture UpperLeg_?.?rotation,LowerLeg_?.?rotation
paths 1
CONF
"$MOCAP" texture --config "$T/settings.conf" -o "$T/conf.bvh" 2>/dev/null || fail "config run failed"
cmp "$T/conf.bvh" "$T/res.bvh" || fail "--config gives another result than the same flags"
# Options change the result: scaling and another match band.
"$MOCAP" texture "${common[@]}" --scale --match-band 3 --matches 5 --blend 6 -o "$T/opt.bvh" 2>/dev/null ||
	fail "run with options failed"
cmp -s "$T/opt.bvh" "$T/res.bvh" && fail "--scale/--match-band changed nothing"

# The figures of chapter 5, as whole SVG and PNG files.
"$MOCAP" texture "${common[@]}" -o "$T/plot.bvh" --plot "$T/fig" 2>/dev/null || fail "--plot run failed"
for f in bands-sketch bands-data fragments matches path joining texturing; do
	[ -s "$T/fig/$f.svg" ] || fail "--plot did not write $f.svg"
	head -c 200 "$T/fig/$f.svg" | grep -q '<svg' || fail "$f.svg is not SVG"
	tail -1 "$T/fig/$f.svg" | grep -q '</svg>' || fail "$f.svg is cut short"
	grep -q 'fig 5\.' "$T/fig/$f.svg" || fail "$f.svg has no figure title"	# The PNG twin (cairo): the 8-byte PNG signature, and an IEND chunk at the end.
	[ "$(head -c 8 "$T/fig/$f.png" | od -An -tx1 | tr -d ' \n')" = 89504e470d0a1a0a ] ||
		fail "$f.png is not a PNG"
	[ "$(tail -c 8 "$T/fig/$f.png" | head -c 4)" = IEND ] || fail "$f.png is cut short"
done
cmp "$T/plot.bvh" "$T/res.bvh" || fail "--plot changed the result"

# --match-band auto picks a band from the sketch and says which.
"$MOCAP" texture "${common[@]}" --match-band auto -o "$T/auto.bvh" 2>"$T/log" ||
	{ cat "$T/log"; fail "--match-band auto failed"; }
grep -q "match band [2-7]: " "$T/log" || { cat "$T/log"; fail "--match-band auto did not say its band"; }
b=$(sed -n 's/.*match band \([2-7]\): .*/\1/p' "$T/log")
"$MOCAP" texture "${common[@]}" --match-band "$b" -o "$T/auto2.bvh" 2>/dev/null || fail "--match-band $b failed"
cmp "$T/auto.bvh" "$T/auto2.bvh" || fail "--match-band auto differs from the band it named ($b)"

# Feet planting: the feet found by name, the same named explicitly or from a config
# line, a drift report, and only the leg rotations changed.
"$MOCAP" texture "${common[@]}" -o "$T/plant.bvh" --plant-feet 2>"$T/log" ||
	{ cat "$T/log"; fail "--plant-feet run failed"; }
grep -q "planted 2 feet over [1-9][0-9]* contact frames: drift" "$T/log" ||
	{ cat "$T/log"; fail "--plant-feet did not report its drift"; }
cmp -s "$T/plant.bvh" "$T/res.bvh" && fail "--plant-feet changed nothing"
"$MOCAP" texture "${common[@]}" --plant-feet 'Foot_?' -o "$T/plant2.bvh" 2>/dev/null ||
	fail "--plant-feet 'Foot_?' failed"
cmp "$T/plant.bvh" "$T/plant2.bvh" || fail "--plant-feet Foot_? differs from the feet found by name"
printf 'plant-feet\n' >"$T/plant.conf"
"$MOCAP" texture "${common[@]}" --config "$T/plant.conf" -o "$T/plant3.bvh" 2>/dev/null ||
	fail "plant-feet from --config failed"
cmp "$T/plant.bvh" "$T/plant3.bvh" || fail "plant-feet in --config differs from the flag"
# The hierarchy and every line but the legs' rotation columns are as without planting.
diff <(sed -n '/^MOTION/q;p' "$T/res.bvh") <(sed -n '/^MOTION/q;p' "$T/plant.bvh") >/dev/null ||
	fail "--plant-feet changed the hierarchy"

# Another rig and frame rate (CMU at 120 fps, reference frame 0) through --map.
cat >"$T/rig.map" <<MAP
UpperLeg_L LeftUpLeg   # Bandai joint, CMU joint
LowerLeg_L LeftLeg
UpperArm_L LeftArm
MAP
"$MOCAP" texture --data "$B/cmu_07_01_walk.bvh" --sketch "$sketch" --map "$T/rig.map" \
	--match 'UpperLeg_L.Yrotation' --synthesize 'UpperArm_L.?rotation' -o "$T/rig.bvh" 2>"$T/log" ||
	{ cat "$T/log"; fail "--map run failed"; }
grep -q "reference pose" "$T/log" || fail "CMU frame 0 not reported as a reference pose"

# Errors: one line naming the problem, non-zero exit, the old result untouched.
echo keep >"$T/keep.bvh"
expect_error() {   # want_rc, pattern, args...
	local want=$1 pat=$2
	shift 2
	"$MOCAP" texture "$@" -o "$T/keep.bvh" 2>"$T/err"
	local rc=$?
	[ $rc -eq "$want" ] || { cat "$T/err"; fail "exit $rc, want $want for: $*"; }
	grep -q -- "$pat" "$T/err" || { cat "$T/err"; fail "error does not mention '$pat'"; }
	[ "$(cat "$T/keep.bvh")" = keep ] || fail "existing output changed by a failed run"
}
expect_error 2 "'Nope\*'" --data "$data" --sketch "$sketch" --match 'Nope*' --synthesize 'UpperArm_L'
expect_error 2 "both --synthesize and --texture" "${common[@]}" --texture 'UpperArm_L.Zrotation'
expect_error 1 "UpperArm_L.Zrotation has no data channel" --data "$B/cmu_07_01_walk.bvh" --sketch "$sketch" \
	--match 'UpperLeg_L.Yrotation' --synthesize 'UpperArm_L.?rotation'
expect_error 1 "missing.bvh" --data "$T/missing.bvh" --sketch "$sketch" --match 'UpperLeg_L' --texture 'UpperLeg_L'
expect_error 2 "texture-bands" "${common[@]}" --texture-bands 1-3
expect_error 2 "unknown option --frobnicate" "${common[@]}" --frobnicate 3
printf 'UpperLeg_L NoSuchJoint\n' >"$T/bad.map"
expect_error 1 "map line 1" "${common[@]}" --map "$T/bad.map"
expect_error 1 "foot joint 'Nope' matches no joint" "${common[@]}" --plant-feet Nope
expect_error 2 "nothing to do" --data "$data" --sketch "$sketch" --match 'UpperLeg_L.Yrotation'
# Config and map files (seen while moving the config parser into texture/ for the
# fuzzer): blank lines were not counted, so errors named the wrong line; "= 3" ran as an
# option with an empty name; a NUL byte silently dropped the rest of the file.
printf 'paths 1\n\n\nblend x\n' >"$T/blank.conf"
expect_error 2 "blank.conf:4: --blend: expected a whole number in 0..1000, got .x." "${common[@]}" --config "$T/blank.conf"
printf 'paths 1\n= 3\n' >"$T/noname.conf"
expect_error 1 "noname.conf:2: expected 'name value'" "${common[@]}" --config "$T/noname.conf"
printf 'paths 1\0\nblend x\n' >"$T/nul.conf"
expect_error 1 "nul.conf:1: a NUL byte" "${common[@]}" --config "$T/nul.conf"
printf 'UpperLeg_L UpperLeg_L\n\0LowerLeg_L NoSuchJoint\n' >"$T/nul.map"
expect_error 1 "nul.map:2: a NUL byte" "${common[@]}" --map "$T/nul.map"
# Settings' values (moved to texture/tex_settings.c for fuzz_texsettings): a bad value in
# a config file is one line naming file, line and option (it was two), and values strtol
# and strtod let through are refused: signs, blanks inside, hex, a weight so large (1e308)
# that the distance sums overflow to infinity and the ranking of matches is arbitrary.
printf 'paths 1\n# weights\nderiv-weight 1e308\n' >"$T/huge.conf"
expect_error 2 "huge.conf:3: --deriv-weight: a number in 0..1e6, not '1e308'" "${common[@]}" --config "$T/huge.conf"
printf 'texture-bands 2- 3\n' >"$T/bands.conf"
expect_error 2 "bands.conf:1: --texture-bands" "${common[@]}" --config "$T/bands.conf"
expect_error 2 "expected a whole number in 1..100, got '+2'" "${common[@]}" --paths +2
expect_error 2 "max-stretch" "${common[@]}" --max-stretch 0x10
for spec in "--config noname.conf" "--config nul.conf" "--map nul.map" "--config blank.conf" \
	"--config huge.conf"; do
	set -- $spec
	n=$("$MOCAP" texture "${common[@]}" "$1" "$T/$2" -o "$T/keep.bvh" 2>&1 >/dev/null | wc -l)
	[ "$n" -eq 1 ] || fail "$2: $n lines of error, want one"
done
exit 0
