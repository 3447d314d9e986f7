#!/bin/bash
# SPDX-License-Identifier: MIT
# Seeds for fuzz_texconfig: the config files of tests/cli/test_texture.sh and hand-made
# edge cases ("name = value", blank and comment lines, CRLF, nesting, a NUL).
# Usage: texconfig.sh OUTDIR
set -eu
out=$1
mkdir -p "$out"
. tests/fuzz/seeds/heredoc.sh
heredoc tests/cli/test_texture.sh 'settings.conf' >"$out/settings.conf"
printf 'plant-feet\n' >"$out/plant.conf"
printf '\n\n# blank lines count\nscale = yes\r\npaths==3\n  blend\t 4 \t\nconfig other.conf\n' >"$out/blank.conf"
printf 'match-band auto\ntexture-bands 2-3\ncost distance\nrotations euler\nmethod pca\npca-window 5' >"$out/all.conf"
printf 'data a.bvh\0data b.bvh\n=\n = x\n#\n' >"$out/odd.conf"
