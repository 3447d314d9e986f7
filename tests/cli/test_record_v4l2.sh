#!/bin/bash
# SPDX-License-Identifier: MIT
# mocap record from the emulated camera: faults counted, unplug survived, exposure locked.
set -u
clip=$MOCAP_DATA/video/treadmill_teenage-hooligan_320x240_420_first12.y4m
emu=$MOCAP_ROOT/$BUILD/tests/emu/libv4l2emu.so
[ -r "$clip" ] || { echo "SKIP: $clip is not here"; exit 77; }
[ -r "$emu" ] || { echo "SKIP: emulator $emu not built"; exit 77; }
fail() { echo "FAIL: $*"; exit 1; }
frames() { grep -ao 'FRAME[^Y]\{0,30\}' "$1" | grep -c '^FRAME'; } # FRAME lines follow binary data
export V4L2EMU_FILE=$clip
# The emulator is not sanitized and is loaded before the ASan runtime.
export ASAN_OPTIONS=${ASAN_OPTIONS:+$ASAN_OPTIONS:}verify_asan_link_order=0
rec() { LD_PRELOAD=$emu "$MOCAP" record "$@"; }

rec --source "v4l2:/dev/video0?format=mjpeg" --frames 20 -o "$TMPDIR/a.y4m" 2>"$TMPDIR/log" || fail "record: $(cat "$TMPDIR/log")"
grep -q 'recorded 20 frames' "$TMPDIR/log" || fail "$(cat "$TMPDIR/log")"
grep -q 'fps measured 30\.0' "$TMPDIR/log" || fail "fps: $(cat "$TMPDIR/log")"

V4L2EMU_CORRUPT=3 V4L2EMU_TRUNCATE=5 V4L2EMU_DROP=7 V4L2EMU_ERROR=9 V4L2EMU_NO_DHT=1 \
	rec --source "v4l2:/dev/video0?format=mjpeg&fps=15&buffers=8" --frames 15 -o "$TMPDIR/b.y4m" 2>"$TMPDIR/log" || fail "faults: $(cat "$TMPDIR/log")"
grep -q 'recorded 15 frames.*dropped 1, skipped corrupt 2, error buffers 1, gaps 0' "$TMPDIR/log" || fail "fault counters: $(cat "$TMPDIR/log")"

# Unplugged for 700 ms in a 3 s recording: it goes on, says so, and exits 0.
V4L2EMU_UNPLUG_AT=20 V4L2EMU_REPLUG_MS=700 \
	rec --source "v4l2:/dev/video0?format=yuyv" --seconds 3 -o "$TMPDIR/c.y4m" 2>"$TMPDIR/log" || fail "unplug: $(cat "$TMPDIR/log")"
grep -q 'gaps 1' "$TMPDIR/log" || fail "unplug summary: $(cat "$TMPDIR/log")"
grep -q 'camera lost' "$TMPDIR/log" || fail "unplug not reported"
n=$(frames "$TMPDIR/c.y4m")
# 3 s at 30 fps less ~0.7 s away and the time to find the camera again (polled every 200 ms).
[ "$n" -ge 45 ] && [ "$n" -le 80 ] || fail "unplug: $n frames"

rec --source "v4l2:/dev/video0?format=grey&settle_ms=200" --lock-exposure --control power_line_frequency=2 \
	--frames 12 -o "$TMPDIR/d.y4m" 2>"$TMPDIR/log" || fail "lock: $(cat "$TMPDIR/log")"
grep -q 'exposure locked at' "$TMPDIR/log" || fail "lock not reported: $(cat "$TMPDIR/log")"
rec --source "v4l2:/dev/video0" --control nonsense=1 --frames 1 -o "$TMPDIR/e.y4m" 2>/dev/null && fail "unknown control accepted"
[ -e "$TMPDIR/e.y4m" ] && fail "failed recording left a file"
echo ok
