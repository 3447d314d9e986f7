#!/bin/bash
# SPDX-License-Identifier: MIT
# Seeds for fuzz_shape: the fixture's shape file, the CLI tests' one-liners, and a few
# hand-made edge cases (globs with '/' and classes, CRLF, comments, a 255-character glob).
# Usage: shape.sh OUTDIR
set -eu
out=$1
mkdir -p "$out"
cp tests/fixtures/planar_hop.shape "$out/"
printf 'TailTip 0.001\n* 0\n' >"$out/empty.shape"
printf 'Left*/Left* 5\r\n[!R]*Leg 0x1p3 # hex\r\nHead/cap 4.5e0\n\n#only\n' >"$out/crlf.shape"
printf '%s 1\n' "$(head -c 255 /dev/zero | tr '\0' a)" >"$out/long.shape"
printf '*[[:alpha:]]*\\/* 2\n**/?* 0\nHips\t\t3' >"$out/classes.shape"
printf 'Hips 1 2\nHips -1\nHips nan\n' >"$out/bad.shape"
