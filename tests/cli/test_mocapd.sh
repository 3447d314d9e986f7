#!/bin/bash
# SPDX-License-Identifier: MIT
# mocapd end to end on the bundled replay clip, driven by mocapctl: a take directory with
# frames.y4m, track.jsonl (with the kinematic-chain stage's poses, started from the clip's
# truth file beside it) and meta.json; the process step's take.bvh and the textured
# results parse; SIGTERM mid-take saves the take; texturing a take that has a real BVH
# writes textured-<n>.bvh; without a configured start pose the status says why and no
# take.bvh is made up; status and list answer.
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
grep -q '"body_tracker": true' "$TAKES/take1/meta.json" || fail "meta: no body tracker"
echo "$st" | grep -q '"tracking_stage":"kinematic-chain"' || fail "the clip's truth did not start the body tracker: $st"
# The process step makes take.bvh, then the worker textures it without being asked.
wait_for "[ -e $TAKES/take1/textured-3.bvh ]" 300 || fail "take1 was not textured: $(cat "$TAKES/take1/meta.json")"
for f in take.bvh textured-1.bvh textured-2.bvh textured-3.bvh; do
	"$MOCAP" bvh info "$TAKES/take1/$f" >"$TMPDIR/info" || fail "take1/$f does not parse"
done
# Every track.jsonl line is JSON, sequences increase, and the frame count matches; the
# poses are on the take's skeleton, the first is the truth's pose of that clip frame, and
# take.bvh holds them at their timestamps' frames.
python3 - "$TAKES/take1" "$MOCAP_ROOT/tests/fixtures/walk_cmu07_320x240.truth.json" <<'EOF' || fail "track.jsonl/frames.y4m/take.bvh check"
import json, sys
d = sys.argv[1]
truth = json.load(open(sys.argv[2]))
lines = [json.loads(l) for l in open(d + "/track.jsonl")]
assert "header" in lines[0] and lines[0]["header"]["width"] == 320, lines[0]
frames = lines[1:]
assert len(frames) > 5, len(frames)
seq = [f["seq"] for f in frames]
assert all(b > a or f.get("gap") for a, b, f in zip(seq, seq[1:], frames[1:])), seq
poses = [f for f in frames if "pose" in f]
assert len(poses) > len(frames) // 2, (len(poses), len(frames))
def bvh(path):
    txt = open(path).read()
    head, motion = txt.split("MOTION")
    nch = sum(int(l.split()[1]) for l in head.splitlines() if l.strip().startswith("CHANNELS"))
    rows = [[float(x) for x in l.split()] for l in motion.strip().splitlines()[2:]]
    assert all(len(r) == nch for r in rows), nch
    return nch, rows
nch, rows = bvh(d + "/take.bvh")
assert all(len(p["pose"]["ch"]) == nch for p in poses), nch
meta = json.load(open(d + "/meta.json"))
# take.bvh comes from the re-track on the solved skeleton when the process step's solve
# found joints (on this walk it often does not: the planar solver, docs/daemon.md), else
# from the live track; its poses are checked against the file meta.json names.
src = meta["steps"]["process"]["from"]
assert src in ("track.jsonl", "retrack.jsonl"), meta["steps"]["process"]
assert (src == "retrack.jsonl") == (meta["steps"]["process"]["solve"].get("joints_solved", 0) > 0), meta["steps"]
bvh_poses = poses if src == "track.jsonl" else [json.loads(l) for l in open(d + "/retrack.jsonl")][1:]
# Each truth frame carries its channel values (render truth format).
tframes = truth["frames"]
first = poses[0]
assert first["pose"]["status"] == "start", first["pose"]
tch = tframes[first["seq"] % len(tframes)]["channels"]
# %.6g in track.jsonl: 6 significant digits of values under 1000 are within 5e-4.
assert max(abs(a - b) for a, b in zip(first["pose"]["ch"], tch)) < 1e-3, "start pose"
period = 1e9 / 30
t0, i = bvh_poses[0]["ts_ns"], -1
for p in bvh_poses:
    # take_bvh.c: its timestamp's frame, or after the last (the clip looped: ts from 0 again).
    i = max(i + 1, round((p["ts_ns"] - t0) / period))
    # take.bvh prints what it read back from %.6g: the same numbers to its own rounding.
    assert max(abs(a - b) for a, b in zip(rows[i], p["pose"]["ch"])) < 1e-3, i
