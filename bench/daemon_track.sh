#!/bin/bash
# SPDX-License-Identifier: MIT
# The daemon's live body track on the bundled clip against its truth: for each
# body_background given, REPS takes of the clip played once in real time (2 s, the tracker
# restarting from the truth when it starts again), each with the mean / p95 2D joint error
# of its tracked poses (visible joints, start frames excluded), the tracking thread's CPU
# time per tracked frame (from /proc) and the frames the tracking ring dropped.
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
		python3 - "$tmp/takes/$name/track.jsonl" "$truth" "$bg" "$((t1 - t0))" "$(getconf CLK_TCK)" <<'EOF'
import json, math, sys
lines = [json.loads(l) for l in open(sys.argv[1])][1:]
truth = json.load(open(sys.argv[2]))
bg, ticks, hz = sys.argv[3], int(sys.argv[4]), int(sys.argv[5])
def rot(axis, deg):
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return {"X": [[1, 0, 0], [0, c, -s], [0, s, c]], "Y": [[c, 0, s], [0, 1, 0], [-s, 0, c]],
            "Z": [[c, -s, 0], [s, c, 0], [0, 0, 1]]}[axis]
def mul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]
def mv(a, v):
    return [sum(a[i][k] * v[k] for k in range(3)) for i in range(3)]
cam = truth["camera"]
R = [cam["R"][0:3], cam["R"][3:6], cam["R"][6:9]]
def uv_of(ch):
    world, k = [], 0
    for j in truth["joints"]:
        t, r = list(j["offset"]), [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
        for c in j["channels"]:
            if c.endswith("position"):
                t["XYZ".index(c[0])] += ch[k]
            else:
                r = mul(r, rot(c[0], ch[k]))
            k += 1
        if j["parent"] >= 0:
            pr, pt = world[j["parent"]]
            t, r = [a + b for a, b in zip(mv(pr, t), pt)], mul(pr, r)
        world.append((r, t))
    return [[cam["principal_px"][0] + cam["scale_px"] * q[0], cam["principal_px"][1] + cam["scale_px"] * q[1]]
            for q in (mv(R, [a - b for a, b in zip(t, cam["position"])]) for r, t in world)]
errs, n, lost, rec, drop = [], 0, 0, 0, 0
for l in lines:
    drop += l["dropped"]
    p = l.get("pose")
    if not p or p["status"] == "start":
        continue
    n += 1
    lost += p.get("lost", False)
    rec += p.get("recovered", False)
    tf = truth["frames"][l["seq"] % len(truth["frames"])]
    errs += [math.dist(a, b) for a, b, v in zip(uv_of(p["ch"]), tf["uv"], tf["visible"]) if v]
errs.sort()
print(f"background {bg}: {n} tracked poses, 2D error mean {sum(errs) / len(errs):.2f} px, p95 "
      f"{errs[int(0.95 * len(errs))]:.1f} px, lost {lost}, recovered {rec}; tracking thread "
      f"{1e3 * ticks / hz / max(n, 1):.1f} ms CPU per frame")
EOF
	done
done
echo "load: $(cut -d' ' -f1-3 /proc/loadavg)"
