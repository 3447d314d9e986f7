#!/bin/bash
# SPDX-License-Identifier: MIT
# mocapd on the emulated UVC camera: "auto" picks the camera and says why; unplugged and
# replugged mid-take, the take records a gap and goes on; unplugged for good, the daemon
# stays up, says the camera is lost, and the take still stops and saves cleanly. The first
# part streams the rendered walk with the body tracker started from its truth file, so the
# take with the gap also has a take.bvh (the last pose held across the gap) and textured
# results that parse.
set -u
. "$MOCAP_ROOT/daemon/testlib.sh"
clip=$MOCAP_DATA/video/treadmill_teenage-hooligan_320x240_420_first12.y4m
emu=$MOCAP_ROOT/$BUILD/tests/emu/libv4l2emu.so
[ -r "$clip" ] || { echo "SKIP: $clip is not here"; exit 77; }
[ -r "$emu" ] || { echo "SKIP: emulator $emu not built"; exit 77; }
export V4L2EMU_FILE=$clip
# The emulator is not sanitized and is loaded before the ASan runtime.
export ASAN_OPTIONS=${ASAN_OPTIONS:+$ASAN_OPTIONS:}verify_asan_link_order=0

walk=$MOCAP_ROOT/tests/fixtures/walk_cmu07_320x240
xz -dc "$walk.y4m.xz" >"$TMPDIR/walk.y4m" || fail "cannot unpack $walk.y4m.xz"

# ---- unplug at tick 45 (1.5 s), back 1 s later.
V4L2EMU_FILE=$TMPDIR/walk.y4m V4L2EMU_UNPLUG_AT=45 V4L2EMU_REPLUG_MS=1000 LD_PRELOAD=$emu \
	daemon_start --source auto --body-init "$MOCAP_ROOT/data/cmu_skeleton.bvh" --body-truth "$walk.truth.json"
grep -q 'source: v4l2:/dev/video0 (the first camera found)' "$LOG" || fail "auto did not pick the camera: $(cat "$LOG")"
ctl start plug | grep -q '^ok' || fail "start"
wait_for "ctl status | grep -q '\"camera_lost\":true'" 60 || fail "the unplug was not noticed: $(ctl status)"
kill -0 "$PID" || fail "mocapd exited on unplug"
wait_for "ctl status | grep -q '\"camera_lost\":false'" 60 || fail "the camera did not come back: $(ctl status)"
sleep 0.7
ctl stop | grep -q '^ok stopped plug' || fail "stop"
wait_for "[ -d $TAKES/plug ]" || fail "take not published"
python3 - "$TAKES/plug" <<'EOF' || fail "take with a gap"
import json, sys
d = sys.argv[1]
meta = json.load(open(d + "/meta.json"))
assert meta["status"] == "complete" and meta["gaps"] >= 1, meta
track = [json.loads(l) for l in open(d + "/track.jsonl")][1:]
gi = [i for i, f in enumerate(track) if f.get("gap")]
# Tracking may drop frames (under sanitizers it runs at a few fps), never the gap mark.
assert gi and 0 < gi[0] < len(track) - 1, ("frames before/after the gap", gi, len(track))
i = gi[0]
# About a second of wall time is missing across the gap, not between other frames.
dt = (track[i]["ts_ns"] - track[i - 1]["ts_ns"]) / 1e9
assert dt > 0.5, dt
data = open(d + "/frames.y4m", "rb").read()
assert data.count(b"FRAME Xts=") == meta["frames_recorded"] > 30, meta
# The body tracker ran and restarted from the configured pose after the gap.
poses = [f for f in track if "pose" in f]
assert len(poses) > 10 and poses[0]["pose"]["status"] == "start", len(poses)
after = [f for f in track[i:] if "pose" in f]
assert after and after[0]["pose"]["status"] == "start", after[:1]
assert meta["take_bvh"], meta["steps"]
EOF
same_frames "$TAKES/plug" || fail "plug: track.jsonl against frames.y4m"
wait_for "[ -e $TAKES/plug/textured-3.bvh ]" 300 || fail "the take with a gap was not textured"
for f in take.bvh textured-1.bvh textured-3.bvh; do
	"$MOCAP" bvh info "$TAKES/plug/$f" >/dev/null || fail "plug/$f does not parse"
done
n=$("$MOCAP" bvh info "$TAKES/plug/take.bvh" | sed -n 's/.*frames: *\([0-9]*\).*/\1/p')
# About a second of the gap is held in take.bvh, so it is longer than the poses alone.
[ "$n" -ge 60 ] || fail "take.bvh has $n frames over a take of 2.5 s or more"
grep -q 'camera lost' "$LOG" && grep -q 'camera back' "$LOG" || fail "unplug/replug not logged"
kill -TERM "$PID"; wait "$PID" || fail "exit status"
PID=

# ---- unplugged for good mid-take.
rm -f "$LOG"
V4L2EMU_UNPLUG_AT=30 LD_PRELOAD=$emu daemon_start --source v4l2:/dev/video0
ctl start gone | grep -q '^ok' || fail "start gone"
wait_for "ctl status | grep -q '\"camera_lost\":true'" 60 || fail "the unplug was not noticed"
sleep 1
kill -0 "$PID" || fail "mocapd exited with the camera gone"
st=$(ctl status) || fail "status with the camera gone"
echo "$st" | grep -q '"state":"record"' || fail "the take ended by itself: $st"
ctl stop | grep -q '^ok stopped gone' || fail "stop gone"
wait_for "[ -d $TAKES/gone ]" || fail "gone not published"
grep -q '"status": "complete"' "$TAKES/gone/meta.json" || fail "gone meta"
n=$(sed -n 's/.*"frames_recorded": \([0-9]*\).*/\1/p' "$TAKES/gone/meta.json")
[ "$n" -ge 10 ] || fail "only $n frames recorded before the unplug"
[ "$(grep -c '"t":' "$TAKES/gone/track.jsonl")" -ge 1 ] || fail "nothing tracked before the unplug"
# Stopped while no frame comes: the capture thread still closes the take's frames.
same_frames "$TAKES/gone" || fail "gone: track.jsonl against frames.y4m"
kill -TERM "$PID"; wait "$PID" || fail "exit status with the camera gone"
PID=
echo PASS
