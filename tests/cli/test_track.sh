#!/bin/bash
# SPDX-License-Identifier: MIT
# mocap track: help, a take tracked from the walk render fixture (BVH frames, per-frame log,
# 2D joints near the truth over the first frames), the same with the silhouette of a known
# background and an overlay video, the kiosk start (--calibrate) on a rendered clip with
# empty-scene frames, and errors that name the file, exit non-zero and leave an existing
# output untouched.
set -u
fail() { echo "FAIL: $*"; exit 1; }
fx=$MOCAP_ROOT/tests/fixtures
walk=$MOCAP_DATA/bvh/cmu_07_01_walk.bvh
[ -f "$walk" ] || { echo "SKIP: $walk missing"; exit 77; }
command -v xz >/dev/null || { echo "SKIP: no xz"; exit 77; }
t=$TMPDIR
xz -dc "$fx/walk_cmu07_320x240.y4m.xz" > "$t/walk.y4m" || fail "xz"
truth=$fx/walk_cmu07_320x240.truth.json

"$MOCAP" track --help | grep -q "mocap track F.y4m" || fail "track --help"
"$MOCAP" --help | grep -q "track" || fail "mocap --help lists track"

"$MOCAP" track "$t/walk.y4m" --init "$walk" --truth "$truth" -o "$t/take.bvh" --log "$t/log.jsonl" -q \
	|| fail "track the walk"
"$MOCAP" bvh info "$t/take.bvh" | grep -q "frames:    60" || fail "take frames: $("$MOCAP" bvh info "$t/take.bvh")"
"$MOCAP" bvh info "$t/take.bvh" | grep -q "channels:  96" || fail "take channels"
[ "$(wc -l < "$t/log.jsonl")" = 60 ] || fail "log lines: $(wc -l < "$t/log.jsonl")"
if command -v python3 >/dev/null; then
	# Frame-to-frame tracking drifts (docs/tracker.md): over the first 5 frames the visible
	# joints are measured 1-3 px from the truth; 6 px fails a tracker that loses the body
	# (a walker moves about 3 px per frame at this size, a lost track tens).
	python3 - "$t/log.jsonl" "$truth" <<'PY' || fail "2D joints far from the truth"
import json, math, sys
log = [json.loads(l) for l in open(sys.argv[1])]
truth = json.load(open(sys.argv[2]))
errs = []
for d, tf in zip(log[1:6], truth["frames"][1:6]):
    assert d["frame"] == tf["index"], (d["frame"], tf["index"])
    for uv, tuv, vis in zip(d["uv"], tf["uv"], tf["visible"]):
        if vis:
            errs.append(math.dist(uv, tuv))
mean = sum(errs) / len(errs)
print(f"mean 2D joint error over frames 1-5: {mean:.2f} px")
sys.exit(0 if mean < 6 else 1)
PY
fi

# Drift control: the same clip with the silhouette of a known flat background (the render's 90).
"$MOCAP" track "$t/walk.y4m" --init "$walk" --truth "$truth" -o "$t/take2.bvh" --log "$t/log2.jsonl" -q \
	--background flat:90 --overlay "$t/overlay.y4m" || fail "track the walk with a background"
# The overlay: a mono Y4M of the 60 tracked frames.
[ "$(head -c 9 "$t/overlay.y4m")" = YUV4MPEG2 ] || fail "overlay header"
hdr=$(head -n1 "$t/overlay.y4m" | wc -c)
[ "$(stat -c %s "$t/overlay.y4m")" = $((hdr + 60 * (6 + 320 * 240))) ] || fail "overlay size $(stat -c %s "$t/overlay.y4m")"
if command -v python3 >/dev/null; then
	# Measured 1.1 px over frames 1-10 with the silhouette (without it 2.4 px), IoU of the
	# model with the foreground 0.85-0.9; a model that left the body has IoU under 0.5.
	python3 - "$t/log2.jsonl" "$truth" <<'PY' || fail "silhouette run: 2D joints or IoU"
import json, math, sys
log = [json.loads(l) for l in open(sys.argv[1])]
truth = json.load(open(sys.argv[2]))
errs = []
for d, tf in zip(log[1:11], truth["frames"][1:11]):
    for uv, tuv, vis in zip(d["uv"], tf["uv"], tf["visible"]):
        if vis:
            errs.append(math.dist(uv, tuv))
