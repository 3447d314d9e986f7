#!/bin/bash
# SPDX-License-Identifier: MIT
# The committed fixtures in tests/fixtures/ are what the renderer produces now: render
# them again and compare bytes (after xz -d). A difference means the renderer changed:
# review it and run `make fixtures-update`.
set -euo pipefail
[ -r "$MOCAP_DATA/bvh/cmu_07_01_walk.bvh" ] || { echo "SKIP: shared mocap data is not here"; exit 77; }
command -v xz >/dev/null || { echo "SKIP: xz is not installed"; exit 77; }
"$MOCAP_ROOT/render/fixtures.sh" check "$MOCAP" "$MOCAP_DATA"
echo ok
