#!/bin/bash
# SPDX-License-Identifier: MIT
# make run: the appliance's main job on its bundled default, headless, as far as the
# modules go today:
#   1. mocapd records a take from the bundled replay clip (a synthetic render of real
#      CMU mocap, tests/fixtures/), exactly as a kiosk records from its webcam;
#   2. mocapd's kinematic-chain stage tracks the body live as it records (track.jsonl),
#      started from the clip's known pose (its truth file: automatic initialization and
#      the skeleton solver have not been built yet), and the process step writes take.bvh;
#   3. mocapd textures the shipped keyframed sketch with the take (textured-1..P.bvh);
#   4. mocapd renders the preview, sketch beside enhanced take, to preview-1..3.png.
# Everything lands in takes/<name>/ (MOCAP_TAKES overrides the folder).
# Usage: scripts/run.sh BUILD_DIR
set -euo pipefail
build=${1:-build}
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
takes=${MOCAP_TAKES:-$root/takes}
clip=tests/fixtures/walk_cmu07_320x240.y4m.xz
name=run-$(date +%Y%m%d-%H%M%S)
take=$takes/$name
rt=$(mktemp -d)
ctl=$rt/control
ctlcmd() { "$build/mocapctl" --control "$ctl" "$@"; }
say() { printf 'run: %s\n' "$*"; }

mkdir -p "$takes"
# The clip played once from its first frame, so the take's frame numbers are the clip's;
# its render's background is flat grey 90, the body tracker's drift control uses it.
"$build/mocapd" --headless --takes "$takes" --control "$ctl" --source "file:$root/$clip?realtime=1" \
	--body-background=flat:90 --paths=3 >"$rt/mocapd.log" 2>&1 &
pid=$!
trap 'kill "$pid" 2>/dev/null || true; wait "$pid" 2>/dev/null || true; rm -rf "$rt"' EXIT
for _ in $(seq 100); do
	[ -S "$ctl" ] && break
	kill -0 "$pid" 2>/dev/null || { cat "$rt/mocapd.log" >&2; say "mocapd did not start"; exit 1; }
	sleep 0.05
done
say "mocapd up: $(grep -m1 'source:' "$rt/mocapd.log" | sed 's/^<[0-9]>//')"
say "tracking: $(grep -m1 'tracking:' "$rt/mocapd.log" | sed 's/^<[0-9]>mocapd: tracking: //')"
ctlcmd start "$name" >/dev/null
say "recording and tracking take $name from the bundled clip (1.5 s)"
sleep 1.5
ctlcmd stop
for _ in $(seq 200); do
	[ -d "$take" ] && break
	sleep 0.05
done
[ -d "$take" ] || { say "the take was not published"; exit 1; }
[ -f "$take/take.bvh" ] || { say "no take.bvh:"; cat "$take/meta.json"; exit 1; }
say "process: $(sed -n 's/.*"process": {[^}]*"result": "\([^"]*\)".*/\1/p' "$take/meta.json")"

# mocapd textures a take with the shipped sketch as soon as its take.bvh is written.
say "texturing the shipped sketch with the take"
for _ in $(seq 600); do
	grep -q '"texture"' "$take/meta.json" 2>/dev/null && ls "$take"/textured-1.bvh >/dev/null 2>&1 && break
	sleep 0.1
done
[ -f "$take/textured-1.bvh" ] || { say "texturing produced nothing:"; cat "$take/meta.json"; exit 1; }

say "preview images (sketch, blue; enhanced take, purple)"
for _ in $(seq 600); do
	grep -q '"texture": {.*"preview": {' "$take/meta.json" 2>/dev/null && break
	sleep 0.1
done
[ -f "$take/preview-2.png" ] || { say "no preview images:"; cat "$take/meta.json"; exit 1; }

say "done: $take"
ls -l "$take" | sed 's/^/    /'