mean = sum(errs) / len(errs)
iou = min(d["iou"] for d in log[1:11])
print(f"with the silhouette: mean 2D joint error over frames 1-10 {mean:.2f} px, lowest IoU {iou:.2f}")
assert all(len(d["segment_quality"]) == len(d["uv"]) for d in log[1:])
sys.exit(0 if mean < 3 and iou > 0.7 else 1)
PY
fi

# The drift options that are off by default, together on the same clip: a bank of 8
# appearance references (--reference 3 --reference-bank 8) and the per-limb search of the
# silhouette (--limb-search). Measured: 3.0 px over all 60 frames, lowest IoU 0.86, 12 limb
# flags over 11 frames (none re-detected); the plain silhouette run gives about 3-4 px over
# the 60 (docs/tracker.md, fixture case 1). Checked: under 5 px and IoU over 0.7 (a lost
# model is far over both), and the log's limb counts are consistent.
"$MOCAP" track "$t/walk.y4m" --init "$walk" --truth "$truth" -o "$t/take3.bvh" --log "$t/log3.jsonl" -q \
	--background flat:90 --reference 3 --reference-bank 8 --limb-search || fail "track with a bank and the limb search"
if command -v python3 >/dev/null; then
	python3 - "$t/log3.jsonl" "$truth" <<'PY' || fail "bank + limb search run"
import json, math, sys
log = [json.loads(l) for l in open(sys.argv[1])]
truth = json.load(open(sys.argv[2]))
errs = []
for d, tf in zip(log[1:], truth["frames"][1:]):
    for uv, tuv, vis in zip(d["uv"], tf["uv"], tf["visible"]):
        if vis:
            errs.append(math.dist(uv, tuv))
mean = sum(errs) / len(errs)
iou = min(d["iou"] for d in log[1:])
print(f"bank + limb search: mean 2D joint error {mean:.2f} px over {len(log) - 1} frames, lowest IoU {iou:.2f}")
assert len(log) == 60 and mean < 5 and iou > 0.7, (len(log), mean, iou)
assert all(d.get("limbs_redetected", 0) <= d.get("limbs_lost", 0) for d in log)
PY
fi
"$MOCAP" track "$t/walk.y4m" --init "$walk" --truth "$truth" -o "$t/keep.bvh" --reference-bank 8 2> "$t/err"
[ $? = 2 ] && grep -q -- "--reference W" "$t/err" || fail "--reference-bank without --reference: $(cat "$t/err")"
"$MOCAP" track "$t/walk.y4m" --init "$walk" --truth "$truth" -o "$t/keep.bvh" --limb-search 2> "$t/err"
[ $? = 2 ] && grep -q -- "--background" "$t/err" || fail "--limb-search without a background: $(cat "$t/err")"

# Real video without empty frames: the background estimated from the take itself
# (--background take) makes the silhouette, the bank and the limb search usable. The first 12
# frames of the treadmill clip, from a hand-given box: measured IoU of the model with the
# foreground 0.46-0.64 over frames 1-11 (checked: every frame has one, the lowest over 0.3: a
# mask that kept the man in the background, or a model off his body, is under it).
clip12=$MOCAP_DATA/video/treadmill_teenage-hooligan_320x240_gray_first12.y4m
skel131=$MOCAP_DATA/bvh/cmu_131_01_mj_start-walk-stop.bvh
if [ -f "$clip12" ] && [ -f "$skel131" ]; then
	"$MOCAP" track "$clip12" --init "$skel131" --init-box 107,10,232,239 -o "$t/tm.bvh" --log "$t/tm.jsonl" \
		--background take --save-background "$t/tmbg.y4m" --reference 3 --reference-bank 8 --limb-search \
		2> "$t/tm.err" || fail "track the treadmill excerpt with --background take: $(cat "$t/tm.err")"
	grep -q "background from 12 of the take's 12 frames" "$t/tm.err" || fail "take background line: $(cat "$t/tm.err")"
	hdr=$(head -n1 "$t/tmbg.y4m" | wc -c)
	[ "$(stat -c %s "$t/tmbg.y4m")" = $((hdr + 3 * (6 + 320 * 240))) ] || fail "saved background size"
	if command -v python3 >/dev/null; then
		python3 - "$t/tm.jsonl" <<'PY' || fail "take background: IoU"
