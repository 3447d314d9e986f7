#!/bin/bash
# SPDX-License-Identifier: MIT
# mocapd survives what an appliance meets: kill -9 mid-take (the next start recovers the
# partial take from track.jsonl and frames.y4m, marked recovered), garbage, oversized lines
# and many clients on the control socket during a take (which goes on undisturbed), and
# 100 rapid start/stop cycles that each leave a complete take.
set -u
. "$MOCAP_ROOT/daemon/testlib.sh"
clip=$MOCAP_ROOT/tests/fixtures/walk_cmu07_320x240.y4m.xz
[ -r "$clip" ] || { echo "SKIP: replay fixture $clip is not here"; exit 77; }
src="file:$clip?realtime=1&loop=1"

# ---- kill -9 mid-take, then recovery on the next start.
daemon_start --source "$src"
ctl start crash | grep -q '^ok' || fail "start crash"
wait_for "[ \$(grep -c '\"t\":' $TAKES/.crash.partial/track.jsonl 2>/dev/null || echo 0) -ge 10 ]" ||
	fail "track.jsonl did not grow during the take"
kill -KILL "$PID"; wait "$PID" 2>/dev/null; PID=
[ -d "$TAKES/.crash.partial" ] || fail "no partial take after kill -9"
[ -d "$TAKES/crash" ] && fail "a killed take looks complete"
# What a crash mid-write leaves: half a line at the end of track.jsonl.
printf '{"t":9.9,"ts_ns":12' >>"$TAKES/.crash.partial/track.jsonl"
lines=$(grep -c '^{"t":.*}$' "$TAKES/.crash.partial/track.jsonl")
daemon_start --source "$src"
[ -d "$TAKES/crash" ] || fail "the partial take was not recovered: $(ls -a "$TAKES")"
ls -a "$TAKES" | grep -q partial && fail "a .partial directory is left after recovery"
grep -q 'recovered take crash' "$LOG" || fail "recovery not logged"
python3 - "$TAKES/crash" "$lines" <<'EOF' || fail "recovered take check"
import json, sys
d, lines = sys.argv[1], int(sys.argv[2])
meta = json.load(open(d + "/meta.json"))
assert meta["status"] == "recovered", meta["status"]
track = [json.loads(l) for l in open(d + "/track.jsonl")]   # every line whole again
assert len(track) - 1 == lines == meta["frames"], (len(track), lines, meta["frames"])
data = open(d + "/frames.y4m", "rb").read()
n = data.count(b"FRAME Xts=")
assert n == meta["frames_recorded"] and n >= 10, (n, meta["frames_recorded"])
hdr = data[: data.index(b"\n") + 1]
frame = 320 * 240
# The file ends on a whole frame: header, then n times (FRAME line + luma).
pos, k = len(hdr), 0
while pos < len(data):
    eol = data.index(b"\n", pos)
    assert data[pos:pos + 5] == b"FRAME", pos
    pos = eol + 1 + frame
    k += 1
assert pos == len(data) and k == n, (pos, len(data), k, n)
# The body tracker's poses survive the crash: take.bvh is made from them, one frame per
# period from the first pose to the last, every pose where its timestamp puts it.
assert meta["take_bvh"], meta["steps"]["process"]
poses = [l for l in track[1:] if "pose" in l]
assert len(poses) >= 10, len(poses)
txt = open(d + "/take.bvh").read().split("MOTION")[1].strip().splitlines()
nframes = int(txt[0].split()[1])
rows = [[float(x) for x in l.split()] for l in txt[2:]]
span = round((poses[-1]["ts_ns"] - poses[0]["ts_ns"]) * 30 / 1e9) + 1
assert nframes == len(rows) == span, (nframes, len(rows), span)
assert max(abs(a - b) for a, b in zip(rows[-1], poses[-1]["pose"]["ch"])) < 1e-3
EOF
"$MOCAP" record --source "file:$TAKES/crash/frames.y4m" --frames 1000 -o "$TMPDIR/copy.y4m" 2>/dev/null ||
	fail "the recovered frames.y4m does not read back"

