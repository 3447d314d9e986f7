#!/bin/bash
# SPDX-License-Identifier: MIT
# mocap solve: help, the planar hop fixture solved from a prior skeleton 20 % off (the BVH
# skeleton and report written, the tail tip moved towards the truth), and errors that name the
# problem, exit non-zero and leave an existing output untouched.
set -u
fail() { echo "FAIL: $*"; exit 1; }
fx=$MOCAP_ROOT/tests/fixtures
command -v xz >/dev/null || { echo "SKIP: no xz"; exit 77; }
t=$TMPDIR
xz -dc "$fx/planar_hop_320x240.y4m.xz" > "$t/hop.y4m" || fail "xz"
cam=$fx/planar_hop_320x240.truth.json
# the prior: every OFFSET below the root alternately 20 % long and short
awk '/OFFSET/ { if (n++ > 0) { f = (s++ % 2) ? 0.8 : 1.2
	printf "%sOFFSET %g %g %g\n", substr($0, 1, index($0, "OFFSET") - 1), $2 * f, $3 * f, $4 * f; next } }
	{ print }' "$fx/planar_hop.bvh" > "$t/prior.bvh"

"$MOCAP" solve --help | grep -q "mocap solve F.y4m" || fail "solve --help"
"$MOCAP" --help | grep -q "solve" || fail "mocap --help lists solve"

# --joint-margin 0.1: the fixture's figure is small (320x240) and motion-blurred, and the
# default 0.3 leaves the tail tip too few pixels to follow
"$MOCAP" solve "$t/hop.y4m" --init-bvh "$t/prior.bvh" --init-frame 20 --frames 20:30 --camera "$cam" \
	--shape "$fx/planar_hop.shape" --joint-margin 0.1 -o "$t/skel.bvh" --report "$t/report.json" -q \
	|| fail "solve the hop"
"$MOCAP" bvh info "$t/skel.bvh" | grep -q "frames:    1" || fail "skeleton frames: $("$MOCAP" bvh info "$t/skel.bvh")"
# the writer's safe form gives every joint 3 rotation channels; the hierarchy is the prior's
"$MOCAP" bvh info "$t/skel.bvh" | grep -q "joints:    10 (1 root: Pelvis), 4 End Sites" || fail "skeleton joints"
grep -q '"format":"mocap-solve-report"' "$t/report.json" || fail "report format"
grep -q '"name":"TailTip","status":"solved"' "$t/report.json" || fail "tail tip not solved: $(cat "$t/report.json")"
if command -v python3 >/dev/null; then
	# Measured: the tail tip 2.2 px from the truth at frame 20 (prior 6.5 px); 3.5 px fails a
	# solve that did not move it or moved it the wrong way. Unsolved joints keep the prior's
	# place exactly.
	python3 - "$t/report.json" "$cam" <<'PY' || fail "solved joints far from the truth"
import json, math, sys
r = json.load(open(sys.argv[1]))
uv = json.load(open(sys.argv[2]))["frames"][20]["uv"]
solved = 0
for k, j in enumerate(r["joints"]):
    e, e0 = math.dist(j["uv"], uv[k]), math.dist(j["prior_uv"], uv[k])
    if j["status"] == "solved":
        solved += 1
    elif j["uv"] != j["prior_uv"]:
        sys.exit(f"{j['name']}: {j['status']} but moved")
    if j["name"] == "TailTip" and not e < 3.5:
        sys.exit(f"tail tip {e:.2f} px from the truth (prior {e0:.2f})")
if solved < 2:
    sys.exit(f"{solved} joints solved")
PY
fi

# errors: exit non-zero, say what is wrong, keep an existing output
echo keep > "$t/keep.bvh"
"$MOCAP" solve "$t/hop.y4m" --init-bvh "$t/prior.bvh" --camera "$cam" --frames 5:6 -o "$t/keep.bvh" 2> "$t/err" \
	&& fail "--frames 5:6 accepted"
grep -q -- "--frames 5:6" "$t/err" || fail "frames error: $(cat "$t/err")"
"$MOCAP" solve "$t/hop.y4m" --init-bvh "$t/missing.bvh" --camera "$cam" -o "$t/keep.bvh" 2> "$t/err" \
	&& fail "missing prior accepted"
grep -q "missing.bvh" "$t/err" || fail "missing prior error: $(cat "$t/err")"
"$MOCAP" solve "$t/hop.y4m" --init-bvh "$t/prior.bvh" --camera "$cam" --frames 85:95 -o "$t/keep.bvh" 2> "$t/err" \
	&& fail "frames past the end accepted"
grep -q "video ends" "$t/err" || fail "short video error: $(cat "$t/err")"
"$MOCAP" solve "$t/hop.y4m" --init-bvh "$t/prior.bvh" --camera "$cam" --calibrate 5 -o "$t/keep.bvh" 2> "$t/err" \
	&& fail "--calibrate accepted"
[ "$(cat "$t/keep.bvh")" = keep ] || fail "an existing output was touched"
echo "ok"
exit 0
