#!/bin/bash
# SPDX-License-Identifier: MIT
# mocap solve: help, the planar hop fixture solved from a prior skeleton 20 % off (the BVH
# skeleton and report written, the tail tip moved towards the truth), and errors that name the
# problem, exit non-zero and leave an existing output untouched.
set -u
fail() { echo "FAIL: $*"; exit 1; }
fx=$MOCAP_ROOT/tests/fixtures
command -v xz >/dev/null || { echo "SKIP: no xz"; exit 77; }
t=$TMPDIR
xz -dc "$fx/planar_hop_320x240.y4m.xz" > "$t/hop.y4m" || fail "xz"
cam=$fx/planar_hop_320x240.truth.json
# the prior: every OFFSET below the root alternately 20 % long and short
awk '/OFFSET/ { if (n++ > 0) { f = (s++ % 2) ? 0.8 : 1.2
	printf "%sOFFSET %g %g %g\n", substr($0, 1, index($0, "OFFSET") - 1), $2 * f, $3 * f, $4 * f; next } }
	{ print }' "$fx/planar_hop.bvh" > "$t/prior.bvh"

"$MOCAP" solve --help | grep -q "mocap solve F.y4m" || fail "solve --help"
"$MOCAP" --help | grep -q "solve" || fail "mocap --help lists solve"

# --joint-margin 0.1: the fixture's figure is small (320x240) and motion-blurred, and the
# default 0.3 leaves the tail tip too few pixels to follow
"$MOCAP" solve "$t/hop.y4m" --init-bvh "$t/prior.bvh" --init-frame 20 --frames 20:30 --camera "$cam" \
	--shape "$fx/planar_hop.shape" --joint-margin 0.1 -o "$t/skel.bvh" --report "$t/report.json" -q \
	|| fail "solve the hop"
"$MOCAP" bvh info "$t/skel.bvh" | grep -q "frames:    1" || fail "skeleton frames: $("$MOCAP" bvh info "$t/skel.bvh")"
# the writer's safe form gives every joint 3 rotation channels; the hierarchy is the prior's
"$MOCAP" bvh info "$t/skel.bvh" | grep -q "joints:    10 (1 root: Pelvis), 4 End Sites" || fail "skeleton joints"
grep -q '"format":"mocap-solve-report"' "$t/report.json" || fail "report format"
grep -q '"name":"TailTip","status":"solved"' "$t/report.json" || fail "tail tip not solved: $(cat "$t/report.json")"
if command -v python3 >/dev/null; then
	# Measured: the tail tip 2.2 px from the truth at frame 20 (prior 6.5 px); 3.5 px fails a
	# solve that did not move it or moved it the wrong way. Unsolved joints keep the prior's
	# place exactly.
	python3 - "$t/report.json" "$cam" <<'PY' || fail "solved joints far from the truth"
import json, math, sys
r = json.load(open(sys.argv[1]))
uv = json.load(open(sys.argv[2]))["frames"][20]["uv"]
solved = 0
for k, j in enumerate(r["joints"]):
    e, e0 = math.dist(j["uv"], uv[k]), math.dist(j["prior_uv"], uv[k])
    if j["status"] == "solved":
        solved += 1
    elif j["uv"] != j["prior_uv"]:
        sys.exit(f"{j['name']}: {j['status']} but moved")
    if j["name"] == "TailTip" and not e < 3.5:
        sys.exit(f"tail tip {e:.2f} px from the truth (prior {e0:.2f})")
if solved < 2:
    sys.exit(f"{solved} joints solved")
PY
fi

# --chain: the same prior through the kinematic chain (the bone-length search on the
# tracker's silhouette fit, flat background 90: the renders'). Measured with the defaults (4
# sweeps, 3 at half size: 160x120 here): 9 of 14 joints solved, the tracker's mean IoU over
# the frames 0.587 -> 0.612, 84 tracking runs (62 at half size), 2.3 s; with every sweep at full
# size (3 sweeps, the old default) 7 joints, 0.587 -> 0.627, 62 runs, 3.7 s;
# the bones come out mixed on this small planar figure (head 20 % -> 6.5 % off, the tail 20 %
# -> 56 %: docs/skeleton_solve.md has the CMU figures). Checked: the report's fit rose (the
# search keeps only gains), a joint solved, the unsolved ones keep the prior's offset
# exactly, and the BVH has the prior's hierarchy.
"$MOCAP" solve "$t/hop.y4m" --init-bvh "$t/prior.bvh" --init-frame 20 --frames 20:30 --camera "$cam" \
	--shape "$fx/planar_hop.shape" --chain --background flat:90 -o "$t/chain.bvh" --report "$t/chain.json" -q \
	|| fail "solve the hop through the chain"
