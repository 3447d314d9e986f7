#!/bin/bash
# SPDX-License-Identifier: MIT
# mocapd's figures, on a rendered walk (640x480 at 30 fps, with its truth file, so the
# kinematic-chain stage tracks it) replayed in real time and looped:
#   1. latency from capture hand-off to pose available (track.jsonl "lat_us"), and how many
#      frames tracking kept at 30 fps;
#   2. CPU and memory (RSS) of the daemon over a long take (SOAK_S, default 600 s), sampled
#      every 10 s: memory must not grow;
#   3. time from `stop` of a 30 s take to its textured results and preview images, with the
#      process step's skeleton solve and re-track of the whole take inside.
# Usage: bench/daemon_soak.sh [BUILD_DIR]   (env: SOAK_S, TAKE_S, KEEP=1 keeps the work dir,
#   BODY_BACKGROUND=flat:90 for the drift control the bundled clip gets; the renders' level is 90;
#   SIZE=WxH instead of 640x480; SOLVE_FRAMES=0 for no solve and re-track after the takes;
#   RETRACK_THREADS=N for the re-track's segments, default the daemon's)
# Run it alone: it measures CPU, so the test suite in parallel would spoil the figures.
set -euo pipefail
build=${1:-build}
root=$(cd "$(dirname "$0")/.." && pwd)
soak=${SOAK_S:-600}
take_s=${TAKE_S:-30}
bvh=${MOCAP_DATA:-/work/shared/data}/bvh/cmu_07_01_walk.bvh
work=$(mktemp -d)
ctl() { "$build/mocapctl" --control "$work/control" "$@"; }
pid=
cleanup() { [ -n "$pid" ] && kill "$pid" 2>/dev/null; wait 2>/dev/null; [ -n "${KEEP:-}" ] || rm -rf "$work"; }
trap cleanup EXIT
cd "$root"
hz=$(getconf CLK_TCK)
wait_for() { local i; for ((i = 0; i < ${2:-300}; i++)); do eval "$1" && return 0; sleep 0.1; done; return 1; }
cpu_ticks() { awk '{print $14 + $15}' "/proc/$pid/stat"; }
rss_kb() { awk '/^VmRSS/ {print $2}' "/proc/$pid/status"; }

echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'); load $(cut -d' ' -f1-3 /proc/loadavg)"
size=${SIZE:-640x480}
"$build/mocap" render "$bvh" --size "$size" --fps 30 --view 30,5 --texture noise:0.5 --seed 7 \
	-o "$work/walk640.y4m" --truth "$work/walk640.truth.json" -q
frames=$(python3 -c 'import json, sys; print(len(json.load(open(sys.argv[1]))["frames"]))' "$work/walk640.truth.json")
echo "clip: $bvh rendered at $size, 30 fps, $frames frames, looped (each loop restarts the tracker from the truth)"

"$build/mocapd" --headless --takes "$work/takes" --control "$work/control" --config=/dev/null \
	--source "file:$work/walk640.y4m?realtime=1&loop=1" --max-size 640x480 ${BODY_BACKGROUND:+--body-background=$BODY_BACKGROUND} \
	${SOLVE_FRAMES:+--solve-frames=$SOLVE_FRAMES} ${RETRACK_THREADS:+--retrack-threads=$RETRACK_THREADS} \
	>"$work/mocapd.log" 2>&1 &
pid=$!
wait_for "ctl status >/dev/null 2>&1" || { cat "$work/mocapd.log"; exit 1; }
ctl status | grep -q '"tracking_stage":"kinematic-chain"' || { echo "body tracker not running: $(ctl status)"; exit 1; }

# Idle: capture runs, nothing is tracked or written.
sleep 2
c0=$(cpu_ticks); sleep 10; c1=$(cpu_ticks)
echo "idle (capture only): $(awk -v t=$((c1 - c0)) -v hz="$hz" 'BEGIN {printf "%.1f", 100 * t / hz / 10}') % of a core, RSS $(rss_kb) kB"

# ---- the soak
ctl start soak >/dev/null
t0=$(date +%s.%N); c0=$(cpu_ticks)
echo "soak: ${soak} s take, kinematic-chain stage + frames.y4m"
printf '  %6s %10s %8s %8s %8s\n' t_s rss_kB cpu_% tracked recorded
last_c=$c0; last_t=$t0
for ((s = 10; s <= soak; s += 10)); do
	sleep $(awk -v a="$t0" -v s="$s" -v n="$(date +%s.%N)" 'BEGIN {d = a + s - n; print (d > 0 ? d : 0)}')
	c=$(cpu_ticks); t=$(date +%s.%N)
	st=$(ctl status)
	printf '  %6d %10d %8.1f %8s %8s\n' "$s" "$(rss_kb)" \
		"$(awk -v dc=$((c - last_c)) -v dt="$(awk -v a="$last_t" -v b="$t" 'BEGIN {print b - a}')" -v hz="$hz" 'BEGIN {print 100 * dc / hz / dt}')" \
		"$(echo "$st" | sed 's/.*"take_frames":\([0-9]*\).*/\1/')" "$(echo "$st" | sed 's/.*"take_recorded":\([0-9]*\).*/\1/')"
	last_c=$c; last_t=$t
