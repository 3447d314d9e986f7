#!/bin/bash
# SPDX-License-Identifier: MIT
# Full check of our forward kinematics against Blender's BVH importer and three.js's
# BVHLoader (and tests/external/handcheck_fk.py) on every BVH file and every frame,
# printed as a table (docs/fk-check.md says how it works). Installs what it needs: the Debian package blender and, through npm,
# the three.js version pinned in tests/external/package-lock.json.
# Usage: [MOCAP=build/mocap] scripts/check-fk-external.sh [--no-install] [--tol 1e-4]
#        [--out TABLE.md] [DATA_DIR]   (DATA_DIR defaults to $MOCAP_DATA or ../shared/data)
# Exit status: 0 when every comparison is within tolerance, 1 otherwise.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD

install=yes tol=1e-4 out='' data=${MOCAP_DATA:-$root/../shared/data}
while [ $# -gt 0 ]; do
	case $1 in
	--no-install) install=no ;;
	--tol) tol=$2; shift ;;
	--out) out=$2; shift ;;
	-h|--help) sed -n '3,9p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
	*) data=$1 ;;
	esac
	shift
done
data=$data/bvh
[ -d "$data" ] || data=${data%/bvh}
ls "$data"/*.bvh >/dev/null 2>&1 || { echo "check-fk-external: no .bvh files in $data" >&2; exit 1; }

if [ $install = yes ]; then
	if ! command -v blender >/dev/null; then
		sudo=()
		[ "$(id -u)" -eq 0 ] || sudo=(sudo)
		echo "check-fk-external: installing blender (large)"
		export DEBIAN_FRONTEND=noninteractive
		"${sudo[@]}" apt-get update -q >/dev/null
		"${sudo[@]}" apt-get install -y -q blender >/dev/null
	fi
	if [ ! -f tests/external/node_modules/three/package.json ]; then
		command -v npm >/dev/null || { echo "check-fk-external: npm missing (apt-get install npm)" >&2; exit 1; }
		echo "check-fk-external: installing three.js (npm ci in tests/external)"
		(cd tests/external && { npm ci --no-audit --no-fund --silent || npm install --no-audit --no-fund --silent; })
	fi
fi
command -v blender >/dev/null || { echo "check-fk-external: blender not installed" >&2; exit 1; }
[ -f tests/external/node_modules/three/package.json ] || { echo "check-fk-external: three not installed" >&2; exit 1; }

# MOCAP=path/to/mocap checks another build (e.g. build-san/mocap) without running make.
if [ -n "${MOCAP:-}" ]; then
	mocap=$MOCAP
else
	# Only the tool: the shared tree may hold other people's unfinished tests.
	make -s -j2 build/mocap >/dev/null
	mocap=$root/build/mocap
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

files=("$data"/*.bvh)
pairs=() tpairs=()
for f in "${files[@]}"; do
	b=$(basename "$f" .bvh)
	"$mocap" bvh fk "$f" --json "$work/$b.ours.json"
	"$mocap" bvh fk "$f" --pos-mode add --json "$work/$b.ours_add.json"
	pairs+=("$f" "$work/$b.blender.json")
	tpairs+=("$f" "$work/$b.three.json")
	# A third, independent double-precision opinion (no client involved), which is what
	# settles which side is wrong when one client disagrees.
	python3 tests/external/handcheck_fk.py "$f" --json "$work/$b.handcheck.json"
done
node tests/external/three_fk.mjs "${tpairs[@]}" >/dev/null
blender --background --factory-startup --python-exit-code 1 \
	--python tests/external/blender_fk.py -- "${pairs[@]}" >"$work/blender.log" 2>&1 ||
	{ grep -v 'zero length' "$work/blender.log" | tail -n 20 >&2; exit 1; }

blender_version=$(blender --version 2>/dev/null | head -n1)
three_version=$(node -p "require('./tests/external/node_modules/three/package.json').version")
status=0
{
	echo "Forward kinematics vs real clients, all frames, tolerance $tol of size"
	echo "(size = median over frames of the bounding-box diagonal of our points in that frame, roots excluded)."
	echo "Blender: $blender_version io_anim_bvh, ours with position channels replacing the OFFSET."
	echo "three.js: $three_version BVHLoader + AnimationMixer, ours with --pos-mode add."
	echo "handcheck: tests/external/handcheck_fk.py, independent double-precision FK (not a client)."
	echo
	echo "| file | client | size | max abs | max/size | rms abs | rms/size | worst point @ frame | points | frames | |"
	echo "|---|---|---|---|---|---|---|---|---|---|---|"
} >"$work/table.md"
for f in "${files[@]}"; do
	b=$(basename "$f" .bvh)
	for client in blender three handcheck; do
		ref=$work/$b.ours.json
		[ $client = three ] && ref=$work/$b.ours_add.json
		if row=$(python3 tests/external/compare_fk.py "$ref" "$work/$b.$client.json" \
			--tol "$tol" --label $client --row 2>&1); then :; else status=1; fi
		echo "$row" | sed -n '2,$p' | sed "s/^ */$b vs $client: /" >>"$work/details.txt"
		echo "$row" | head -n1 | awk -F'\t' '{
			printf "| %s | %s | %s | %s | %s | %s | %s | %s @ %s | %s | %s | %s |\n",
				$1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12 }' >>"$work/table.md"
	done
done
cat "$work/table.md"
if [ -s "$work/details.txt" ]; then
	echo
	echo "Details (points not compared, problems):"
	cat "$work/details.txt"
fi
[ -z "$out" ] || cp "$work/table.md" "$out"
[ $status -eq 0 ] && echo "check-fk-external: all within $tol of size" ||
	echo "check-fk-external: FAILED (see rows marked FAIL)"
exit $status