"$MOCAP" bvh info "$t/chain.bvh" | grep -q "joints:    10 (1 root: Pelvis), 4 End Sites" || fail "chain skeleton joints"
if command -v python3 >/dev/null; then
	python3 - "$t/chain.json" <<'PY' || fail "chain report"
import json, sys
r = json.load(open(sys.argv[1]))
assert r["model"] == "chain" and r["method"] == "search", (r["model"], r["method"])
f = r["fit"]
assert f["measure"] == "mean_iou" and f["solved"] > f["prior"] and f["tracking_runs"] > 0, f
# the default search: its first 3 of 4 sweeps on the half-size frames, the last at full size
assert 0 < f["tracking_runs_half_size"] < f["tracking_runs"], f
solved = [j for j in r["joints"] if j["status"] == "solved"]
assert solved, "no joint solved"
# every joint with one child bone has a bend axis (a unit vector) and the bend it saw
bends = [j for j in r["joints"] if j["bend_deg"] > 0]
assert bends and all(abs(sum(x * x for x in j["bend_axis"]) - 1) < 1e-6 for j in bends), bends
for j in r["joints"]:
    if j["status"] != "solved":
        assert j["offset"] == j["prior_offset"], j
PY
fi
# every sweep at full size (--coarse 0), 2 sweeps: no run at half size, the fit still rises
"$MOCAP" solve "$t/hop.y4m" --init-bvh "$t/prior.bvh" --init-frame 20 --frames 20:30 --camera "$cam" \
	--shape "$fx/planar_hop.shape" --chain --sweeps 2 --coarse 0 --background flat:90 -o "$t/chain0.bvh" \
	--report "$t/chain0.json" -q || fail "solve the hop through the chain at full size"
if command -v python3 >/dev/null; then
	python3 - "$t/chain0.json" <<'PY' || fail "full-size chain report"
import json, sys
f = json.load(open(sys.argv[1]))["fit"]
assert f["tracking_runs_half_size"] == 0 and f["tracking_runs"] > 0 and f["solved"] > f["prior"], f
PY
fi
for bad in "--sweeps 0" "--sweeps 2 --coarse 3" "--coarse -1"; do
	# shellcheck disable=SC2086 # the options are split on purpose
	"$MOCAP" solve "$t/hop.y4m" --init-bvh "$t/prior.bvh" --camera "$cam" --chain $bad -o "$t/keep.bvh" \
		2> "$t/err"
	[ $? = 2 ] && [ "$(wc -l < "$t/err")" = 1 ] || fail "$bad: usage error: $(cat "$t/err")"
done
"$MOCAP" solve "$t/hop.y4m" --init-bvh "$t/prior.bvh" --camera "$cam" --chain=rows --sweeps 2 -o "$t/keep.bvh" \
	2> "$t/err"
[ $? = 2 ] && grep -q -- "--sweeps" "$t/err" || fail "--sweeps with --chain=rows: $(cat "$t/err")"
"$MOCAP" solve "$t/hop.y4m" --init-bvh "$t/prior.bvh" --camera "$cam" --background flat:90 -o "$t/keep.bvh" 2>/dev/null
[ $? = 2 ] || fail "--background without --chain: usage error"
"$MOCAP" solve "$t/hop.y4m" --init-bvh "$t/prior.bvh" --camera "$cam" --chain=bogus -o "$t/keep.bvh" 2> "$t/err"
[ $? = 2 ] && grep -q -- "--chain=bogus" "$t/err" || fail "--chain=bogus: $(cat "$t/err")"
"$MOCAP" solve "$t/hop.y4m" --init-bvh "$t/prior.bvh" --camera "$cam" --chain --background flat:300 -o "$t/keep.bvh" \
	2>/dev/null
[ $? = 2 ] || fail "--background flat:300: usage error"

