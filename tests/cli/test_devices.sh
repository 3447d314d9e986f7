#!/bin/bash
# SPDX-License-Identifier: MIT
# mocap devices, and the emulated camera checked against real V4L2 clients (v4l2-ctl, ffmpeg),
# so that it is not merely agreeing with our own code.
set -u
clip=$MOCAP_DATA/video/treadmill_teenage-hooligan_320x240_420_first12.y4m
emu=$MOCAP_ROOT/$BUILD/tests/emu/libv4l2emu.so
fail() { echo "FAIL: $*"; exit 1; }
"$MOCAP" devices --help | grep -q 'V4L2' || fail "--help"
"$MOCAP" devices --bogus 2>/dev/null; [ $? -eq 2 ] || fail "unknown option"
out=$("$MOCAP" devices 2>&1) || fail "devices without cameras: exit $?"
echo "$out" | grep -q 'no cameras found' || fail "no cameras: $out"
[ -r "$clip" ] || { echo "SKIP: $clip is not here"; exit 77; }
[ -r "$emu" ] || { echo "SKIP: emulator $emu not built"; exit 77; }
export V4L2EMU_FILE=$clip
export ASAN_OPTIONS=${ASAN_OPTIONS:+$ASAN_OPTIONS:}verify_asan_link_order=0
out=$(LD_PRELOAD=$emu "$MOCAP" devices) || fail "devices with the emulator"
for want in 'v4l2:/dev/video0' 'card: Emulated UVC Camera' 'bus: usb-0000:00:14.0-1' 'format MJPG' \
	'320x240 fps: 30 15' 'exposure_auto' 'white_balance_temperature_auto' '1: 50 Hz'; do
	echo "$out" | grep -qF "$want" || fail "devices lacks '$want': $out"
done

# Frame k of the emulated stream is luma plane k of the clip.
hdr=$(head -1 "$clip" | wc -c)
luma() { tail -c +$((hdr + 1 + $1 * (6 + 115200) + 6)) "$clip" | head -c 76800; }
if command -v v4l2-ctl >/dev/null; then
	LD_PRELOAD=$emu v4l2-ctl -d /dev/video0 --set-fmt-video=width=320,height=240,pixelformat=GREY \
		--stream-mmap=3 --stream-count=4 --stream-to="$TMPDIR/v.grey" >/dev/null 2>&1 || fail "v4l2-ctl streaming"
	for k in 0 1 2 3; do
		cmp -s <(tail -c +$((k * 76800 + 1)) "$TMPDIR/v.grey" | head -c 76800) <(luma $k) || fail "v4l2-ctl frame $k"
	done
	LD_PRELOAD=$emu v4l2-ctl -d /dev/video0 --list-formats-ext | grep -q "'YUYV'" || fail "v4l2-ctl --list-formats-ext"
	LD_PRELOAD=$emu v4l2-ctl -d /dev/video0 --set-ctrl=power_line_frequency=2 --get-ctrl=power_line_frequency \
		| grep -q 'power_line_frequency: 2' || fail "v4l2-ctl controls"
else
	echo "note: v4l2-ctl (v4l-utils) is not installed; that check did not run"
fi
if command -v ffmpeg >/dev/null; then
	LD_PRELOAD=$emu ffmpeg -nostdin -hide_banner -loglevel error -f v4l2 -input_format yuyv422 -video_size 320x240 \
		-i /dev/video0 -frames:v 3 -f rawvideo -pix_fmt yuyv422 "$TMPDIR/f.yuyv" || fail "ffmpeg v4l2 input"
	for k in 0 1 2; do
		# Luma = every other byte of YUYV.
		cmp -s <(tail -c +$((k * 153600 + 1)) "$TMPDIR/f.yuyv" | head -c 153600 | od -An -v -tu1 -w2 | awk '{print $1}') \
			<(luma $k | od -An -v -tu1 -w1 | awk '{print $1}') || fail "ffmpeg frame $k"
	done
else
	echo "note: ffmpeg is not installed; that check did not run"
fi
echo ok
