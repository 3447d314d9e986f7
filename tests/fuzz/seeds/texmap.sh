#!/bin/bash
# SPDX-License-Identifier: MIT
# Seeds for fuzz_texmap: the map of tests/cli/test_texture.sh (another rig: it fails
# on the lookup, which is explored too), maps for the target's rigs and edge cases.
# Usage: texmap.sh OUTDIR
set -eu
out=$1
mkdir -p "$out"
. tests/fuzz/seeds/heredoc.sh
heredoc tests/cli/test_texture.sh 'rig.map' >"$out/rig.map"
printf 'Hips Pelvis\nLeftUpLeg L_Thigh  # joint pair\n' >"$out/joints.map"
printf 'Hips Pelvis\nLeftUpLeg L_Thigh\nLeftLeg.Zrotation LeftLeg.Xrotation\nLeftLeg.Yrotation LeftLeg.Xrotation\n' >"$out/channels.map"
printf 'Hips.Xposition Pelvis\nLeftUpLeg L_Thigh extra\n\r\n' >"$out/bad.map"
