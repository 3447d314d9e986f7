#!/bin/bash
# SPDX-License-Identifier: MIT
# Seeds for fuzz_texsettings: the config files of tests/cli/test_texture.sh, every option of
# `mocap texture --help` with the first value its line names, and hand-made values at and
# beyond their limits (signs, blanks, hex, NaN, huge numbers, trailing text).
# Usage: texsettings.sh OUTDIR
set -eu
out=$1
mkdir -p "$out"
. tests/fuzz/seeds/heredoc.sh
heredoc tests/cli/test_texture.sh 'settings.conf' >"$out/settings.conf"
# '"  --paths P  ..."' and '"  --cost consecutive|distance ..."' of the usage text
sed -n 's/^\t"  --\([a-z-]*\) \([^ |"]*\).*/\1 \2/p; s/^\t"  --\([a-z-]*\)\( *\)".*/\1/p' \
	cli/cmd_texture.c | sed 's/ [A-Z][A-Z0-9]*$/ 3/; s/ A-B$/ 2-3/; s/ \[JOINTS\]$//' >"$out/help.conf"
printf 'paths +3\nblend  7\ntexture-bands 2- 3\nmatch-band 9\nbands 0x4\n' >"$out/signs.conf"
printf 'max-stretch nan\nderiv-weight 1e300\nplant-height inf\nplant-speed 0x1p3\nmax-stretch 1e6\n' >"$out/floats.conf"
printf 'pca-window 99999999999999999999\nmatches -1\nP 101\nscale maybe\ndemean no\nplant-feet Foot_?\n' >"$out/limits.conf"
printf 'method pca\npca-coef project\ncost distance\nrotations euler\nconfig other.conf\nfrobnicate\nsketch\n' >"$out/words.conf"
for i in $(seq 1 17); do printf 'data take%d.bvh\n' "$i"; done >"$out/data.conf"
