# SPDX-License-Identifier: MIT
# Helpers the mocapd tests share (sourced): start a daemon on a private socket and takes
# directory under TMPDIR, talk to it with mocapctl, and always stop it on exit.
MOCAPD=$MOCAP_ROOT/$BUILD/mocapd
MOCAPCTL=$MOCAP_ROOT/$BUILD/mocapctl
TAKES=$TMPDIR/takes
CONTROL=$TMPDIR/control
LOG=$TMPDIR/mocapd.log
PID=
fail() { echo "FAIL: $*"; [ -r "$LOG" ] && tail -n 20 "$LOG"; exit 1; }
cleanup() { [ -n "$PID" ] && kill -KILL "$PID" 2>/dev/null; wait 2>/dev/null; }
trap cleanup EXIT
[ -x "$MOCAPD" ] && [ -x "$MOCAPCTL" ] || { echo "SKIP: $MOCAPD or $MOCAPCTL not built"; exit 77; }
command -v python3 >/dev/null || { echo "SKIP: python3 (for JSON checks) missing"; exit 77; }

ctl() { "$MOCAPCTL" --control "$CONTROL" "$@"; }
# wait_for 'shell test' [tenths of a second, default 100]
wait_for() {
	local i
	for ((i = 0; i < ${2:-100}; i++)); do
		eval "$1" && return 0
		sleep 0.1
	done
	return 1
}
json_ok() { python3 -c 'import json,sys; json.loads(sys.argv[1])' "$1" 2>/dev/null; }
# daemon_start [flags]: starts mocapd in the background and waits for its socket.
daemon_start() {
	"$MOCAPD" --takes "$TAKES" --control "$CONTROL" --headless --config=/dev/null "$@" >>"$LOG" 2>&1 &
	PID=$!
	wait_for "ctl status >/dev/null 2>&1" 100 || fail "mocapd did not answer on $CONTROL"
}
# same_frames TAKE_DIR...: the live track and the recording hold the same frames of each
# take. track.jsonl's frame lines and frames.y4m's frames (parsed frame by frame) have the
# same timestamps in the same order, and meta.json's frames == frames_recorded ==
# frames_captured, unless meta.json reports frames a ring dropped (frames_captured above
# one of them): then every tracked frame is a recorded one, in order. Prints one line per
# take: "NAME: N frames, identical" or "... drops reported". A take without frames.y4m
# (record_frames=no) is not checked.
same_frames() {
	python3 - "$@" <<'PY'
import json, os, sys

def y4m_ts(path):
    data = open(path, "rb").read()
    nl = data.index(b"\n")
    tags = data[:nl].split()
    assert tags[0] == b"YUV4MPEG2", tags
    w = int(next(t[1:] for t in tags if t.startswith(b"W")))
    h = int(next(t[1:] for t in tags if t.startswith(b"H")))
    c = next((t[1:] for t in tags if t.startswith(b"C")), b"420")
    size = w * h if c.startswith(b"mono") else w * h + 2 * ((w + 1) // 2) * ((h + 1) // 2)
    pos, ts = nl + 1, []
    while pos < len(data):
        e = data.index(b"\n", pos)
        words = data[pos:e].split()
        assert words[0] == b"FRAME", (path, pos)
        ts.append(int(next(x[4:] for x in words if x.startswith(b"Xts="))))
        pos = e + 1 + size
    assert pos == len(data), (path, pos, len(data))
    return ts

for d in sys.argv[1:]:
    name = os.path.basename(d)
    meta = json.load(open(f"{d}/meta.json"))
    if not os.path.exists(f"{d}/frames.y4m") and meta["frames_recorded"] == 0 and meta["frames"] > 0:
        print(f"{name}: no frames.y4m, not compared")
        continue
    lines = [json.loads(l) for l in open(f"{d}/track.jsonl")][1:] if os.path.exists(f"{d}/track.jsonl") else []
    live = [l["ts_ns"] for l in lines]
    rec = y4m_ts(f"{d}/frames.y4m") if os.path.exists(f"{d}/frames.y4m") else []
    cap = meta.get("frames_captured")
    where = (name, "live", len(live), "recorded", len(rec), "meta", meta["frames"], meta["frames_recorded"], cap)
    assert meta["frames"] == len(live) and meta["frames_recorded"] == len(rec), where
    if cap is None or cap == len(live) == len(rec):
        assert live == rec, ("the live track and frames.y4m differ", where, sorted(set(live) ^ set(rec)))
        assert all(l["dropped"] == 0 for l in lines), ("a dropped frame that meta.json does not count", where)
        print(f"{name}: {len(live)} frames, identical")
    else:
        assert cap >= len(live) and cap >= len(rec), where
        s = set(rec)
        assert [t for t in live if t in s] == live, ("tracked frames that were not recorded", where)
        print(f"{name}: {len(live)} tracked, {len(rec)} recorded of {cap}: drops reported")
PY
}