done
c1=$(cpu_ticks); t1=$(date +%s.%N)
ctl stop >/dev/null
echo "soak CPU: $(awk -v t=$((c1 - c0)) -v hz="$hz" -v d="$(awk -v a="$t0" -v b="$t1" 'BEGIN {print b - a}')" 'BEGIN {printf "%.1f", 100 * t / hz / d}') % of a core on average (the xz-free replay reader included; load now $(cut -d' ' -f1-3 /proc/loadavg))"
# The process step re-tracks the whole take (about as long as tracking it live took).
wait_for "[ -d $work/takes/soak ]" 36000 || { echo "soak take not published"; exit 1; }
wait_for "[ -f $work/takes/soak/meta.json ] && ! grep -q '\"retrack\": {\"pending\"' $work/takes/soak/meta.json" 36000
echo "RSS after the take: $(rss_kb) kB"
python3 - "$work/takes/soak" <<'PY'
import json, sys
d = sys.argv[1]
lines = [json.loads(l) for l in open(d + "/track.jsonl")][1:]
lat = sorted(l["pose"]["lat_us"] / 1000 for l in lines if "pose" in l)
meta = json.load(open(d + "/meta.json"))
q = lambda p: lat[min(len(lat) - 1, int(p * len(lat)))]
print("latency capture hand-off -> pose (ms): p50 %.1f  p90 %.1f  p99 %.1f  max %.1f  (%d poses)"
      % (q(0.5), q(0.9), q(0.99), lat[-1], len(lat)))
print("frames: %d recorded, %d tracked, %d dropped by tracking (ring full), %d gaps (loops)"
      % (meta["frames_recorded"], meta["frames"], meta["dropped"], meta["gaps"]))
p = meta["steps"]["process"]
print("process step: %.0f ms: %s (solve %s, re-track %.0f ms)" % (p["ms"], p["result"].split(";")[0],
      p["solve"].get("ms", p["solve"]), p["retrack"].get("ms", 0)))
PY
rm -f "$work/takes/soak/frames.y4m"

# ---- stop -> textured preview for a take of TAKE_S seconds
ctl start short >/dev/null
sleep "$take_s"
ts=$(date +%s%N)
ctl stop >/dev/null
wait_for "[ -d $work/takes/short ]" 6000
tp=$(date +%s%N)
# Published with the live take.bvh; the solve and re-track then replace it in place. The
# waits grep (a python3 start every 0.1 s took a share of a core from the re-track).
wait_for "[ -f $work/takes/short/meta.json ] && ! grep -q '\"retrack\": {\"pending\"' $work/takes/short/meta.json" 36000
tr=$(date +%s%N)
# The texture step is done when meta.json records it (P results, fewer when the take
# offers fewer distinct paths).
wait_for "grep -q '\"texture\": {\"ms\"' $work/takes/short/meta.json" 6000
tt=$(date +%s%N)
wait_for "grep -q '\"preview\": {\"ms\"' $work/takes/short/meta.json" 6000 || { echo "no preview"; cat "$work/takes/short/meta.json"; exit 1; }
tv=$(date +%s%N)
python3 - "$work/takes/short" "$ts" "$tp" "$tt" "$tv" "$tr" <<'PY'
import json, sys
d, ts, tp, tt, tv, tr = sys.argv[1], *map(int, sys.argv[2:])
m = json.load(open(d + "/meta.json"))
print("%.0f s take (%d frames): stop -> published with the live take.bvh %.2f s, -> solved and "
      "re-tracked take.bvh %.2f s, -> textured %.2f s, -> preview images %.2f s (inside: process "
      "%.0f ms, texture %.0f ms, preview %.0f ms)"
      % (m["duration_s"], m["frames"], (tp - ts) / 1e9, (tr - ts) / 1e9, (tt - ts) / 1e9, (tv - ts) / 1e9,
         m["steps"]["process"]["ms"], m["texture"]["ms"], m["texture"]["preview"]["ms"]))
p = m["steps"]["process"]
print("process: take.bvh from %s; solve %s; re-track %s" % (p["from"], json.dumps(p["solve"]), json.dumps(p["retrack"])))
PY
echo "load at the end: $(cut -d' ' -f1-3 /proc/loadavg)"
