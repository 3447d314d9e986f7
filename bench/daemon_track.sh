#!/bin/bash
# SPDX-License-Identifier: MIT
# The daemon's live body track on the bundled clip against its truth: for each
# body_background given, REPS takes of the clip played once in real time (2 s, the tracker
# restarting from the truth when it starts again), each with the mean / p95 2D joint error
# of its tracked poses (visible joints, start frames excluded), the tracking thread's CPU
# time per tracked frame (from /proc) and the frames the tracking ring dropped; then the
# process step: joints solved and the re-track's 2D error on the solved skeleton
# (tests/lib/truth2d.py computes the truth's 2D joints for both).
# Run alone (it measures CPU). Usage: bench/daemon_track.sh [BUILD_DIR [REPS [BG...]]]
#   default: build 3 none flat:90; BG "-" runs a daemon without the flag (an older build).
set -eu
build=${1:-build}
reps=${2:-3}
shift 2 2>/dev/null || shift $#
bgs=("${@:-none}")
[ $# -gt 0 ] || bgs=(none flat:90)
root=$(cd "$(dirname "$0")/.." && pwd)
clip=$root/tests/fixtures/walk_cmu07_320x240.y4m.xz
truth=$root/tests/fixtures/walk_cmu07_320x240.truth.json
tmp=$(mktemp -d)
pid=
trap '[ -n "$pid" ] && kill "$pid" 2>/dev/null; rm -rf "$tmp"' EXIT
ctl() { "$build/mocapctl" --control "$tmp/c" "$@"; }
# CPU ticks of the daemon's tracking thread.
ticks() {
	for t in /proc/"$pid"/task/*; do
		if [ "$(cat "$t/comm")" = mocap-track ]; then awk '{print $14 + $15}' "$t/stat"; fi
	done
	return 0
}
echo "load: $(cut -d' ' -f1-3 /proc/loadavg); $(nproc) cores; $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2)"
for bg in "${bgs[@]}"; do
	for r in $(seq "$reps"); do
		name=t$r
		flag=()
		[ "$bg" = - ] || flag=(--body-background="$bg")
		rm -rf "$tmp/takes" "$tmp/c"
		"$build/mocapd" --takes "$tmp/takes" --control "$tmp/c" --headless --config=/dev/null \
			--preview-images=no --source "file:$clip?realtime=1" "${flag[@]}" >"$tmp/log" 2>&1 &
		pid=$!
		for _ in $(seq 100); do ctl status >/dev/null 2>&1 && break; sleep 0.05; done
		t0=$(ticks)
		ctl start "$name" >/dev/null
		sleep 2.4
		t1=$(ticks)
		ctl stop >/dev/null
		for _ in $(seq 200); do [ -e "$tmp/takes/$name/take.bvh" ] && break; sleep 0.05; done
		kill -TERM "$pid"
		wait "$pid" || true
		pid=
		python3 - "$tmp/takes/$name" "$truth" "$bg" "$((t1 - t0))" "$(getconf CLK_TCK)" "$root/tests/lib" <<'EOF'
import json, sys
d, bg, ticks, hz = sys.argv[1], sys.argv[3], int(sys.argv[4]), int(sys.argv[5])
sys.path.insert(0, sys.argv[6])
import truth2d
tr = truth2d.Truth(sys.argv[2])
r = truth2d.track_errors(tr, d + "/track.jsonl")
n = len([l for l in r["poses"] if l["pose"]["status"] != "start"])
print(f"background {bg}: live track {truth2d.summary(r)}, {r['dropped']} dropped; tracking thread "
      f"{1e3 * ticks / hz / max(n, 1):.1f} ms CPU per frame")
st = json.load(open(d + "/meta.json"))["steps"]["process"]
sv, rt = st["solve"], st["retrack"]
if st["from"] == "retrack.jsonl":
    re = truth2d.track_errors(tr, d + "/retrack.jsonl", truth2d.bvh_offsets(d + "/skeleton-solved.bvh"))
    print(f"  solve {sv['joints_solved']} joints ({sv['solved']}) in {sv['ms']:.0f} ms; re-track "
          f"{truth2d.summary(re)} in {rt['ms']:.0f} ms")
else:
    print(f"  take.bvh is the live track: solve {json.dumps(sv)}")
EOF
	done
done
echo "load: $(cut -d' ' -f1-3 /proc/loadavg)"