import json, sys
log = [json.loads(l) for l in open(sys.argv[1])]
iou = min(d["iou"] for d in log[1:])
print(f"take background: lowest IoU {iou:.2f} over {len(log) - 1} frames")
assert len(log) == 12 and iou > 0.3, (len(log), iou)
PY
	fi
	for bad in take:3 take:8:foo take:8:run-nofill-nofill take: takes; do
		out=$("$MOCAP" track "$clip12" --init "$skel131" --init-box 107,10,232,239 -o "$t/keep.bvh" \
			--background "$bad" 2>&1)
		rc=$?
		[ $rc != 0 ] && [ "$(echo "$out" | wc -l)" = 1 ] && echo "$out" | grep -q -- "$bad" \
			|| fail "--background $bad: rc $rc, $out"
	done
	"$MOCAP" track "$clip12" --init "$skel131" --init-box 107,10,232,239 -o "$t/keep.bvh" --save-background \
		"$t/x.y4m" 2> "$t/err"
	[ $? = 2 ] && grep -q -- "--background take" "$t/err" || fail "--save-background without take: $(cat "$t/err")"
	head -c $(( $(head -n1 "$clip12" | wc -c) + 6 + 320 * 240 )) "$clip12" > "$t/one.y4m"
	out=$("$MOCAP" track "$t/one.y4m" --init "$skel131" --init-box 107,10,232,239 -o "$t/keep.bvh" \
		--background take 2>&1) && fail "take background from one frame accepted"
	echo "$out" | grep -q "at least 2 frames" || fail "one-frame take background message: $out"
else
	echo "no $clip12 or $skel131: --background take not run"
fi

# Kiosk start: 4 frames of the empty scene (rendered with every bone hidden but a speck),
# then the planar hopper; the camera is fitted from the silhouette alone.
hop=$fx/planar_hop.bvh
cam="--eye -38.64,43.44,286.3 --look-at -38.64,43.44,0 --scale 2.3 --size 320x240 --seed 3"
cam="$cam --background texture:90:0.3 --noise 1.5"
printf 'TailTip 0.001\n* 0\n' > "$t/empty.shape"
"$MOCAP" render "$hop" --shape "$t/empty.shape" --frames 0:4 $cam -q -o "$t/empty4.y4m" || fail "render the empty scene"
"$MOCAP" render "$hop" --shape "$fx/planar_hop.shape" --texture noise:0.6 --frames 0:6 $cam -q \
	-o "$t/hop6.y4m" --truth "$t/hop6.json" || fail "render the hop"
{ cat "$t/empty4.y4m"; tail -c +$(( $(head -n1 "$t/hop6.y4m" | wc -c) + 1 )) "$t/hop6.y4m"; } > "$t/calib.y4m"
"$MOCAP" track "$t/calib.y4m" --calibrate 4 --init "$hop" --shape "$fx/planar_hop.shape" \
	--hold Pelvis.Zposition,Pelvis.Xrotation,Pelvis.Yrotation -o "$t/calib.bvh" --log "$t/calib.jsonl" -q \
	|| fail "track with --calibrate"
"$MOCAP" bvh info "$t/calib.bvh" | grep -q "frames:    6" || fail "calibrated take frames"
if command -v python3 >/dev/null; then
	# Measured: scale 2.309 px/unit against 2.3 (the silhouette box is whole pixels), joints
	# 0.25 px from the truth at the calibration frame. A camera fitted by width, or off by a
	# pixel row at each end, fails.
	python3 - "$t/calib.jsonl" "$t/hop6.json" <<'PY' || fail "calibration"
import json, math, sys
log = [json.loads(l) for l in open(sys.argv[1])]
truth = json.load(open(sys.argv[2]))
d, tf = log[0], truth["frames"][0]
assert d["frame"] == 4, d["frame"]
errs = [math.dist(uv, tuv) for uv, tuv, vis in zip(d["uv"], tf["uv"], tf["visible"]) if vis]
mean = sum(errs) / len(errs)
scale = truth["camera"]["scale_px"]
print(f"calibration: scale {d['scale']:.4f} (truth {scale:.4f}), joints {mean:.2f} px from the truth")
sys.exit(0 if abs(d["scale"] / scale - 1) < 0.01 and mean < 1 else 1)
PY
fi