# ---- garbage on the socket while a take records.
ctl start busy | grep -q '^ok' || fail "start busy"
python3 - "$CONTROL" <<'EOF' || fail "garbage handling"
import os, socket, sys
path = sys.argv[1]
def talk(data, want):
    s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    s.connect(path)
    s.settimeout(5)
    s.sendall(data)
    got = b""
    while got.count(b"\n") < want:
        chunk = s.recv(65536)
        assert chunk, (data[:40], got)
        got += chunk
    s.close()
    return got.decode(errors="replace").splitlines()
assert talk(b"\x00\xff\x01binary\n", 1)[0].startswith("error"), "binary"
assert talk(b"A" * 100000 + b"\n", 1) == ["error line too long (at most 256 bytes)"], "oversized"
assert talk(b"frobnicate\n", 1)[0].startswith("error unknown command"), "unknown"
assert talk(b"\n", 1)[0].startswith("error"), "empty line"
assert talk(b"stat", 0) == [], "no newline: no answer"
r = talk(b"status\r\nlist\n" + os.urandom(3000).replace(b"\n", b"x") + b"\nstatus\n", 4)
assert r[0].startswith("ok {") and r[1].startswith("ok") and r[2].startswith("error") and r[3].startswith("ok {"), r
# Many clients at once, each answered.
socks = []
for i in range(20):
    s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    s.connect(path)
    s.settimeout(5)
    socks.append(s)
for s in socks:
    s.sendall(b"status\n")
for s in socks:
    assert s.recv(65536).startswith(b"ok {")
    s.close()
# A client that vanishes mid-line changes nothing.
s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
s.connect(path)
s.sendall(b"sto")
s.close()
EOF
st=$(ctl status)
echo "$st" | grep -q '"state":"record".*"take":"busy"' || fail "the take was disturbed: $st"
ctl stop | grep -q '^ok stopped busy' || fail "stop busy"
wait_for "[ -d $TAKES/busy ]" || fail "busy not published"
grep -q '"status": "complete"' "$TAKES/busy/meta.json" || fail "busy meta"

# ---- 100 rapid start/stop cycles. They test the daemon's state machine, not the disk:
# on tmpfs, where fsync costs nothing, when there is one (on a busy disk 700 fsyncs can
# take minutes).
kill -TERM "$PID"; wait "$PID" || fail "exit status before the cycles"
PID=
if shm=$(mktemp -d /dev/shm/mocapd-test.XXXXXX 2>/dev/null); then
	trap 'cleanup; rm -rf "$shm"' EXIT
	TAKES=$shm/takes
fi
daemon_start --source "$src"
# One connection, as a kiosk front end would hold it (100 mocapctl processes would mostly
# measure process start-up, a third of a second each under ASan).
python3 - "$CONTROL" <<'EOF' || fail "cycles"
import socket, sys
s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
s.connect(sys.argv[1])
f = s.makefile("rw")
for i in range(1, 101):
    for cmd, want in (("start c%d" % i, "ok started c%d" % i), ("stop", "ok stopped c%d" % i)):
        f.write(cmd + "\n"); f.flush()
        got = f.readline().strip()
        assert got.startswith(want), (cmd, got)
EOF
wait_for "[ -d $TAKES/c100 ] && ctl status | grep -q '\"jobs\":0'" 200 || fail "cycles not all processed"
n=$(ls -d "$TAKES"/c[0-9]* | wc -l)
[ "$n" -eq 100 ] || fail "$n of 100 cycle takes"
ls -a "$TAKES" | grep -q partial && fail "a cycle left a .partial directory"
for i in 1 50 100; do
	json_ok "$(cat "$TAKES/c$i/meta.json")" || fail "c$i/meta.json"
done
st=$(ctl status)
echo "$st" | grep -q '"state":"idle"' || fail "not idle after the cycles: $st"
kill -0 "$PID" || fail "mocapd died"
# Still recording properly after all that.
ctl start after | grep -q '^ok' || fail "start after"
sleep 1
ctl stop | grep -q '^ok' || fail "stop after"
wait_for "[ -s $TAKES/after/frames.y4m ]" || fail "take after the cycles has no frames"
kill -TERM "$PID"; wait "$PID" || fail "exit status after the cycles"
PID=
echo PASS
