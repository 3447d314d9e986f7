#!/bin/bash
# SPDX-License-Identifier: MIT
# mocap bvh info|convert|fk: help, outputs, conversions that keep the motion, and errors
# that name the file and line, exit non-zero and leave an existing output untouched.
set -u
fail() { echo "FAIL: $*"; exit 1; }
bvh=$MOCAP_DATA/bvh
walk=$bvh/cmu_07_01_walk.bvh
[ -f "$walk" ] || { echo "SKIP: $walk missing"; exit 77; }
t=$TMPDIR

"$MOCAP" bvh --help | grep -q "mocap bvh convert" || fail "bvh --help"
"$MOCAP" bvh info --help >/dev/null || fail "bvh info --help"
"$MOCAP" --help | grep -q "bvh" || fail "mocap --help lists bvh"

out=$("$MOCAP" bvh info "$bvh/cmu_131_01_mj_start-walk-stop.bvh") || fail "info exit"
echo "$out" | grep -q "joints:    31 (1 root: Hips), 7 End Sites" || fail "info joints: $out"
echo "$out" | grep -q "rotation:  ZXY x12, ZYX x19" || fail "info orders: $out"
echo "$out" | grep -q "frames:    994" || fail "info frames"
echo "$out" | grep -q "fps:       120 " || fail "info fps"

# convert to another order and back to the file's frame rate keeps every joint's path:
# FK of the converted file equals FK of the original within 1e-4 of the skeleton size.
"$MOCAP" bvh convert "$walk" "$t/xyz.bvh" --order XYZ || fail "convert --order"
"$MOCAP" bvh info "$t/xyz.bvh" | grep -q "rotation:  XYZ x31" || fail "converted order"
"$MOCAP" bvh fk "$walk" --json "$t/a.json" --every 7 || fail "fk a"
"$MOCAP" bvh fk "$t/xyz.bvh" --json "$t/b.json" --every 7 || fail "fk b"
"$MOCAP" bvh convert "$walk" "$t/30.bvh" --fps 30 || fail "convert --fps"
"$MOCAP" bvh info "$t/30.bvh" | grep -q "frames:    80" || fail "30 fps frame count: $("$MOCAP" bvh info "$t/30.bvh" | grep frames)"
"$MOCAP" bvh fk "$walk" --json "$t/c.json" --every 4 || fail "fk c"
"$MOCAP" bvh fk "$t/30.bvh" --json "$t/d.json" || fail "fk d"
if command -v python3 >/dev/null; then
	python3 - "$t" <<'PY' || fail "FK of converted files differs"
import json, sys, math
t = sys.argv[1]
def load(n): return json.load(open(f"{t}/{n}.json"))
def maxdiff(a, b):
    assert [j["name"] for j in a["joints"]] == [j["name"] for j in b["joints"]]
    assert len(a["frames"]) == len(b["frames"]), (len(a["frames"]), len(b["frames"]))
    return max(math.dist(p, q) for fa, fb in zip(a["frames"], b["frames"]) for p, q in zip(fa, fb))
a, b, c, d = load("a"), load("b"), load("c"), load("d")
size = 36.0  # about the CMU skeleton's rest-pose diagonal in file units
e1, e2 = maxdiff(a, b), maxdiff(c, d)
print(f"reorder max error {e1:.3g}, resample-to-every-4th max error {e2:.3g}")
# 6-decimal angles move a joint by at most ~1e-5 units at this size
sys.exit(0 if e1 < 1e-4 * size and e2 < 1e-4 * size else 1)
PY
fi

# fk JSON shape: one position per joint, frames as asked
"$MOCAP" bvh fk "$walk" --frames 10:20 --every 5 >"$t/e.json" || fail "fk stdout"
grep -q '"frame_indices": \[10, 15\]' "$t/e.json" || fail "frame range: $(grep frame_indices "$t/e.json")"

# errors: one line naming file and line, non-zero, old output kept
printf 'HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\n}\nMOTION\nFrames: 2\nFrame Time: 0.1\n1\n2 3\n' >"$t/bad.bvh"
echo keep >"$t/out.bvh"
err=$("$MOCAP" bvh convert "$t/bad.bvh" "$t/out.bvh" 2>&1); rc=$?
[ $rc -eq 1 ] || fail "bad input exit $rc"
[ "$(echo "$err" | wc -l)" -eq 1 ] || fail "more than one error line: $err"
echo "$err" | grep -q "bad.bvh:11: frame 1 has 2 values, expected 1" || fail "error text: $err"
[ "$(cat "$t/out.bvh")" = keep ] || fail "existing output was touched"
ls -a "$t" | grep -q '\.tmp\.' && fail "temporary file left behind"
"$MOCAP" bvh info "$t/none.bvh" 2>/dev/null; [ $? -eq 1 ] || fail "missing file exit"
"$MOCAP" bvh convert "$walk" "$t/x.bvh" --order QRS 2>/dev/null; [ $? -eq 2 ] || fail "bad --order exit"
"$MOCAP" bvh frobnicate "$walk" 2>/dev/null; [ $? -eq 2 ] || fail "unknown subcommand exit"
"$MOCAP" bvh convert "$walk" "$t/no/dir/x.bvh" 2>/dev/null; [ $? -eq 1 ] || fail "unwritable output exit"
echo "ok"
