#!/bin/bash
# SPDX-License-Identifier: MIT
# mocapd's live body track against the bundled clip's truth: the same take tracked with
# body_background=none (the plain frame-to-frame track), flat:90 (the render's background)
# and calibration (calibrate's stored model, here a flat 90 written in its format). The
# mean 2D joint error over the take must be lower with a background; iou/lost/recovered
# appear in track.jsonl only with one; the held channels stay 0 and take.bvh still has
# every channel of the skeleton.
set -u
. "$MOCAP_ROOT/daemon/testlib.sh"
clip=$MOCAP_ROOT/tests/fixtures/walk_cmu07_320x240.y4m.xz
truth=$MOCAP_ROOT/tests/fixtures/walk_cmu07_320x240.truth.json
[ -r "$clip" ] && [ -r "$truth" ] || { echo "SKIP: replay fixture $clip is not here"; exit 77; }

"$MOCAPD" --body-background=flat:300 --config=/dev/null 2>/dev/null && fail "flat:300 was accepted"
"$MOCAPD" --body-background=grey --config=/dev/null 2>/dev/null && fail "a bad body_background was accepted"

# take BG NAME: one take of the whole clip (played once from its first frame, 2 s) with
# that background; the daemon is stopped afterwards.
take() {
	daemon_start --source "file:$clip?realtime=1" --body-background="$1" --preview-images=no
	ctl start "$2" | grep -q "^ok started $2" || fail "start $2"
	sleep 2.4
	st=$(ctl status)
	ctl stop | grep -q "^ok stopped $2" || fail "stop $2"
	wait_for "[ -e $TAKES/$2/take.bvh ]" 300 || fail "$2: no take.bvh: $(cat "$TAKES/$2/meta.json")"
	kill -TERM "$PID"
	wait "$PID"
	PID=
}

take none plain
echo "$st" | grep -q '"body_background":"none"' || fail "status background (none): $st"
take flat:90 flat
echo "$st" | grep -q '"body_background":"flat:90"' || fail "status background (flat): $st"
echo "$st" | grep -q '"take_lost":[0-9]*,"take_recovered":[0-9]*' || fail "status lost/recovered: $st"
grep -q 'body tracking background: flat:90' "$LOG" || fail "the log does not say which background"
# calibrate's files for a flat grey 90 without noise: what calibrate stores on that scene.
mkdir -p "$TAKES/.calibration"
python3 - "$TAKES/.calibration" <<'EOF'
import sys
for name, v in (("background.pgm", 90), ("background-sd.pgm", 0)):
    open(sys.argv[1] + "/" + name, "wb").write(b"P5\n320 240\n255\n" + bytes([v]) * (320 * 240))
EOF
take auto calib
echo "$st" | grep -q '"body_background":"calibration ' || fail "status background (calibration): $st"

python3 - "$TAKES" "$truth" "$MOCAP_ROOT/tests/lib" <<'EOF' || fail "live track against the truth"
import json, math, sys
takes = sys.argv[1]
sys.path.insert(0, sys.argv[3])
# The 2D joints of a pose are computed from the truth file's own hierarchy and camera
# (tests/lib/truth2d.py), so the check does not trust the daemon's own projection.
import truth2d
tr = truth2d.Truth(sys.argv[2])
truth = tr.data
def check(name, bg):
    r = truth2d.track_errors(tr, f"{takes}/{name}/track.jsonl")
    assert r["header"]["background"].startswith(bg), r["header"]
    poses = r["poses"]
    assert len(poses) > 20, (name, len(poses))
    for l in poses:
        p = l["pose"]
        # A tracked frame (not a start) has the silhouette's fields with a background only.
        tracked = p["status"] != "start"
        assert ("iou" in p) == (tracked and bg != "none") and ("lost" in p) == ("iou" in p), (name, p)
        if "iou" in p:
            assert 0 <= p["iou"] <= 1 and isinstance(p["lost"], bool) and isinstance(p["recovered"], bool)
    # The start pose is the truth's (to track.jsonl's 6 digits): its joints land on the
    # truth's uv, which checks the kinematics.
    assert r["start_errors"] and max(r["start_errors"]) < 0.01, (name, max(r["start_errors"]))
    # meta.json: the background and the live track's lost / recovered.
    meta = json.load(open(f"{takes}/{name}/meta.json"))
    assert meta["live_track"] == {"lost": r["lost"], "recovered": r["recovered"]}, (name, meta["live_track"])
    assert meta["background"]["used"] == r["header"]["background"], (name, meta["background"])
    assert meta["background"]["calibration"] == (bg == "calibration"), (name, meta["background"])
    print(f"{name}: {truth2d.summary(r)}")
    return truth2d.mean(r), poses
plain, pp = check("plain", "none")
flat, fp = check("flat", "flat:90")
calib, cp = check("calib", "calibration")
# mocap track on this clip: 13.5 px mean over 60 frames plain, 5.5 with the background
# (docs/tracker.md). The daemon's take starts where the clip is and drops frames when the
# machine is loaded, so only the order is asserted, with a margin: a background that did
# nothing (or made it worse) fails.
assert flat < 0.8 * plain, (flat, plain)
assert calib < 0.8 * plain, (calib, plain)
# Held channels (LHipJoint, RHipJoint, LeftShoulder, RightShoulder on CMU 07): 0 in every
# pose, all 96 channels written.
names = [j["name"] for j in truth["joints"]]
chans = []
for j in truth["joints"]:
    chans += [(j["name"], c) for c in j["channels"]]
held = [k for k, (n, c) in enumerate(chans) if n in ("LHipJoint", "RHipJoint", "LeftShoulder", "RightShoulder")]
assert len(held) == 12, held
for poses in (pp, fp, cp):
    assert all(len(p["pose"]["ch"]) == len(chans) for p in poses)
    assert all(p["pose"]["ch"][k] == 0 for p in poses for k in held)
EOF
for n in plain flat calib; do
	"$MOCAP" bvh info "$TAKES/$n/take.bvh" | grep -q "channels:  96" || fail "$n/take.bvh channels"
done
exit 0
