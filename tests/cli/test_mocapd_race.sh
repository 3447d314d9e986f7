#!/bin/bash
# SPDX-License-Identifier: MIT
# The live track and the recording agree on a take's frames, however `start` and `stop`
# fall between the threads: many quick start/stop cycles (mocapctl) against the replayed
# clip, at random phases of its frames, with the body stage busy on each frame (so the
# tracking thread is mid-frame when a command comes), then for every take: track.jsonl's
# frame lines and frames.y4m's frames are the same frames (timestamps, in order), every one
# with a pose, and meta.json's frames == frames_recorded == frames_captured. The rings are
# made large enough that nothing is dropped for speed; if a ring did drop, meta.json must
# say so (frames_captured above frames or frames_recorded), the tracked frames must still
# be recorded ones (same_frames, daemon/testlib.sh), and at least half the takes must be
# drop-free and identical. Before the capture thread tagged frames with their take, the
# tracking and writing threads each decided when they next looked, and takes here ended
# with one frame more in one file than in the other.
set -u
. "$MOCAP_ROOT/daemon/testlib.sh"
clip=$MOCAP_ROOT/tests/fixtures/walk_cmu07_320x240.y4m.xz
[ -r "$clip" ] || { echo "SKIP: replay fixture $clip is not here"; exit 77; }
CYCLES=${CYCLES:-24}

daemon_start --source "file:$clip?realtime=1&loop=1" --preview-images=no --solve-frames=0 \
	--body-background=flat:90 --ring-frames=64 --max-size=320x240
RANDOM=7   # the same phases every run; they still fall anywhere against the frames
for ((i = 1; i <= CYCLES; i++)); do
	ctl start "r$i" | grep -q "^ok started r$i" || fail "start r$i: $(ctl status)"
	# 0.05-0.65 s: a few frames to twenty, the stop at any phase of a frame (33 ms)
	sleep "0.$(printf '%02d' $((5 + RANDOM % 61)))"
	ans=$(ctl stop)
	echo "$ans" | grep -q "^ok stopped r$i" || fail "stop r$i: $ans"
done
wait_for "[ -d $TAKES/r$CYCLES ] && ! ls -a $TAKES | grep -q partial" 600 || fail "takes not all published"
# The last takes' texturing may still run; what is checked is written before publishing.

dirs=()
for ((i = 1; i <= CYCLES; i++)); do dirs+=("$TAKES/r$i"); done
same_frames "${dirs[@]}" >"$TMPDIR/same" || { cat "$TMPDIR/same"; fail "track.jsonl against frames.y4m"; }
cat "$TMPDIR/same"
# Every tracked frame of this clip has a pose (the truth starts the tracker), so the poses
# are the recorded frames too; every take is complete.
python3 - "${dirs[@]}" <<'EOF' || fail "poses or meta.json"
import json, sys
for d in sys.argv[1:]:
    meta = json.load(open(f"{d}/meta.json"))
    assert meta["status"] == "complete" and meta["error"] is None, (d, meta["status"], meta["error"])
    if meta["frames"]:
        lines = [json.loads(l) for l in open(f"{d}/track.jsonl")][1:]
        assert all("pose" in l for l in lines), (d, "a frame without a pose")
EOF
n=$(grep -c ', identical$' "$TMPDIR/same")
echo "$CYCLES takes, $n with identical frames and nothing dropped"
# With rings this deep nothing should be dropped; the check above is what matters, this
# one only makes sure it compared something.
[ "$n" -ge $((CYCLES / 2)) ] || fail "only $n of $CYCLES takes without drops"
kill -TERM "$PID"
wait "$PID"
PID=
exit 0