# Real video (no camera file, no empty frames): the camera from a hand-given box and the
# background estimated from the take itself, the first 12 frames of the treadmill clip.
# Measured: 5 joints solved, the tracker's mean IoU 0.528 -> 0.553, 100 tracking runs (73 at
# half size), 4.2 s. Checked: the fit is an IoU and rose, and mocap track takes the skeleton.
clip12=$MOCAP_DATA/video/treadmill_teenage-hooligan_320x240_gray_first12.y4m
skel131=$MOCAP_DATA/bvh/cmu_131_01_mj_start-walk-stop.bvh
if [ -f "$clip12" ] && [ -f "$skel131" ]; then
	"$MOCAP" solve "$clip12" --init-bvh "$skel131" --init-box 107,10,232,239 --frames 0:12 --chain \
		--background take -o "$t/tm.bvh" --report "$t/tm.json" 2> "$t/tm.err" \
		|| fail "solve the treadmill excerpt: $(cat "$t/tm.err")"
	grep -q "background from 12 of the take's 12 frames" "$t/tm.err" || fail "take background line: $(cat "$t/tm.err")"
	if command -v python3 >/dev/null; then
		python3 - "$t/tm.json" <<'PY' || fail "real-video chain report"
import json, sys
f = json.load(open(sys.argv[1]))["fit"]
assert f["measure"] == "mean_iou" and f["solved"] > f["prior"] and f["tracking_runs_half_size"] > 0, f
PY
	fi
	"$MOCAP" track "$clip12" --init "$skel131" --init-box 107,10,232,239 --background take --skeleton "$t/tm.bvh" \
		-o "$t/tm-track.bvh" -q 2> "$t/tm.err" || fail "track with the skeleton solved on real video: $(cat "$t/tm.err")"
	"$MOCAP" solve "$clip12" --init-bvh "$skel131" --init-box 107,10,232,239 --camera "$cam" --chain -o "$t/keep.bvh" \
		2> "$t/err"
	[ $? = 2 ] && grep -q -- "--init-box" "$t/err" || fail "--init-box with --camera: $(cat "$t/err")"
	"$MOCAP" solve "$clip12" --init-bvh "$skel131" --init-box 107,10,232,239 --background take -o "$t/keep.bvh" \
		2> "$t/err"
	[ $? = 2 ] && grep -q -- "--chain" "$t/err" || fail "--background take without --chain: $(cat "$t/err")"
	"$MOCAP" solve "$clip12" --init-bvh "$skel131" --init-box 107,10,2,3 --chain -o "$t/keep.bvh" 2> "$t/err"
	[ $? = 2 ] && grep -q -- "--init-box 107,10,2,3" "$t/err" || fail "bad --init-box: $(cat "$t/err")"
else
	echo "skip: real video (no shared data)"
fi

# errors: exit non-zero, say what is wrong, keep an existing output
echo keep > "$t/keep.bvh"
"$MOCAP" solve "$t/hop.y4m" --init-bvh "$t/prior.bvh" --camera "$cam" --frames 5:6 -o "$t/keep.bvh" 2> "$t/err" \
	&& fail "--frames 5:6 accepted"
grep -q -- "--frames 5:6" "$t/err" || fail "frames error: $(cat "$t/err")"
"$MOCAP" solve "$t/hop.y4m" --init-bvh "$t/missing.bvh" --camera "$cam" -o "$t/keep.bvh" 2> "$t/err" \
	&& fail "missing prior accepted"
grep -q "missing.bvh" "$t/err" || fail "missing prior error: $(cat "$t/err")"
"$MOCAP" solve "$t/hop.y4m" --init-bvh "$t/prior.bvh" --camera "$cam" --frames 85:95 -o "$t/keep.bvh" 2> "$t/err" \
	&& fail "frames past the end accepted"
grep -q "video ends" "$t/err" || fail "short video error: $(cat "$t/err")"
"$MOCAP" solve "$t/hop.y4m" --init-bvh "$t/prior.bvh" --camera "$cam" --calibrate 5 -o "$t/keep.bvh" 2>/dev/null
[ $? = 2 ] || fail "--calibrate with --camera: usage error"
"$MOCAP" solve "$t/hop.y4m" --init-bvh "$t/prior.bvh" -o "$t/keep.bvh" 2>/dev/null
[ $? = 2 ] || fail "no camera and no --calibrate: usage error"

# Kiosk start (--calibrate, as mocap track's test): 4 frames of the empty scene (every bone
# hidden but a speck; the renderer's flat background), then source frames 20..29 of the hop
# seen by the fixture's camera; no camera file: it is fitted to the silhouette of the prior
# (bones 20 % off) in the pose of --init-frame 20.
rcam="--eye -2.3116,43.4449,413.78 --look-at -2.3116,43.4449,0 --scale 1.41584 --size 320x240 --seed 3"
printf 'TailTip 0.001\n* 0\n' > "$t/empty.shape"
"$MOCAP" render "$fx/planar_hop.bvh" --shape "$t/empty.shape" --frames 0:4 $rcam -q -o "$t/empty4.y4m" \
	|| fail "render the empty scene"
