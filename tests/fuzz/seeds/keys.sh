#!/bin/bash
# SPDX-License-Identifier: MIT
# Seeds for fuzz_keys: the shipped default sketch, the keys file of tests/cli/test_sketch.sh,
# and hand-made edge cases (CRLF, comments, many keys, a NUL, bad keys).
# Usage: keys.sh OUTDIR
set -eu
out=$1
mkdir -p "$out"
. tests/fuzz/seeds/heredoc.sh
cp data/default_sketch.keys "$out/"
heredoc tests/cli/test_sketch.sh 'k.keys' >"$out/test.keys"
printf 'skeleton ../s.bvh\r\nfps 24\r\nHips.Xrotation 0:1 0.5:-2e3\t1:0x10 # c\r\n' >"$out/crlf.keys"
{ printf 'duration 2\nLeftLeg.Zrotation'; for i in $(seq 0 40); do printf ' %d.5:%d' "$i" "$i"; done; echo; } >"$out/many.keys"
printf 'skeleton /abs.bvh\nA.B 1:1\0C.D 2:2\n' >"$out/nul.keys"
printf 'A.B 1:1 1:2\nfps 1e7\nA.B 1\n' >"$out/bad.keys"
