#!/bin/bash
# SPDX-License-Identifier: MIT
# The tracker on real video: `mocap track` over the squats clip of shared/data/video (a woman
# facing the camera, 50 frames at 5 fps, no empty frames) from CMU 131's standing frame and a
# hand-given box, at 320x240 and 640x480; the 2D error of the tracked joints against the clip's
# BlazePose landmarks (bench/lib/keypoints.py), next to a model that never moves, and the
# tracker's own summary line (time per frame).
# Usage: bench/video_track.sh [BUILD_DIR [OUT_DIR [-- TRACK_OPTIONS...]]]
#   OUT_DIR keeps the logs, overlays and estimated backgrounds (default: a temporary
#   directory, removed). With TRACK_OPTIONS, one run per size with them; without, every
#   setting below (no background, and the background estimated from the take itself,
#   `--background take`, alone and with the drift options it makes usable, and tracked with
#   this dancer's skeleton solved first on frames 0:15 or 0:50, `--solve A:B`: mocap solve
#   --chain with the same box and background, and with the take's background registered
#   frame by frame, `--align-background`), then a table. Then the taiji clip (a camera that
#   shifts by 1-5 px, no keypoints) with `--background take`, without and with
#   `--align-background`: frames lost, the model's IoU with the foreground, the shifts.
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
if [ $# -gt 0 ]; then
	settings=("$*")
else
	settings=("" "--reference 3" "--background take" "--background take --reference 3"
		  "--background take --reference 3 --reference-bank 8" "--background take --limb-search"
		  "--background take --reference 3 --reference-bank 8 --limb-search"
		  "--background take --solve 0:15" "--background take --solve 0:50"
		  "--background take --align-background")
fi
echo "load: $(cut -d' ' -f1-3 /proc/loadavg); $(nproc) cores; $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2)"
skel=$data/bvh/cmu_131_01_mj_start-walk-stop.bvh
kp=$data/video/reference_keypoints/pose_squats.full.json
table=$out/table.txt
: >"$table"
for size in 320x240:127,31,190,190 640x480:254,62,380,380; do
	dims=${size%%:*}
	box=${size#*:}
	w=${dims%x*}
	clip=$out/squats_$dims.y4m
	[ -s "$clip" ] || xz -dc "$data/video/squats_5fps_${dims}_gray.y4m.xz" >"$clip"
	i=0
	for s in "${settings[@]}"; do
		tag=${dims}_$i
		i=$((i + 1))
		extra=()
		case " $s " in *" --background take "*) extra=(--save-background "$out/background_$tag.y4m") ;; esac
		echo "== squats $dims, --init-box $box $s"
		opts=$s
		case " $s " in
		*" --solve "*)
			# bench-only: "--solve A:B" first solves this dancer's skeleton on frames A:B
			# (mocap solve --chain with the same background and box), then tracks with it
			range=${s##*--solve }
			range=${range%% *}
			opts=${s/--solve $range/}
			# shellcheck disable=SC2086 # the setting is a list of options
			"$build/mocap" solve "$clip" --init-bvh "$skel" --init-frame 0 --init-box "$box" --frames "$range" \
				--chain $opts -o "$out/solved_$tag.bvh" --report "$out/solved_$tag.json" 2>&1 |
				tee "$out/solve_$tag.txt"
			opts="$opts --skeleton $out/solved_$tag.bvh"
			;;
		esac
		# shellcheck disable=SC2086 # the setting is a list of options
		"$build/mocap" track "$clip" --init "$skel" --init-frame 0 --init-box "$box" \
			-o "$out/take_$tag.bvh" --log "$out/track_$tag.jsonl" --overlay "$out/overlay_$tag.y4m" \
			"${extra[@]}" $opts 2>&1 | tee "$out/stderr_$tag.txt"
		python3 "$root/bench/lib/keypoints.py" "$out/track_$tag.jsonl" "$out/take_$tag.bvh" "$kp" "$w" |
			tee "$out/score_$tag.txt"
		ms=$(grep -o '[0-9.]* ms/frame -' "$out/stderr_$tag.txt" | cut -d' ' -f1)
		printf '%s\t%s\t%s\t%s\n' "$dims" "${s:-defaults}" \
			"$(awk '/all joints/ {print $3 " (still " $5 ")"}' "$out/score_$tag.txt")" \
			"$(head -1 "$out/score_$tag.txt" | grep -o '[0-9]* lost'), ${ms:-?} ms/frame" >>"$table"
	done
done
# Taiji: no keypoints, so the log's IoU of the model with the foreground, the frames lost and
# the per-frame shift of the registration (the log's "shift") are what can be said.
if [ $# -eq 0 ]; then
	for size in 320x240:128,28,200,232 640x480:256,56,400,464; do
		dims=${size%%:*}
		box=${size#*:}
		clip=$out/taiji_$dims.y4m
		[ -s "$clip" ] || xz -dc "$data/video/taiji_${dims}_gray.y4m.xz" >"$clip"
		for s in "--background take" "--background take --align-background"; do
			tag=taiji_${dims}_${s##* }
			echo "== taiji $dims, --init-box $box $s"
			# shellcheck disable=SC2086 # the setting is a list of options
			"$build/mocap" track "$clip" --init "$skel" --init-frame 0 --init-box "$box" \
				-o "$out/take_$tag.bvh" --log "$out/track_$tag.jsonl" --overlay "$out/overlay_$tag.y4m" \
				--save-background "$out/background_$tag.y4m" $s 2>&1 | tee "$out/stderr_$tag.txt"
			ms=$(grep -o '[0-9.]* ms/frame -' "$out/stderr_$tag.txt" | cut -d' ' -f1)
			python3 - "$out/track_$tag.jsonl" "taiji $dims" "$s" "${ms:-?}" >>"$table" <<'PY'
import json, sys
log = [json.loads(l) for l in open(sys.argv[1])]
iou = [d["iou"] for d in log if "iou" in d]
lost = sum(1 for d in log if d.get("lost"))
sh = [d["shift"] for d in log if "shift" in d]
rng = (f", shift x {min(a for a, b in sh):.2f}..{max(a for a, b in sh):.2f} y "
       f"{min(b for a, b in sh):.2f}..{max(b for a, b in sh):.2f} px") if sh else ""
print(f"{sys.argv[2]}\t{sys.argv[3]}\tIoU mean {sum(iou) / len(iou):.2f} ({min(iou):.2f}-{max(iou):.2f})"
      f"\t{lost} lost, {sys.argv[4]} ms/frame{rng}")
PY
		done
	done
fi
echo "== summary: size, setting, mean px (still model) or IoU (taiji), lost frames, time"
column -t -s "$(printf '\t')" "$table" 2>/dev/null || cat "$table"
