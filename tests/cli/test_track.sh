#!/bin/bash
# SPDX-License-Identifier: MIT
# mocap track: help, a take tracked from the walk render fixture (BVH frames, per-frame log,
# 2D joints near the truth over the first frames), and errors that name the file, exit
# non-zero and leave an existing output untouched.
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
[ "$(cat "$t/keep.bvh")" = keep ] || fail "failed runs touched the output"
echo "PASS"
