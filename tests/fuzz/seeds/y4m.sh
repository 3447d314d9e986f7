#!/bin/bash
# SPDX-License-Identifier: MIT
# Seeds for fuzz_y4m: small clips in every colour space, with and without timestamps, plus the
# real header lines of the shared clips (their frames are too big to fuzz usefully).
# Usage: y4m.sh OUTDIR
set -eu
out=$1
mkdir -p "$out"
i=0
frame() { head -c "$1" /dev/zero | tr '\0' "$2"; }
for c in mono 420jpeg 420mpeg2 420paldv 422 444 444alpha; do
	case $c in mono) n=12 ;; 42[0]*) n=18 ;; 422) n=24 ;; 444) n=36 ;; 444alpha) n=48 ;; esac
	{ printf 'YUV4MPEG2 W4 H3 F30000:1001 Ip A1:1 C%s XCOLORRANGE=FULL\n' "$c"
	  printf 'FRAME\n'; frame $n a; printf 'FRAME Xts=33366667 XFOO=1\n'; frame $n b; } >"$out/seed$((i++)).y4m"
done
printf 'YUV4MPEG2 W2 H2\nFRAME Xts=-1\n123456' >"$out/seed$((i++)).y4m"
printf 'YUV4MPEG2 W2 H2 Cmono\nFRAME\n12' >"$out/seed$((i++)).y4m"
for f in "$MOCAP_DATA"/video/*_first12.y4m; do
	[ -f "$f" ] && head -1 "$f" >"$out/seed$((i++)).y4m"
done
exit 0
