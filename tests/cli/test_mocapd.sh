#!/bin/bash
# SPDX-License-Identifier: MIT
# mocapd end to end on the bundled replay clip, driven by mocapctl: a take directory with
# frames.y4m, track.jsonl and meta.json; SIGTERM mid-take saves the take; texturing a take
# that has a real BVH writes textured-<n>.bvh that parse; status and list answer.
set -u
. "$MOCAP_ROOT/daemon/testlib.sh"
clip=$MOCAP_ROOT/tests/fixtures/walk_cmu07_320x240.y4m.xz
[ -r "$clip" ] || { echo "SKIP: replay fixture $clip is not here"; exit 77; }
walk=$MOCAP_DATA/bvh/cmu_07_01_walk.bvh

"$MOCAPD" --help | grep -q -- '--takes' || fail "mocapd --help"
"$MOCAPCTL" --help | grep -q 'status' || fail "mocapctl --help"
"$MOCAPD" --no-such-key=1 2>/dev/null && fail "an unknown flag was accepted"
"$MOCAPCTL" --control "$TMPDIR/none" status 2>/dev/null && fail "mocapctl without a daemon succeeded"

daemon_start --source "file:$clip?realtime=1&loop=1"
grep -q 'source: file:.*(configured)' "$LOG" || fail "start-up does not say which source and why: $(cat "$LOG")"
st=$(ctl status) || fail "status: $st"
json_ok "${st#ok }" || fail "status is not one JSON line: $st"
echo "$st" | grep -q '"state":"idle"' || fail "not idle: $st"

ctl start take1 | grep -q '^ok started take1' || fail "start"
ctl start again | grep -q '^error busy' || fail "a second start while recording"
sleep 1.5
st=$(ctl status)
echo "$st" | grep -q '"state":"record".*"take":"take1"' || fail "status while recording: $st"
# Recording keeps every frame; tracking may drop (under sanitizers it runs at a third of
# the speed), and says so in "dropped".
rec=$(echo "$st" | sed 's/.*"take_recorded":\([0-9]*\).*/\1/')
trk=$(echo "$st" | sed 's/.*"take_frames":\([0-9]*\).*/\1/')
[ "$rec" -gt 30 ] || fail "only $rec frames recorded in 1.5 s at 30 fps: $st"
[ "$trk" -gt 5 ] || fail "only $trk frames tracked: $st"
ctl stop | grep -q '^ok stopped take1' || fail "stop"
ctl stop | grep -q '^error not recording' || fail "second stop"
wait_for "[ -d $TAKES/take1 ]" || fail "take1 was not published"
for f in frames.y4m track.jsonl meta.json; do
	[ -s "$TAKES/take1/$f" ] || fail "take1/$f missing"
done
ls -a "$TAKES" | grep -q partial && fail "a .partial directory is left"
json_ok "$(cat "$TAKES/take1/meta.json")" || fail "meta.json is not JSON"
grep -q '"status": "complete"' "$TAKES/take1/meta.json" || fail "meta status"
grep -q 'no body tracker' "$TAKES/take1/meta.json" || fail "meta does not say why there is no take.bvh"
[ -e "$TAKES/take1/take.bvh" ] && fail "a take.bvh appeared without a body tracker"
# Every track.jsonl line is JSON, sequences increase, and the frame count matches.
python3 - "$TAKES/take1" <<'EOF' || fail "track.jsonl/frames.y4m check"
import json, sys
d = sys.argv[1]
lines = [json.loads(l) for l in open(d + "/track.jsonl")]
assert "header" in lines[0] and lines[0]["header"]["width"] == 320, lines[0]
frames = lines[1:]
assert len(frames) > 5, len(frames)
seq = [f["seq"] for f in frames]
assert all(b > a or f.get("gap") for a, b, f in zip(seq, seq[1:], frames[1:])), seq
assert sum(1 for f in frames if "motion" in f) > len(frames) // 2
meta = json.load(open(d + "/meta.json"))
assert meta["frames"] == len(frames), (meta["frames"], len(frames))
data = open(d + "/frames.y4m", "rb").read()
n = data.count(b"FRAME Xts=")
assert data.startswith(b"YUV4MPEG2 W320 H240"), data[:40]
assert meta["frames_recorded"] == n and n > 20, (meta["frames_recorded"], n)
EOF
ctl list | grep -q '^ok take1$' || fail "list: $(ctl list)"
ctl start 'bad/name' | grep -q '^error bad take name' || fail "a bad name was accepted"
ctl start take1 | grep -q '^error take take1 exists' || fail "an existing name was accepted"
ctl calibrate | grep -q '^error' || fail "calibrate without a solver should say so"

# Texturing: a take with a real BVH (there is no body tracker to make one from video).
if [ -r "$walk" ]; then
	mkdir "$TAKES/walk" && cp "$walk" "$TAKES/walk/take.bvh"
	ctl texture walk | grep -q '^ok texturing walk' || fail "texture walk"
	ctl texture take1 | grep -q '^error take take1 has no take.bvh' || fail "texture without a BVH"
	ctl texture nope | grep -q '^error no take nope' || fail "texture of a missing take"
	wait_for "[ -e $TAKES/walk/textured-3.bvh ]" || fail "no textured results: $(cat "$LOG")"
	for n in 1 2 3; do
		"$MOCAP" bvh info "$TAKES/walk/textured-$n.bvh" >"$TMPDIR/info" || fail "textured-$n.bvh does not parse"
		grep -q 'frames: *121' "$TMPDIR/info" || fail "textured-$n.bvh: $(cat "$TMPDIR/info")"
	done
	cmp -s "$TAKES/walk/textured-1.bvh" "$TAKES/walk/textured-2.bvh" && fail "P results are identical"
	wait_for "grep -q '\"results\": 3' $TAKES/walk/meta.json" || fail "texture step not in meta.json"
	# Another sketch, named on the command line.
	"$MOCAP" sketch "$MOCAP_ROOT/data/default_sketch.keys" --duration 2 -o "$TMPDIR/short.bvh" 2>/dev/null
	rm -f "$TAKES"/walk/textured-*.bvh
	ctl texture walk "$TMPDIR/short.bvh" | grep -q '^ok' || fail "texture with a sketch"
	wait_for "[ -e $TAKES/walk/textured-1.bvh ]" || fail "no results with the named sketch"
	"$MOCAP" bvh info "$TAKES/walk/textured-1.bvh" | grep -q 'frames: *61' || fail "the named sketch was not used"
else
	echo "note: $walk missing, texture part skipped"
fi

# SIGTERM mid-take: the take is finished and saved before the daemon exits.
ctl start take2 | grep -q '^ok' || fail "start take2"
sleep 1
kill -TERM "$PID"
wait "$PID"; rc=$?
PID=
[ $rc -eq 0 ] || fail "mocapd exited $rc on SIGTERM"
[ -s "$TAKES/take2/track.jsonl" ] && [ -s "$TAKES/take2/frames.y4m" ] || fail "take2 not saved at SIGTERM"
grep -q '"status": "complete"' "$TAKES/take2/meta.json" || fail "take2 meta after SIGTERM"
[ -e "$CONTROL" ] && fail "the control socket was left behind"
echo "PASS"
