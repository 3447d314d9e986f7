#!/bin/bash
# SPDX-License-Identifier: MIT
# Seeds for fuzz_mjpeg: small JPEGs with and without Huffman tables, made with ffmpeg from
# the shared clip (skipped quietly if ffmpeg is missing).
# Usage: mjpeg.sh OUTDIR
set -eu
out=$1
mkdir -p "$out"
clip=$MOCAP_DATA/video/treadmill_teenage-hooligan_320x240_420_first12.y4m
command -v ffmpeg >/dev/null && [ -f "$clip" ] || exit 0
for s in 32x24 80x60 160x120; do
	ffmpeg -nostdin -v error -y -i "$clip" -frames:v 1 -s "$s" -q:v 5 "$out/f$s.jpg"
	ffmpeg -nostdin -v error -y -i "$clip" -frames:v 1 -s "$s" -pix_fmt gray "$out/g$s.jpg"
done
exit 0