assert len(rows) == i + 1, (len(rows), len(bvh_poses))
assert meta["live_track"]["lost"] == sum(p["pose"].get("lost", False) for p in poses), meta["live_track"]
assert meta["background"]["body_background"] == "auto", meta["background"]
assert meta["take_bvh"] and "take.bvh: %d frames" % len(rows) in meta["steps"]["process"]["result"], meta
assert meta["frames"] == len(frames), (meta["frames"], len(frames))
data = open(d + "/frames.y4m", "rb").read()
n = data.count(b"FRAME Xts=")
assert data.startswith(b"YUV4MPEG2 W320 H240"), data[:40]
assert meta["frames_recorded"] == n and n > 20, (meta["frames_recorded"], n)
EOF
# The live track and the recording hold the same frames (one decision per frame, taken by
# the capture thread): timestamps one for one, or the drops meta.json reports.
same_frames "$TAKES/take1" || fail "take1: track.jsonl against frames.y4m"
ctl list | grep -q '^ok take1$' || fail "list: $(ctl list)"
ctl start 'bad/name' | grep -q '^error bad take name' || fail "a bad name was accepted"
ctl start take1 | grep -q '^error take take1 exists' || fail "an existing name was accepted"
# Calibrate: a background model from 30 frames, said honestly to be all it does today.
ans=$(ctl calibrate)
echo "$ans" | grep -q '^ok calibrating: background model from 30 empty-scene frames.*calibration pose not taken' ||
	fail "calibrate: $ans"
ctl calibrate | grep -q '^error busy' || fail "a second calibrate while collecting"
wait_for "ctl status | grep -q '\"calibration\":{\"state\":\"done\"}'" || fail "calibration not done: $(ctl status)"
python3 - "$TAKES/.calibration" <<'EOF' || fail "background model"
import json, sys
d = sys.argv[1]
def pgm(path):
    data = open(path, "rb").read()
    magic, w, h, mx, px = data.split(maxsplit=4)
    assert magic == b"P5" and mx == b"255", data[:20]
    w, h = int(w), int(h)
    assert len(px) == w * h, (len(px), w, h)
    return w, h, px
w, h, mean = pgm(d + "/background.pgm")
_, _, sd = pgm(d + "/background-sd.pgm")
assert (w, h) == (320, 240)
# The clip's background is flat grey 90 without noise (its truth's render settings):
# a corner pixel's mean is 90 and its deviation 0; where the walker passes it is not.
for x, y in ((0, 0), (319, 0), (0, 239), (319, 239)):
    assert mean[y * w + x] == 90 and sd[y * w + x] == 0, (x, y, mean[y * w + x], sd[y * w + x])
assert max(sd) > 20, max(sd)
c = json.load(open(d + "/calibration.json"))
assert c["background"]["frames"] == 30 and c["background"]["used_by_tracker"] is True, c
assert "not taken" in c["pose"], c
EOF

# Texturing: a take with a real BVH (there is no body tracker to make one from video).
if [ -r "$walk" ]; then
	mkdir "$TAKES/walk" && cp "$walk" "$TAKES/walk/take.bvh"
	ctl texture walk | grep -q '^ok texturing walk' || fail "texture walk"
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
same_frames "$TAKES/take2" || fail "take2 (stopped by SIGTERM): track.jsonl against frames.y4m"
# Recorded after the calibration: the take has its background model and record.
cmp -s "$TAKES/take2/background.pgm" "$TAKES/.calibration/background.pgm" || fail "take2 has no background.pgm"
grep -q '"calibrate": {"background": {"frames": 30' "$TAKES/take2/meta.json" || fail "take2 meta calibrate step"
grep -q '"status": "complete"' "$TAKES/take2/meta.json" || fail "take2 meta after SIGTERM"
[ -e "$CONTROL" ] && fail "the control socket was left behind"

