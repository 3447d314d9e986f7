#!/bin/bash
# SPDX-License-Identifier: MIT
# mocap view: help, one-line errors before any window (bad BVH, no display, bad frame),
# headless PNG snapshots and Y4M movies (a movie frame is the snapshot of that frame),
# and the hidden-window path under Xvfb giving the same pixels as EGL.
set -u
fail() { echo "FAIL: $*"; exit 1; }
bvh=$MOCAP_DATA/bvh
run=$bvh/bandai1_run_normal_001.bvh
walk=$bvh/cmu_07_01_walk.bvh
[ -f "$run" ] && [ -f "$walk" ] || { echo "SKIP: shared BVH files missing"; exit 77; }
t=$TMPDIR

"$MOCAP" view --help | grep -q -- "--snapshot OUT.png" || fail "view --help"
"$MOCAP" --help | grep -q "view" || fail "mocap --help lists view"

# A BVH that fails to parse: its file:line error, non-zero, nothing written.
printf 'HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 zz\n' >"$t/bad.bvh"
if "$MOCAP" view "$t/bad.bvh" --snapshot "$t/bad.png" 2>"$t/err"; then fail "bad BVH accepted"; fi
grep -q "bad.bvh:[0-9]" "$t/err" || fail "bad BVH error names file:line: $(cat "$t/err")"
[ "$(wc -l <"$t/err")" -eq 1 ] || fail "bad BVH: one line expected: $(cat "$t/err")"
[ ! -e "$t/bad.png" ] || fail "bad BVH left an output"

# No display and no snapshot: one line saying so, non-zero.
if env -u DISPLAY -u WAYLAND_DISPLAY "$MOCAP" view "$run" 2>"$t/err"; then fail "window without display"; fi
grep -qi "display" "$t/err" || fail "no-display message: $(cat "$t/err")"
[ "$(wc -l <"$t/err")" -eq 1 ] || fail "no display: one line expected: $(cat "$t/err")"

"$MOCAP" view "$run" --snapshot "$t/x.png" --frame 24 2>"$t/err" && fail "frame 24 of 24 accepted"
grep -q "out of range" "$t/err" || fail "frame range message: $(cat "$t/err")"
"$MOCAP" view "$run" --frame 3 2>/dev/null && fail "--frame without --snapshot accepted"
"$MOCAP" view "$run" --snapshot "$t/x.png" --size 10x10 2>/dev/null && fail "--size 10x10 accepted"

# Snapshot: a PNG of the asked size, deterministic.
env -u DISPLAY "$MOCAP" view "$run" "$walk" --snapshot "$t/a.png" --frame 6 --size 320x180 ||
	fail "snapshot (EGL, no X)"
[ "$(head -c 8 "$t/a.png" | od -An -tx1 | tr -d ' \n')" = 89504e470d0a1a0a ] || fail "not a PNG"
"$MOCAP" view "$run" "$walk" --snapshot "$t/b.png" --frame 6 --size 320x180 || fail "snapshot 2"
cmp -s "$t/a.png" "$t/b.png" || fail "snapshots of one frame differ"
"$MOCAP" view "$run" "$walk" --snapshot "$t/c.png" --frame 15 --size 320x180 || fail "snapshot 3"
cmp -s "$t/a.png" "$t/c.png" && fail "frames 6 and 15 render the same"

# Movie at 10 fps, 4:2:0: movie frame k is at k/10 s, so frame 2 is frame 6 of the 30 fps run.
"$MOCAP" view "$run" "$walk" --movie "$t/m.y4m" --fps 10 --size 320x180 2>"$t/err" || fail "movie: $(cat "$t/err")"
head -c 40 "$t/m.y4m" | head -1 | grep -q "^YUV4MPEG2 W320 H180 F10:1" || fail "movie header: $(head -c 60 "$t/m.y4m" | head -1)"
hdr=$(head -1 "$t/m.y4m" | wc -c)
size=$(stat -c %s "$t/m.y4m")
frames=$(( (size - hdr) / (6 + 320 * 180 * 3 / 2) ))
[ $(( hdr + frames * (6 + 320 * 180 * 3 / 2) )) -eq "$size" ] || fail "movie size $size is not whole frames"
# The longer walk (316 frames of .0083333 s = 2.633 s) sets the length: 0..2.6 s at 10 fps.
[ "$frames" -eq 27 ] || fail "movie has $frames frames, expected 27"

# Movie frame 2 is snapshot frame 6: compare luma with ffmpeg's PSNR (the movie went
# through 4:2:0, so not bit-exact; the same frame is > 40 dB, another frame far below).
if command -v ffmpeg >/dev/null; then
	psnr() {
		ffmpeg -v error -nostats -i "$1" -i "$t/m.y4m" -filter_complex \
			"[1:v]select=eq(n\,$2),setpts=PTS-STARTPTS[m];[0:v]format=yuv420p[s];[s][m]psnr=stats_file=-" \
			-f null - 2>/dev/null | sed -n 's/.*psnr_y:\([0-9.inf]*\).*/\1/p' | head -1
	}
	same=$(psnr "$t/a.png" 2)
	other=$(psnr "$t/a.png" 5)
	echo "luma PSNR snapshot 6 vs movie frame 2: $same dB, vs movie frame 5: $other dB"
	[ -n "$same" ] && [ -n "$other" ] || fail "ffmpeg psnr gave nothing"
	awk -v s="$same" 'BEGIN { exit !(s == "inf" || s > 40) }' || fail "movie frame 2 != snapshot 6 ($same dB)"
	awk -v o="$other" 'BEGIN { exit !(o != "inf" && o < 35) }' || fail "movie frame 5 too close to snapshot 6 ($other dB)"
else
	echo "ffmpeg missing: movie/snapshot comparison not run"
fi

# A failed movie leaves an existing file untouched.
echo keep >"$t/keep.y4m"
"$MOCAP" view "$t/bad.bvh" --movie "$t/keep.y4m" 2>/dev/null && fail "bad movie accepted"
[ "$(cat "$t/keep.y4m")" = keep ] || fail "failed movie touched the existing file"

# The hidden GLFW window under Xvfb draws the same pixels as EGL surfaceless.
if command -v xvfb-run >/dev/null && command -v Xvfb >/dev/null; then
	MOCAP_DISPLAY_BACKEND=glfw xvfb-run -a -s "-screen 0 1024x768x24" \
		"$MOCAP" view "$run" "$walk" --snapshot "$t/g.png" --frame 6 --size 320x180 ||
		fail "snapshot through a hidden GLFW window under Xvfb"
	cmp -s "$t/a.png" "$t/g.png" || fail "GLFW (Xvfb) and EGL snapshots differ"
else
	echo "xvfb-run missing: GLFW/EGL comparison not run"
fi
echo "ok"
