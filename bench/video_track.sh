#!/bin/bash
# SPDX-License-Identifier: MIT
# The tracker on real video: `mocap track` over the squats clip of shared/data/video (a woman
# facing the camera, 50 frames at 5 fps, no empty frames, so no background model) from CMU
# 131's standing frame and a hand-given box, at 320x240 and 640x480; the 2D error of the
# tracked joints against the clip's BlazePose landmarks (bench/lib/keypoints.py), next to a
# model that never moves, and the tracker's own summary line (time per frame).
# Usage: bench/video_track.sh [BUILD_DIR [OUT_DIR [-- TRACK_OPTIONS...]]]
#   OUT_DIR keeps the logs and overlays (default: a temporary directory, removed).
set -eu
build=${1:-build}
out=${2:-}
shift 2 2>/dev/null || shift $#
[ "${1:-}" = -- ] && shift
root=$(cd "$(dirname "$0")/.." && pwd)
data=${MOCAP_DATA:-$root/../shared/data}
[ -x "$build/mocap" ] || { echo "video_track: $build/mocap: not built (make)" >&2; exit 1; }
if [ -z "$out" ]; then
	out=$(mktemp -d)
	trap 'rm -rf "$out"' EXIT
fi
mkdir -p "$out"
echo "load: $(cut -d' ' -f1-3 /proc/loadavg); $(nproc) cores; $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2)"
skel=$data/bvh/cmu_131_01_mj_start-walk-stop.bvh
kp=$data/video/reference_keypoints/pose_squats.full.json
for size in 320x240:127,31,190,190 640x480:254,62,380,380; do
	dims=${size%%:*}
	box=${size#*:}
	w=${dims%x*}
	clip=$out/squats_$dims.y4m
	[ -s "$clip" ] || xz -dc "$data/video/squats_5fps_${dims}_gray.y4m.xz" >"$clip"
	echo "== squats $dims, --init-box $box $*"
	"$build/mocap" track "$clip" --init "$skel" --init-frame 0 --init-box "$box" \
		-o "$out/take_$dims.bvh" --log "$out/track_$dims.jsonl" --overlay "$out/overlay_$dims.y4m" "$@"
	python3 "$root/bench/lib/keypoints.py" "$out/track_$dims.jsonl" "$out/take_$dims.bvh" "$kp" "$w"
done