"$MOCAP" render "$fx/planar_hop.bvh" --shape "$fx/planar_hop.shape" --texture noise:0.6 --frames 20:30 $rcam -q \
	-o "$t/hop10.y4m" --truth "$t/hop10.json" || fail "render the hop"
{ cat "$t/empty4.y4m"; tail -c +$(( $(head -n1 "$t/hop10.y4m" | wc -c) + 1 )) "$t/hop10.y4m"; } > "$t/calib.y4m"
"$MOCAP" solve "$t/calib.y4m" --calibrate 4 --init-bvh "$t/prior.bvh" --init-frame 20 --shape "$fx/planar_hop.shape" \
	--joint-margin 0.1 -o "$t/calib.bvh" --report "$t/calib.json" -q || fail "solve with --calibrate"
"$MOCAP" bvh info "$t/calib.bvh" | grep -q "frames:    1" || fail "calibrated skeleton frames"
if command -v python3 >/dev/null; then
	# Measured: the fitted scale 1.4068 px/unit against the render's 1.4158 (the prior's
	# capsules, bones 20 % off, set the body's box); 5 joints solved, each 0.5-2.4 px from
	# the truth against the prior's 3.2-4.5 (at most 0.53 of it). A camera not fitted (the
	# prior's 0.34 px placement lost) or a solve that does not move the joints fails.
	python3 - "$t/calib.json" "$t/hop10.json" <<'PY' || fail "solve with --calibrate: $(cat "$t/calib.json")"
import json, math, sys
r = json.load(open(sys.argv[1]))
uv = json.load(open(sys.argv[2]))["frames"][0]["uv"]
assert r["calibrate"] == 4, r["calibrate"]
s = r["camera"]["scale"]
if not abs(s / 1.41584 - 1) < 0.02:
    sys.exit(f"fitted scale {s}")
solved = 0
for k, j in enumerate(r["joints"]):
    if j["status"] != "solved":
        continue
    solved += 1
    e, e0 = math.dist(j["uv"], uv[k]), math.dist(j["prior_uv"], uv[k])
    if not e < 0.75 * e0:
        sys.exit(f"{j['name']}: {e:.2f} px from the truth, the prior {e0:.2f}")
if solved < 4:
    sys.exit(f"{solved} joints solved")
PY
fi
# --refine 10: the Gauss-Newton refinement on the same kiosk start. Measured: all 5 joints
# refined (cost 10-41 -> 9.8-37), moved 0.7-2.0 px, now 0.37-2.07 px from the truth (tail tip
# 2.39 -> 0.37, tail 0.50 -> 1.31); 2.5 px fails a refinement that runs away.
"$MOCAP" solve "$t/calib.y4m" --calibrate 4 --init-bvh "$t/prior.bvh" --init-frame 20 --shape "$fx/planar_hop.shape" \
	--joint-margin 0.1 --refine 10 -o "$t/refined.bvh" --report "$t/refined.json" -q || fail "solve with --refine"
if command -v python3 >/dev/null; then
	python3 - "$t/refined.json" "$t/hop10.json" <<'PY' || fail "solve with --refine: $(cat "$t/refined.json")"
import json, math, sys
r = json.load(open(sys.argv[1]))
uv = json.load(open(sys.argv[2]))["frames"][0]["uv"]
assert r["refine"] == 10, r["refine"]
refined = 0
for k, j in enumerate(r["joints"]):
    if j["status"] != "solved":
        assert j["refine_shift"] == 0, j
        continue
    if j["refine_shift"] > 0:
        refined += 1
        c0, c1 = j["refine_cost"]
        if not c1 < c0:
            sys.exit(f"{j['name']}: kept a refinement whose cost rose ({c0} -> {c1})")
    e = math.dist(j["uv"], uv[k])
    if not e < 2.5:
        sys.exit(f"{j['name']}: {e:.2f} px from the truth after the refinement")
if refined < 2:
    sys.exit(f"{refined} joints refined")
PY
fi
"$MOCAP" solve "$t/calib.y4m" --calibrate 4 --init-bvh "$t/prior.bvh" --refine -1 -o "$t/keep.bvh" 2>/dev/null
[ $? = 2 ] || fail "--refine -1: usage error"
out=$("$MOCAP" solve "$t/empty4.y4m" --calibrate 2 --init-bvh "$t/prior.bvh" --frames 0:2 -o "$t/keep.bvh" 2>&1)
[ $? = 2 ] || fail "--frames 0:2 with --calibrate: usage error ($out)"
out=$("$MOCAP" solve "$t/empty4.y4m" --calibrate 1 --init-bvh "$t/prior.bvh" --frames 0:3 -o "$t/keep.bvh" 2>&1) \
	&& fail "empty dancer accepted"
