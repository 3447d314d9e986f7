#!/bin/bash
# SPDX-License-Identifier: MIT
# The recorded-frame fixtures in tests/fixtures/: synthetic renders of real mocap (CMU,
# whose terms allow it) with their truth and label files, a planar hopping figure for
# the skeleton solver, and a trimmed clip of real video. The videos are xz-compressed to
# keep git small (xz -dk F.y4m.xz gives the .y4m; the truth names the .y4m).
#   render/fixtures.sh update MOCAP [DATA]   regenerate them (make fixtures-update)
#   render/fixtures.sh check MOCAP [DATA]    render again into $TMPDIR and compare
# DATA defaults to $MOCAP_DATA or ../shared/data.
set -euo pipefail
mode=${1:?usage: fixtures.sh update|check MOCAP [DATA]}
mocap=$(realpath "${2:?usage: fixtures.sh update|check MOCAP [DATA]}")
data=$(realpath "${3:-${MOCAP_DATA:-../shared/data}}")
root=$(cd "$(dirname "$0")/.." && pwd)
fixtures=$root/tests/fixtures

case $mode in
update) out=$fixtures ;;
check) out=$(mktemp -d "${TMPDIR:-/tmp}/fixtures.XXXXXX"); trap 'rm -rf "$out"' EXIT ;;
*) echo "fixtures.sh: mode must be update or check" >&2; exit 2 ;;
esac
mkdir -p "$out"

# A planar articulated figure (the thesis's hopping wallaby): every joint turns about Z
# only, so seen along -Z the motion lies in the image plane. Generated, not captured:
# its angles are a few sines, so the solver's answer is known exactly.
planar_bvh() {
	cat <<'EOF'
HIERARCHY
ROOT Pelvis
{
	OFFSET 0 0 0
	CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
	JOINT Chest
	{
		OFFSET 24 8 0
		CHANNELS 1 Zrotation
		JOINT Head
		{
			OFFSET 10 7 0
			CHANNELS 1 Zrotation
			End Site
			{
				OFFSET 9 -2 0
			}
		}
		JOINT Arm
		{
			OFFSET 2 -6 0
			CHANNELS 1 Zrotation
			JOINT Hand
			{
				OFFSET 4 -9 0
				CHANNELS 1 Zrotation
				End Site
				{
					OFFSET 3 -5 0
				}
			}
		}
	}
	JOINT Tail
	{
		OFFSET -4 0 0
		CHANNELS 1 Zrotation
		JOINT TailTip
		{
			OFFSET -26 -6 0
			CHANNELS 1 Zrotation
			End Site
			{
				OFFSET -24 -4 0
			}
		}
	}
	JOINT Thigh
	{
		OFFSET 2 -2 0
		CHANNELS 1 Zrotation
		JOINT Knee
		{
			OFFSET 9 -17 0
			CHANNELS 1 Zrotation
			JOINT Ankle
			{
				OFFSET -15 -14 0
				CHANNELS 1 Zrotation
				End Site
				{
					OFFSET 17 -2 0
				}
			}
		}
	}
}
MOTION
Frames: 90
Frame Time: 0.0333333
EOF
	# 1.5 hops a second: legs push, the body rises, tail and arms counter-swing.
	awk 'BEGIN {
		pi = 3.14159265358979; w = 2 * pi * 1.5
		for (f = 0; f < 90; f++) {
			t = f / 30.0; s = sin(w * t); c = cos(w * t)
			x = -45 + 30 * t; y = 42 + 22 * (s > 0 ? s : 0) - 4 * (s < 0 ? -s : 0)
			printf "%.4f %.4f 0 %.4f 0 0 %.4f %.4f %.4f %.4f %.4f %.4f %.4f %.4f %.4f\n",
				x, y, 8 * c, -6 * c, 10 * s, -25 + 30 * s, -20 - 25 * s,
				12 * sin(w * t + 1.0), -8 * sin(w * t + 1.6), -35 * s, 55 * s, -30 * s
		}
	}'
}

# Radii for the hopper (its names are not a human's): GLOB RADIUS in its units (cm).
planar_shape() {
	cat <<'EOF'
# planar_hop.bvh radii, cm
Pelvis/Chest 9
Pelvis/Tail 6
Chest/Head 4
Head 4.5
Arm 2
Hand 1.6
Tail 4
TailTip 2.5
Pelvis/Thigh 5
Thigh 5.5
Knee 3
Ankle 2.2
EOF
}

planar_bvh > "$out/planar_hop.bvh"
planar_shape > "$out/planar_hop.shape"

render() {   # NAME BVH OPTIONS...: NAME.y4m.xz, NAME.truth.json, NAME.labels.y4m.xz
	local name=$1 bvh=$2
	shift 2
	(cd "$(dirname "$bvh")" && "$mocap" render "$(basename "$bvh")" -o "$out/$name.y4m" \
		--truth "$out/$name.truth.json" --labels "$out/$name.labels.y4m" -q "$@")
	[ "$mode" = check ] || xz -9 -T1 -f "$out/$name.y4m" "$out/$name.labels.y4m"
}

# 2 s of a CMU walk and of a CMU dance at 30 fps, 320x240, textured, no noise (noise
# would not compress; a replay test adds its own).
render walk_cmu07_320x240 "$data/bvh/cmu_07_01_walk.bvh" --size 320x240 --fps 30 \
	--frames 1:61 --view 30,5 --seed 7
render dance_cmu05_320x240 "$data/bvh/cmu_05_02_dance-expressive-arms-pirouette.bvh" \
	--size 320x240 --fps 30 --frames 120:180 --view 0,5 --seed 11
render planar_hop_320x240 "$out/planar_hop.bvh" --size 320x240 --shape planar_hop.shape \
	--frames 0:90 --seed 3 --texture noise:0.6

# Real video: the first 20 frames of the squats clip (Apache-2.0), 320x240 grey.
src=$data/video/squats_5fps_320x240_gray.y4m.xz
if [ -r "$src" ]; then
	hdr=$({ xz -dc "$src" || true; } | head -n1 | wc -c)
	{ xz -dc "$src" || true; } | head -c $((hdr + 20 * (6 + 320 * 240))) > "$out/squats_320x240_gray_first20.y4m"
	[ "$mode" = check ] || xz -9 -T1 -f "$out/squats_320x240_gray_first20.y4m"
fi

if [ "$mode" = check ]; then
	status=0
	for f in "$out"/*; do
		name=$(basename "$f")
		if [ -e "$fixtures/$name.xz" ]; then
			cmp "$f" <(xz -dc "$fixtures/$name.xz") >/dev/null || {
				echo "fixture $name.xz differs from a fresh render"; status=1; }
		else
			cmp "$f" "$fixtures/$name" >/dev/null || { echo "fixture $name differs"; status=1; }
		fi
	done
	exit $status
fi
ls -l "$fixtures"
