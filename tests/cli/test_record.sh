#!/bin/bash
# SPDX-License-Identifier: MIT
# mocap record from clips: byte-exact copies, timestamps, pacing, errors, no half-written output.
set -u
clip=$MOCAP_DATA/video/treadmill_teenage-hooligan_320x240_gray_first12.y4m
clip420=$MOCAP_DATA/video/treadmill_teenage-hooligan_320x240_420_first12.y4m
[ -r "$clip" ] || { echo "SKIP: $clip is not here"; exit 77; }
fail() { echo "FAIL: $*"; exit 1; }
frames() { grep -ao 'FRAME[^Y]\{0,30\}' "$1" | grep -c '^FRAME'; } # FRAME lines follow binary data
out=$TMPDIR/out.y4m

"$MOCAP" record --help | grep -q -- '--seconds' || fail "--help"
"$MOCAP" record >/dev/null 2>&1; [ $? -eq 2 ] || fail "no arguments should be a usage error"
"$MOCAP" record --source "file:$clip" -o "$out" 2>/dev/null; [ $? -eq 2 ] || fail "neither --seconds nor --frames"
"$MOCAP" record --source "file:$clip" --frames 0 -o "$out" 2>/dev/null; [ $? -eq 2 ] || fail "--frames 0"

# Failures leave an existing file alone and create nothing.
echo keep >"$out"
err=$("$MOCAP" record --source "file:/nonexistent.y4m" --frames 3 -o "$out" 2>&1); rc=$?
[ $rc -eq 1 ] || fail "missing clip: exit $rc"
[ "$(cat "$out")" = keep ] || fail "existing output was touched"
[ "$(echo "$err" | grep -c 'mocap record')" -eq 1 ] || fail "want one 'mocap record' line, got: $err"
"$MOCAP" record --source "v4l2:/dev/video9" --frames 3 -o "$TMPDIR/none.y4m" 2>/dev/null && fail "no camera should fail"
[ -e "$TMPDIR/none.y4m" ] && fail "a failed recording left a file"
ls -a "$TMPDIR" | grep -q '\.tmp\.' && fail "a failed recording left a temporary file"

# A clip recorded as fast as it reads: every frame, byte for byte (FRAME lines aside).
"$MOCAP" record --source "file:$clip" --frames 50 -o "$out" 2>"$TMPDIR/log" || fail "record: $(cat "$TMPDIR/log")"
grep -q 'recorded 12 frames' "$TMPDIR/log" || fail "summary: $(cat "$TMPDIR/log")"
grep -q 'dropped 0, skipped corrupt 0' "$TMPDIR/log" || fail "summary counters: $(cat "$TMPDIR/log")"
[ "$(frames "$out")" -eq 12 ] || fail "want 12 'FRAME Xts=' lines"
head -1 "$out" | grep -q '^YUV4MPEG2 W320 H240 F24000:1001 .*Cmono' || fail "header: $(head -1 "$out")"

# --color keeps the clip's chroma.
"$MOCAP" record --source "file:$clip420" --frames 12 --color -o "$TMPDIR/c.y4m" 2>/dev/null || fail "--color"
cmp -s <(tail -c 115200 "$TMPDIR/c.y4m") <(tail -c 115200 "$clip420") || fail "--color: last frame differs"

# ffmpeg reads what we write, timestamps and all.
if command -v ffprobe >/dev/null; then
	n=$(ffprobe -v error -count_frames -select_streams v:0 -show_entries stream=nb_read_frames -of csv=p=0 "$out")
	[ "$n" = 12 ] || fail "ffprobe counts $n frames"
	n=$(ffprobe -v error -count_frames -select_streams v:0 -show_entries stream=nb_read_frames -of csv=p=0 "$TMPDIR/c.y4m")
	[ "$n" = 12 ] || fail "ffprobe counts $n frames in the 4:2:0 file"
	raw() { ffmpeg -nostdin -v error -i "$1" -f rawvideo -pix_fmt gray -; }
	cmp -s <(raw "$out") <(raw "$clip") || fail "frames differ from the clip"
else
	echo "note: ffprobe is not installed; the ffmpeg readability check did not run"
fi

# mpv too, where it is installed (it is not in scripts/deps.d: a big install for one check).
if command -v mpv >/dev/null; then
	for f in "$out" "$TMPDIR/c.y4m"; do
		mpv --no-config --really-quiet --vo=null --ao=null --untimed "$f" || fail "mpv cannot play $f"
	done
fi

# --seconds is wall time: a paced, looped clip for 1 s gives about 24 frames.
"$MOCAP" record --source "file:$clip?realtime=1&loop=1" --seconds 1 -o "$TMPDIR/rt.y4m" 2>"$TMPDIR/log" || fail "realtime"
n=$(frames "$TMPDIR/rt.y4m")
[ "$n" -ge 18 ] && [ "$n" -le 26 ] || fail "1 s at 23.976 fps gave $n frames"
grep -q 'fps measured 2[34]\.' "$TMPDIR/log" || fail "fps: $(cat "$TMPDIR/log")"

# A truncated clip: the partial frame is reported and the rest recorded.
head -c 500000 "$clip" >"$TMPDIR/cut.y4m"
"$MOCAP" record --source "file:$TMPDIR/cut.y4m" --frames 20 -o "$TMPDIR/o2.y4m" 2>"$TMPDIR/log" || fail "truncated clip"
grep -q 'frame 6: truncated' "$TMPDIR/log" || fail "truncation not reported: $(cat "$TMPDIR/log")"
grep -q 'recorded 6 frames' "$TMPDIR/log" || fail "truncated clip: $(cat "$TMPDIR/log")"

# A malformed header: one line naming the file and the byte.
printf 'YUV4MPEG2 W320 Hx\nFRAME\n' >"$TMPDIR/bad.y4m"
err=$("$MOCAP" record --source "file:$TMPDIR/bad.y4m" --frames 1 -o "$TMPDIR/o3.y4m" 2>&1) && fail "bad header accepted"
echo "$err" | grep -q "bad.y4m: byte 15: bad height" || fail "bad header message: $err"
echo ok
