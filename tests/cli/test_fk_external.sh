#!/bin/bash
# SPDX-License-Identifier: MIT
# Our forward kinematics against real clients: `mocap bvh fk` must agree with Blender's
# BVH importer (position channels replace the OFFSET) and with three.js's BVHLoader
# (they add to it: `--pos-mode add`) within 1e-4 of the skeleton's size, on every file
# in $MOCAP_DATA/bvh. Frames are subsampled to about FK_EXT_FRAMES per file (default
# 40) to keep the suite short; scripts/check-fk-external.sh runs every frame.
# Skips (77) when neither blender nor node + tests/external/node_modules/three is
# present, as in CI; runs whichever of the two is there.
set -u -o pipefail
root=${MOCAP_ROOT:-$PWD}
ext=$root/tests/external
data=${MOCAP_DATA:?}/bvh
mocap=${MOCAP:?}
per_file=${FK_EXT_FRAMES:-40}
tmp=${TMPDIR:-/tmp}/fk_external.$$
mkdir -p "$tmp"
trap 'rm -rf "$tmp"' EXIT

have_blender=no have_three=no
command -v blender >/dev/null 2>&1 && have_blender=yes
if command -v node >/dev/null 2>&1 && [ -f "$ext/node_modules/three/examples/jsm/loaders/BVHLoader.js" ]; then
	have_three=yes
fi
if [ $have_blender = no ] && [ $have_three = no ]; then
	echo "SKIP: neither blender nor node + three installed (scripts/check-fk-external.sh installs them)"
	exit 77
fi
[ $have_blender = yes ] || echo "note: blender absent, checking three.js only"
[ $have_three = yes ] || echo "note: three.js absent (npm ci in tests/external), checking Blender only"

shopt -s nullglob
files=("$data"/*.bvh)
[ ${#files[@]} -gt 0 ] || { echo "no BVH files in $data"; exit 1; }

# The stride ceil(frames / per_file) is the one blender_fk.py and three_fk.mjs pick for
# --max-frames; compare_fk.py matches frames by index in any case.
fail=0
pairs_b=() pairs_t=() names=()
for f in "${files[@]}"; do
	b=$(basename "$f" .bvh)
	n=$(grep -a -m1 -i '^[[:space:]]*Frames:' "$f" | tr -d '\r' | awk '{print $2}')
	k=$(( (n + per_file - 1) / per_file ))
	[ "$k" -ge 1 ] || k=1
	if ! "$mocap" bvh fk "$f" --json "$tmp/$b.ours.json" --every "$k" >"$tmp/$b.log" 2>&1 ||
		! "$mocap" bvh fk "$f" --pos-mode add --json "$tmp/$b.ours_add.json" --every "$k" >>"$tmp/$b.log" 2>&1; then
		echo "FAIL $b: mocap bvh fk: $(head -c 300 "$tmp/$b.log")"
		fail=1
		continue
	fi
	names+=("$b")
	pairs_b+=("$f" "$tmp/$b.blender.json")
	pairs_t+=("$f" "$tmp/$b.three.json")
done
[ ${#names[@]} -gt 0 ] || exit 1

# One start-up of each client for all files.
if [ $have_three = yes ] &&
	! node "$ext/three_fk.mjs" "${pairs_t[@]}" --max-frames "$per_file" >"$tmp/three.log" 2>&1; then
	echo "FAIL three_fk.mjs:"
	tail -n 20 "$tmp/three.log"
	fail=1
fi
if [ $have_blender = yes ] &&
	! blender --background --factory-startup --python-exit-code 1 --python "$ext/blender_fk.py" \
		-- "${pairs_b[@]}" --max-frames "$per_file" >"$tmp/blender.log" 2>&1; then
	echo "FAIL blender_fk.py:"
	grep -v 'zero length' "$tmp/blender.log" | tail -n 20
	fail=1
fi

for client in three blender; do
	[ $client = three ] && [ $have_three = no ] && continue
	[ $client = blender ] && [ $have_blender = no ] && continue
	cmp=()
	for b in "${names[@]}"; do
		ours=$tmp/$b.ours.json
		[ $client = three ] && ours=$tmp/$b.ours_add.json
		if [ -f "$tmp/$b.$client.json" ]; then
			cmp+=("$ours" "$tmp/$b.$client.json")
		else
			echo "FAIL $b: no $client output"
			fail=1
		fi
	done
	[ ${#cmp[@]} -eq 0 ] || python3 "$ext/compare_fk.py" "${cmp[@]}" --label $client || fail=1
done
exit $fail
