#!/bin/bash
# SPDX-License-Identifier: MIT
# mocapd with a screen (a real X server, Xvfb, drawn by Mesa's llvmpipe): the preview window
# opens on the main thread and shows the live frames, the tracked model arrives during a
# take, after the take the window plays the sketch vs the textured results, a new take
# brings the live view back at once, and the control socket answers all along.
set -u
. "$MOCAP_ROOT/daemon/testlib.sh"
clip=$MOCAP_ROOT/tests/fixtures/walk_cmu07_320x240.y4m.xz
[ -r "$clip" ] || { echo "SKIP: replay fixture $clip is not here"; exit 77; }
command -v Xvfb >/dev/null && command -v xwininfo >/dev/null ||
	{ echo "SKIP: Xvfb or xwininfo missing (scripts/deps.d/display.txt)"; exit 77; }

Xvfb -displayfd 3 -screen 0 1280x800x24 -nolisten tcp 3>"$TMPDIR/display" 2>"$TMPDIR/xvfb.log" &
XPID=$!
trap 'kill "$XPID" 2>/dev/null; cleanup' EXIT
wait_for "[ -s $TMPDIR/display ]" 100 || fail "Xvfb did not start: $(cat "$TMPDIR/xvfb.log")"
export DISPLAY=:$(cat "$TMPDIR/display")
unset WAYLAND_DISPLAY
field() { sed -n "s/.*\"screen\":{[^}]*\"$1\":\\([0-9a-z\"]*\\).*/\\1/p"; }
recorded() { ctl status | sed -n 's/.*"take_recorded":\([0-9]*\).*/\1/p'; }
num() { local v; v=$(ctl status | field "$1"); echo "${v:-0}"; }
windows() { xwininfo -root -tree 2>/dev/null | grep -o '"mocapd[^"]*"'; }

# Not --headless: the window.
"$MOCAPD" --takes "$TAKES" --control "$CONTROL" --config=/dev/null \
	--source "file:$clip?realtime=1&loop=1" >>"$LOG" 2>&1 &
PID=$!
wait_for "ctl status >/dev/null 2>&1" 200 || fail "mocapd did not answer on $CONTROL"
grep -q 'preview window: open' "$LOG" || fail "no window: $(cat "$LOG")"
wait_for "windows | grep -qx '\"mocapd\"'" 100 || fail "no mocapd window on $DISPLAY: $(xwininfo -root -tree | head)"
st=$(ctl status)
json_ok "${st#ok }" || fail "status is not JSON: $st"
[ "$(echo "$st" | field mode)" = '"live"' ] || fail "not live: $st"
# The live view takes frames from the capture thread (at the window's pace, not every one).
wait_for '[ "$(num frames_shown)" -ge 10 ]' 200 || fail "the window shows no frames: $(ctl status)"

ctl start shown | grep -q '^ok' || fail "start"
wait_for '[ "$(num poses_in)" -ge 10 ]' 200 || fail "no tracked poses reach the window: $(ctl status)"
wait_for '[ "$(recorded)" -ge 45 ]' 300 ||
	fail "the take does not record: $(ctl status)"
ctl stop | grep -q '^ok stopped shown' || fail "stop"
wait_for "[ -e $TAKES/shown/textured-3.bvh ]" 300 || fail "the take was not textured"
wait_for '[ "$(num mode)" = "\"playback\"" ]' 300 || fail "no playback after the take: $(ctl status)"
wait_for "windows | grep -q 'sketch vs results'" 100 || fail "no playback window: $(windows)"
[ "$(ctl status | field playbacks)" -ge 1 ] || fail "playbacks not counted"
grep -q 'playing the sketch vs 3 results of shown' "$LOG" || fail "playback not logged"
python3 - "$TAKES/shown" <<'PY' || fail "take meta with a window"
import json, sys
m = json.load(open(sys.argv[1] + "/meta.json"))
assert "window" in m["steps"]["preview"], m["steps"]["preview"]
# Drawing the window costs CPU, never recorded frames: frames.y4m holds every frame
# the capture thread handed on, counted by its timestamps' span at 30 fps.
data = open(sys.argv[1] + "/frames.y4m", "rb").read()
pos, ts = data.index(b"\n") + 1, []
while pos < len(data):
    eol = data.index(b"\n", pos)
    ts.append(int(data[pos:eol].split(b"Xts=")[1].split()[0]))
    pos = eol + 1 + 320 * 240
assert len(ts) == m["frames_recorded"] >= 45, (len(ts), m["frames_recorded"])
span = round((ts[-1] - ts[0]) * 30 / 1e9) + 1
assert len(ts) >= span - 1, (len(ts), span)
PY
same_frames "$TAKES/shown" || fail "shown: track.jsonl against frames.y4m"
# A take starts: the live view comes back at once.
ctl start again | grep -q '^ok' || fail "start again"
wait_for '[ "$(num mode)" = "\"live\"" ]' 100 || fail "not back to live: $(ctl status)"
ctl stop | grep -q '^ok' || fail "stop again"
kill -TERM "$PID"
wait "$PID"; rc=$?
PID=
[ $rc -eq 0 ] || fail "mocapd exited $rc"
echo PASS
