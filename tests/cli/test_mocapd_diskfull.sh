#!/bin/bash
# SPDX-License-Identifier: MIT
# mocapd with the disk full mid-take (a 3 MiB tmpfs as the takes directory): recording
# stops cleanly, status says why, the daemon stays up, and what was written stays valid:
# frames.y4m cut after its last whole frame, track.jsonl whole lines, meta.json with the
# error. Needs root for the mount; skips otherwise.
set -u
. "$MOCAP_ROOT/daemon/testlib.sh"
clip=$MOCAP_ROOT/tests/fixtures/walk_cmu07_320x240.y4m.xz
[ -r "$clip" ] || { echo "SKIP: replay fixture $clip is not here"; exit 77; }
[ "$(id -u)" -eq 0 ] || { echo "SKIP: mounting a small tmpfs needs root"; exit 77; }
small=$TMPDIR/small
mkdir -p "$small"
mount -t tmpfs -o size=3m tmpfs "$small" 2>/dev/null || { echo "SKIP: cannot mount a tmpfs here"; exit 77; }
trap 'cleanup; umount "$small" 2>/dev/null' EXIT
TAKES=$small/takes

daemon_start --source "file:$clip?realtime=1&loop=1"
ctl start full | grep -q '^ok' || fail "start"
wait_for "ctl status | grep -q '\"take_error\":\"No space left on device\"'" 100 ||
	fail "status does not say the disk is full: $(ctl status)"
kill -0 "$PID" || fail "mocapd died on a full disk"
ctl status | grep -q '"state":"record"' || fail "the take vanished"
ctl stop | grep -q '^ok stopped full' || fail "stop"
wait_for "[ -d $TAKES/full ]" || fail "the take was not published: $(ls -a "$TAKES")"
python3 - "$TAKES/full" <<'EOF' || fail "what was written is not valid"
import json, sys
d = sys.argv[1]
meta = json.load(open(d + "/meta.json"))
assert meta["status"] == "incomplete" and "No space left" in meta["error"], meta
data = open(d + "/frames.y4m", "rb").read()
pos, n = data.index(b"\n") + 1, 0
while pos < len(data):
    assert data[pos:pos + 5] == b"FRAME", pos
    pos = data.index(b"\n", pos) + 1 + 320 * 240
    n += 1
assert pos == len(data) and n == meta["frames_recorded"] and n > 0, (pos, len(data), n, meta)
for line in open(d + "/track.jsonl"):
    json.loads(line)
EOF
# Space again (the full take removed): a short take (started and stopped at once) records normally.
rm -rf "$TAKES/full"
ctl start next | grep -q '^ok' || fail "start after the disk was freed"
ctl stop | grep -q '^ok' || fail "stop next"
wait_for "[ -d $TAKES/next ]" || fail "next not published"
grep -q '"status": "complete"' "$TAKES/next/meta.json" || fail "next: $(cat "$TAKES/next/meta.json")"
kill -TERM "$PID"; wait "$PID" || fail "exit status"
PID=
echo PASS
