#!/bin/bash
# SPDX-License-Identifier: MIT
# Seeds for fuzz_bvh: every shared BVH file cut to its hierarchy and first 3 frames (with
# "Frames:" fixed up), so the fuzzer spends its time on structure, not 2 MB of numbers.
# Usage: bvh.sh OUTDIR
set -eu
out=$1
mkdir -p "$out"
for f in "$MOCAP_DATA"/bvh/*.bvh; do
	awk 'BEGIN { m = 0 }
	     /^[ \t]*Frames:/ { print "Frames: 3"; next }
	     /^[ \t]*Frame Time:/ { print; m = 1; n = 0; next }
	     m == 1 { if (n++ < 3) print; next }
	     { print }' "$f" >"$out/$(basename "$f")"
done