# Not configured: a clip without a truth file beside it and no body_init/body_camera. The
# body tracker does not start, the status says why, the global motion runs instead, and no
# take.bvh is made up.
cp "$clip" "$TMPDIR/notruth.y4m.xz"
rm -f "$LOG"
daemon_start --source "file:$TMPDIR/notruth.y4m.xz?realtime=1&loop=1"
st=$(ctl status)
echo "$st" | grep -q '"body_tracker":false,"tracking_stage":"global-motion","body_note":"kinematic-chain: not configured' ||
	fail "status without a start pose: $st"
grep -q 'tracking: kinematic-chain: not configured' "$LOG" || fail "start-up does not say why there is no body tracking"
ctl start nobody | grep -q '^ok' || fail "start nobody"
wait_for "[ \$(grep -c '\"motion\"' $TAKES/.nobody.partial/track.jsonl 2>/dev/null || echo 0) -ge 3 ]" ||
	fail "no global motion in track.jsonl"
ctl stop | grep -q '^ok' || fail "stop nobody"
wait_for "[ -d $TAKES/nobody ]" || fail "nobody was not published"
[ -e "$TAKES/nobody/take.bvh" ] && fail "a take.bvh appeared without a body tracker"
grep -q 'no body tracker ran' "$TAKES/nobody/meta.json" || fail "meta does not say why there is no take.bvh"
ctl texture nobody | grep -q '^error take nobody has no take.bvh' || fail "texture without a BVH"
# A bad start pose file: named in the note, not a crash.
kill -TERM "$PID"; wait "$PID"; PID=
daemon_start --source "file:$clip?realtime=1&loop=1" --body-truth "$TMPDIR/missing.json"
ctl status | grep -q '"body_note":"kinematic-chain: not started: .*missing.json' || fail "bad truth: $(ctl status)"
kill -TERM "$PID"; wait "$PID"; PID=

# W^X memory forbidden, as systemd's MemoryDenyWriteExecute=yes does (here by the kernel's
# own PR_SET_MDWE): the software renderer's JIT cannot run, so the preview images are
# skipped with the reason, and the take is otherwise whole.
mdwe_exec='import ctypes, os, sys
libc = ctypes.CDLL(None, use_errno=True)
if libc.prctl(65, 1, 0, 0, 0):   # PR_SET_MDWE, PR_MDWE_REFUSE_EXEC_GAIN
    sys.exit(77)
os.execv(sys.argv[1], sys.argv[1:])'
if python3 -c "$mdwe_exec" /bin/true; then
	python3 -c "$mdwe_exec" "$MOCAPD" --takes "$TAKES" --control "$CONTROL" --headless --config=/dev/null \
		--source "file:$clip?realtime=1&loop=1" >>"$LOG" 2>&1 &
	PID=$!
	wait_for "ctl status >/dev/null 2>&1" 100 || fail "mocapd under MDWE did not answer"
	ctl start wx | grep -q '^ok' || fail "start wx"
	# Two seconds of poses: texturing needs a take of more than a few bands.
	wait_for "[ \$(grep -c '\"pose\"' $TAKES/.wx.partial/track.jsonl 2>/dev/null || echo 0) -ge 60 ]" 300 ||
		fail "no poses under MDWE"
	ctl stop | grep -q '^ok' || fail "stop wx"
	# The texture record (written after the process step's own "preview" line) says it.
	wait_for "grep -q '\"preview\": {\"skipped' $TAKES/wx/meta.json 2>/dev/null" 300 ||
		fail "no preview record under MDWE"
	grep -q '"preview": {"skipped": "memory that is written and executed is forbidden' "$TAKES/wx/meta.json" ||
		fail "preview under MDWE: $(grep texture "$TAKES/wx/meta.json")"
	ls "$TAKES/wx" | grep -q preview && fail "preview images under MDWE"
	[ -e "$TAKES/wx/textured-3.bvh" ] || fail "no textured results under MDWE"
else
	echo "note: PR_SET_MDWE not available (kernel before 6.3): the W^X part skipped"
fi
echo "PASS"