echo keep > "$t/keep.bvh"
: > "$t/empty.y4m"
out=$("$MOCAP" track "$t/empty.y4m" --init "$walk" --truth "$truth" -o "$t/keep.bvh" 2>&1) && fail "empty file accepted"
echo "$out" | grep -q "empty.y4m" || fail "empty file message: $out"
[ "$(cat "$t/keep.bvh")" = keep ] || fail "failed run touched the output"
printf 'YUV4MPEG2 W160 H120 F30:1 Ip A1:1 Cmono\nFRAME\n' > "$t/small.y4m"
head -c 19200 /dev/zero >> "$t/small.y4m"
out=$("$MOCAP" track "$t/small.y4m" --init "$walk" --truth "$truth" -o "$t/keep.bvh" 2>&1) && fail "wrong size accepted"
echo "$out" | grep -q "160x120" || fail "wrong size message: $out"
out=$("$MOCAP" track "$t/walk.y4m" --init "$fx/planar_hop.bvh" --truth "$truth" -o "$t/keep.bvh" 2>&1) && fail "channel mismatch accepted"
echo "$out" | grep -q "channels" || fail "channel mismatch message: $out"
"$MOCAP" track "$t/walk.y4m" -o "$t/keep.bvh" 2>/dev/null; [ $? = 2 ] || fail "no --init: usage error"
"$MOCAP" track "$t/walk.y4m" --init "$walk" -o "$t/keep.bvh" 2>/dev/null; [ $? = 2 ] || fail "no camera: usage error"
"$MOCAP" track "$t/walk.y4m" --init "$walk" --truth "$t/nope.json" -o "$t/keep.bvh" 2>&1 | grep -q "nope.json" \
	|| fail "missing truth file not named"
out=$("$MOCAP" track "$t/empty4.y4m" --calibrate 4 --init "$hop" -o "$t/keep.bvh" 2>&1) && fail "all-calibration clip accepted"
echo "$out" | grep -q "all of them calibration" || fail "all-calibration message: $out"
out=$("$MOCAP" track "$t/empty4.y4m" --calibrate 2 --init "$hop" -o "$t/keep.bvh" 2>&1) && fail "empty dancer accepted"
echo "$out" | grep -q "no dancer" || fail "no dancer message: $out"
"$MOCAP" track "$t/walk.y4m" --calibrate 4 --truth "$truth" --init "$walk" -o "$t/keep.bvh" 2>/dev/null
[ $? = 2 ] || fail "--calibrate with --truth: usage error"
"$MOCAP" track "$t/walk.y4m" --init-box 1,2,3 --init "$walk" -o "$t/keep.bvh" 2>/dev/null
[ $? = 2 ] || fail "bad --init-box: usage error"
"$MOCAP" track "$t/walk.y4m" --init "$walk" --truth "$truth" --twist-anchor -1 -o "$t/keep.bvh" 2>/dev/null
[ $? = 2 ] || fail "negative --twist-anchor: usage error"
out=$("$MOCAP" track "$t/walk.y4m" --init "$walk" --truth "$truth" --background "$t/nobg.y4m" -o "$t/keep.bvh" 2>&1) \
	&& fail "missing background accepted"
echo "$out" | grep -q "nobg.y4m" || fail "missing background not named: $out"
out=$("$MOCAP" track "$t/walk.y4m" --init "$walk" --truth "$truth" --background "$t/small.y4m" -o "$t/keep.bvh" 2>&1) \
	&& fail "background of the wrong size accepted"
echo "$out" | grep -q "160x120" || fail "wrong-size background message: $out"
out=$("$MOCAP" track "$t/walk.y4m" --init "$walk" --truth "$truth" --hold NoSuchJoint -o "$t/keep.bvh" 2>&1) \
	&& fail "bad --hold accepted"
echo "$out" | grep -q "NoSuchJoint" || fail "bad --hold message: $out"
[ "$(cat "$t/keep.bvh")" = keep ] || fail "failed runs touched the output"
echo "PASS"