echo "$out" | grep -q "no dancer" || fail "no dancer message: $out"
out=$("$MOCAP" solve "$t/calib.y4m" --calibrate 4 --init-bvh "$t/prior.bvh" --frames 5:15 -o "$t/keep.bvh" 2>&1) \
	&& fail "--calibrate past the end accepted"
echo "$out" | grep -q "video ends" || fail "calibrate short video message: $out"

if command -v python3 >/dev/null; then
# mocap track --skeleton: the solved offsets, copied by name into the prior (--init), drive
# the track. Frames 20..29 of the fixture (the solve's frames), started from the truth's
# frame 20: the start line of the log is the solved skeleton at that pose, so every solved
# joint sits where the solve put it (to the report's 3 decimals), and the take carries its offsets.
python3 - "$t/hop.y4m" "$t/hop20.y4m" <<'PY' || fail "cut the video"
import sys
data = open(sys.argv[1], "rb").read()
head, pos = data[:data.index(b"\n")], data.index(b"\n") + 1
f = {t[0]: t[1:] for t in head.decode().split()[1:]}
size = int(f["W"]) * int(f["H"])  # Cmono: luma only
assert f["C"].startswith("mono"), head
frames = []
while pos < len(data):
    pos = data.index(b"\n", pos) + 1
    frames.append(data[pos:pos + size])
    pos += size
open(sys.argv[2], "wb").write(head + b"\n" + b"".join(b"FRAME\n" + x for x in frames[20:30]))
PY
"$MOCAP" track "$t/hop20.y4m" --init "$t/prior.bvh" --skeleton "$t/skel.bvh" --truth "$cam" --init-frame 20 \
	--shape "$fx/planar_hop.shape" -o "$t/take.bvh" --log "$t/track.jsonl" -q || fail "track --skeleton"
"$MOCAP" bvh info "$t/take.bvh" | grep -q "frames:    10" || fail "take frames: $("$MOCAP" bvh info "$t/take.bvh")"
python3 - "$t/report.json" "$t/track.jsonl" "$t/take.bvh" "$t/skel.bvh" "$t/prior.bvh" <<'PY' || fail "track --skeleton"
import json, math, sys
r = json.load(open(sys.argv[1]))
start = json.loads(open(sys.argv[2]).readline())
def offsets(path):
    return [[float(x) for x in l.split()[1:4]] for l in open(path) if l.strip().startswith("OFFSET")]
take, skel, prior = offsets(sys.argv[3]), offsets(sys.argv[4]), offsets(sys.argv[5])
# same hierarchy, same order: the writer keeps the joints' order
if len(take) != len(skel) or any(math.dist(a, b) > 1e-6 for a, b in zip(take, skel)):
    sys.exit(f"take offsets {take} not the solved {skel}")
if all(math.dist(a, b) < 1e-6 for a, b in zip(take, prior)):
    sys.exit("take offsets are the prior's")
# (an unsolved joint's report holds the prior's place, but it rides along with its parent)
for k, j in enumerate(r["joints"]):
    if j["status"] == "solved" and math.dist(start["uv"][k], j["uv"]) > 2e-3:
        sys.exit(f"{j['name']}: starts at {start['uv'][k]}, solved at {j['uv']}")
PY
# a skeleton of another hierarchy is refused, naming the file and the joint
sed 's/Knee/Kneecap/' "$t/skel.bvh" > "$t/other.bvh"
"$MOCAP" track "$t/hop20.y4m" --init "$t/prior.bvh" --skeleton "$t/other.bvh" --truth "$cam" --init-frame 20 \
	-o "$t/keep.bvh" -q 2> "$t/err" && fail "another hierarchy accepted"
grep -q "other.bvh: no joint Knee" "$t/err" || fail "hierarchy error: $(cat "$t/err")"
"$MOCAP" track "$t/hop20.y4m" --init "$t/prior.bvh" --skeleton "$t/missing.bvh" --truth "$cam" --init-frame 20 \
	-o "$t/keep.bvh" -q 2> "$t/err" && fail "missing skeleton accepted"
grep -q "missing.bvh" "$t/err" || fail "missing skeleton error: $(cat "$t/err")"
fi
[ "$(cat "$t/keep.bvh")" = keep ] || fail "an existing output was touched"
echo "ok"
exit 0
