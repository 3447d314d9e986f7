#!/bin/bash
# SPDX-License-Identifier: MIT
# mocapd's body tracker started from the calibration pose: body_init only (no truth or
# camera file), calibrate's background stored; at the take's start the camera is fitted to
# the dancer's silhouette in body_init's first pose (body_fit_camera, as mocap track
# --calibrate does), and the track follows. Here the clip's walker (its truth file hidden:
# the clip is copied away from it) with body_init's first frame set to the truth's first
# pose; the live track's overlap with the silhouette shows the fit put the body on the
# dancer. Without a background the stage does not start and says why.
set -u
. "$MOCAP_ROOT/daemon/testlib.sh"
fx=$MOCAP_ROOT/tests/fixtures
[ -r "$fx/walk_cmu07_320x240.y4m.xz" ] || { echo "SKIP: replay fixture is not here"; exit 77; }
cp "$fx/walk_cmu07_320x240.y4m.xz" "$TMPDIR/walk.y4m.xz"   # no truth file beside it
mkdir -p "$TAKES"
python3 - "$fx/walk_cmu07_320x240.truth.json" "$MOCAP_ROOT/data/cmu_skeleton.bvh" "$TMPDIR/pose.bvh" <<'EOF'
import json, sys
t = json.load(open(sys.argv[1]))
head, _ = open(sys.argv[2]).read().split("MOTION")
open(sys.argv[3], "w").write(head + "MOTION\nFrames: 1\nFrame Time: 0.0333333\n" +
                             " ".join("%.6f" % v for v in t["frames"][0]["channels"]) + "\n")
EOF

# No background: nothing to see the calibration pose against.
daemon_start --source "file:$TMPDIR/walk.y4m.xz?realtime=1" --body-init="$TMPDIR/pose.bvh" --body-background=none
st=$(ctl status)
echo "$st" | grep -q '"tracking_stage":"kinematic-chain","body_note":"kinematic-chain: skeleton .*calibration pose' ||
	fail "status without truth/camera: $st"
ctl calibrate | grep -q 'calibration pose: at the start of each take' || fail "calibrate answer"
ctl start nobg | grep -q '^ok' || fail "start nobg"
sleep 1
ctl stop | grep -q '^ok' || fail "stop nobg"
wait_for "[ -d $TAKES/nobg ]" 300 || fail "nobg not published"
grep -q 'body tracking background: none: no camera configured and no background .*calibrate first' "$LOG" ||
	fail "the log does not say why there is no body track"
grep -q '"pose"' "$TAKES/nobg/track.jsonl" && fail "poses without a camera"
kill -TERM "$PID"; wait "$PID"; PID=
rm -rf "$TAKES/.calibration"

# calibrate's files for the clip's empty scene (flat grey 90, no noise).
mkdir -p "$TAKES/.calibration"
python3 - "$TAKES/.calibration" <<'EOF'
import sys
for name, v in (("background.pgm", 90), ("background-sd.pgm", 0)):
    open(sys.argv[1] + "/" + name, "wb").write(b"P5\n320 240\n255\n" + bytes([v]) * (320 * 240))
EOF
daemon_start --source "file:$TMPDIR/walk.y4m.xz?realtime=1" --body-init="$TMPDIR/pose.bvh" --preview-images=no
ctl start pose | grep -q '^ok' || fail "start pose"
sleep 2.4
ctl stop | grep -q '^ok' || fail "stop pose"
wait_for "[ -d $TAKES/pose ]" 600 || fail "pose not published"
kill -TERM "$PID"; wait "$PID"; PID=
python3 - "$TAKES/pose" "$TMPDIR/pose.bvh" <<'EOF' || fail "calibration-pose track"
import json, sys
d = sys.argv[1]
lines = [json.loads(l) for l in open(d + "/track.jsonl")]
assert lines[0]["header"]["background"].startswith("calibration"), lines[0]
poses = [l["pose"] for l in lines[1:] if "pose" in l]
assert len(poses) > 20, len(poses)
# The first pose is body_init's first frame (the calibration pose), as started.
pose0 = [float(x) for x in open(sys.argv[2]).read().split("MOTION")[1].strip().splitlines()[2].split()]
assert poses[0]["status"] == "start" and max(abs(a - b) for a, b in zip(poses[0]["ch"], pose0)) < 1e-3
# The fitted camera put the model on the dancer: the tracked frames overlap the silhouette.
# The fit assumes a dancer facing the camera and this walker is seen at 30 degrees, so the
# first frames are not exact; a camera fitted to nothing (or a wrong box) overlaps ~0.
ious = [p["iou"] for p in poses if "iou" in p]
assert len(ious) > 20, len(ious)
first = ious[:10]
print("IoU of the first 10 tracked frames: %s; mean over the take %.3f" % (
    " ".join("%.2f" % x for x in first), sum(ious) / len(ious)))
assert sum(first) / len(first) > 0.5 and sum(ious) / len(ious) > 0.5, ious
meta = json.load(open(d + "/meta.json"))
assert meta["background"]["calibration"] is True and meta["take_bvh"], meta
assert meta["steps"]["process"]["solve"].get("frames") == 30, meta["steps"]["process"]
EOF
"$MOCAP" bvh info "$TAKES/pose/take.bvh" >/dev/null || fail "take.bvh does not parse"
exit 0
