#!/bin/bash
# SPDX-License-Identifier: MIT
# mocapd's process step after a take: the skeleton solved on the take's first frames
# (frames.y4m), the take re-tracked with the solved body, take.bvh made from that re-track
# on the solved skeleton (the live track kept as take-live.bvh, track.jsonl untouched), and
# meta.json recording each half (joints solved, times, the re-track's IoU / lost /
# recovered), the background and the live track's lost / recovered. On the planar hop
# clip the solver finds joints; where it cannot (a start pose far from the dancer's), where
# there are no frames (record_frames=no) or solving is off (solve_frames=0), take.bvh is
# the live track's and meta.json says why.
set -u
. "$MOCAP_ROOT/daemon/testlib.sh"
fx=$MOCAP_ROOT/tests/fixtures
hop=$fx/planar_hop_320x240.y4m.xz
walk=$fx/walk_cmu07_320x240.y4m.xz
[ -r "$hop" ] && [ -r "$walk" ] || { echo "SKIP: replay fixtures are not here"; exit 77; }

"$MOCAPD" --solve-frames=500 --config=/dev/null 2>/dev/null && fail "solve_frames=500 was accepted"
"$MOCAPD" --retrack-threads=0 --config=/dev/null 2>/dev/null && fail "retrack_threads=0 was accepted"
"$MOCAPD" --solve-method=svd --config=/dev/null 2>/dev/null && fail "solve_method=svd was accepted"

# take NAME SOURCE FLAGS...: one take of the clip played once from its first frame (2.4 s),
# published, then the daemon stopped.
# (TAKE_S, SRC_OPTS: a longer take of the clip looped.) The tracking ring is deep enough
# that a slow (sanitized) tracker drops no frame, so the live track holds every recorded
# frame and same_frames (below) finds them identical.
take() {
	local name=$1 src=$2
	shift 2
	daemon_start --source "file:$src?realtime=1${SRC_OPTS:-}" --preview-images=no --ring-frames=64 \
		--max-size=320x240 "$@"
	ctl start "$name" | grep -q "^ok started $name" || fail "start $name"
	sleep "${TAKE_S:-2.4}"
	ctl stop | grep -q "^ok stopped $name" || fail "stop $name"
	wait_for "[ -d $TAKES/$name ]" 600 || fail "$name was not published"
	kill -TERM "$PID"
	wait "$PID"
	PID=
}

# The hop from its exact skeleton three times: with retrack_always the re-track replaces
# take.bvh (the path the checks below follow), in one segment and in two (retrack_threads,
# 4.5 s of the 3 s clip looped: split at its gap); with the default it does only if it
# covers the silhouette about as well as the live track did (mean IoU, less 0.005), which
# is checked against the two IoUs either way (which one wins depends on the live track's
# timing). (A skeleton 20 % off solved in the plain build but not always under ASan, where
# the take starts at another clip frame.)
# The clip starts playing when the daemon does, the take when `start` arrives: on a loaded
# machine (or under ASan) that can be half a second later, and a hop that starts mid-jump
# from the clip's first pose finds no joint ("no joint could be solved"). That is the start
# pose, not the solver, so the take is made again (at most 3 times) until it starts in time.
# It is not the take-boundary race (both files now start on the same frame, and the solve
# starts on the first of them with that frame's truth pose either way): measured on 14 Dec,
# takes started at clip frames 3-63 solved 3-5 joints, except one starting at frame 49
# under ASan, which solved none (47 and 48-51 solved 3-5); where `start` lands is timing.
for attempt in 1 2 3; do
	take hop "$hop" --body-init="$fx/planar_hop.bvh" --body-background=flat:90 --retrack-always=yes \
		--retrack-threads=1
	grep -q "take hop: [0-9]* joints solved in" "$LOG" && break
	echo "hop, attempt $attempt: nothing solved from where the take started; again"
	[ "$attempt" = 3 ] && fail "the log does not report the solve (3 takes)"
	rm -rf "${TAKES:?}/hop"
done
TAKE_S=4.5 SRC_OPTS="&loop=1" take hop2 "$hop" --body-init="$fx/planar_hop.bvh" --body-background=flat:90 \
	--retrack-always=yes --retrack-threads=2
take hopexact "$hop" --body-init="$fx/planar_hop.bvh" --body-background=flat:90
# solve_method=chain: the bone-length search through the tracker's chain, on 10 frames
take hopchain "$hop" --body-init="$fx/planar_hop.bvh" --body-background=flat:90 --solve-method=chain \
	--solve-frames=10 --retrack-always=yes --retrack-threads=1
take rest "$walk" --body-init="$MOCAP_ROOT/data/cmu_skeleton.bvh" --body-camera="$fx/walk_cmu07_320x240.truth.json" \
	--body-background=flat:90
take noframes "$walk" --record-frames=no --body-background=flat:90
take off "$walk" --solve-frames=0 --body-background=flat:90

python3 - "$TAKES" "$fx" "$MOCAP_ROOT/tests/lib" <<'EOF' || fail "process step check"
import json, math, sys
takes, fx = sys.argv[1], sys.argv[2]
sys.path.insert(0, sys.argv[3])
import truth2d

def bvh(path):
    """(channel keys (joint, channel) in order, {joint: offset}, rows)."""
    head, motion = open(path).read().split("MOTION")
    keys, offs, stack, name = [], {}, [], None
    for l in head.splitlines():
        w = l.split()
        if not w:
            continue
        if w[0] in ("ROOT", "JOINT"):
            name = w[1]
        elif w[0] == "End":
            name = stack[-1] + "_End"
        elif w[0] == "{":
            stack.append(name)
        elif w[0] == "}":
            stack.pop()
        elif w[0] == "OFFSET":
            offs[stack[-1]] = [float(x) for x in w[1:4]]
        elif w[0] == "CHANNELS":
            keys += [(stack[-1], c) for c in w[2:]]
    rows = [[float(x) for x in l.split()] for l in motion.strip().splitlines()[2:]]
    assert rows and all(len(r) == len(keys) for r in rows), path
    return keys, offs, rows

def lines(path):
    return [json.loads(l) for l in open(path)]

def same_poses(bvh_path, skel_path, track_path):
    """take.bvh holds the poses of track_path (on skel_path's channels) at their
    timestamps' frames (the writer may add zero rotation channels: compared by name)."""
    keys, _, rows = bvh(bvh_path)
    skeys, _, _ = bvh(skel_path)
    ls = lines(track_path)
    fps = ls[0]["header"]["fps"] or 30
    poses = [l for l in ls[1:] if "pose" in l]
    t0, i = poses[0]["ts_ns"], -1
    col = {k: i for i, k in enumerate(keys)}
    for p in poses:
        # take_bvh.c: a pose goes to its timestamp's frame, or after the last one (a clip
        # that started again from 0 after its gap).
        i = max(i + 1, round((p["ts_ns"] - t0) / (1e9 / fps)))
        # %.6g in the lines, take.bvh its own rounding of them: 1e-3 for values under 1000.
        assert all(abs(rows[i][col[k]] - v) < 1e-3 for k, v in zip(skeys, p["pose"]["ch"])), (bvh_path, i)
    return len(poses)

# -- solved: the hop
d = f"{takes}/hop"
meta = json.load(open(f"{d}/meta.json"))
st = meta["steps"]["process"]
sv, rt = st["solve"], st["retrack"]
assert st["from"] == "retrack.jsonl" and "on the solved skeleton" in st["result"], st
# Measured: 5 of the hop's 14 joints (Tail, TailTip, Thigh, Knee, Ankle) from 30 frames,
# as mocap solve finds from the truth's pose; 3 is what skeleton_solve's own test asks.
assert sv["frames"] == 30 and sv["joints"] == 14 and sv["joints_solved"] >= 3 and sv["ms"] > 0, sv
assert sv["method"] == "planar", sv
solved = sv["solved"].split(",")
assert len(solved) == sv["joints_solved"], sv
_, live_off, _ = bvh(f"{d}/skeleton.bvh")
_, solved_off, _ = bvh(f"{d}/skeleton-solved.bvh")
_, take_off, _ = bvh(f"{d}/take.bvh")
# take.bvh is on the solved skeleton: every offset the solved one's, and a solved joint
# (its OFFSET moved, skel_planar_solve) is not where the configured skeleton had it.
assert all(max(abs(a - b) for a, b in zip(take_off[j], solved_off[j])) < 1e-6 for j in solved_off), "offsets"
assert any(max(abs(a - b) for a, b in zip(solved_off[j], live_off[j])) > 0.05 for j in solved), (solved_off, live_off)
n_re = same_poses(f"{d}/take.bvh", f"{d}/skeleton-solved.bvh", f"{d}/retrack.jsonl")
n_live = same_poses(f"{d}/take-live.bvh", f"{d}/skeleton.bvh", f"{d}/track.jsonl")
re, live = lines(f"{d}/retrack.jsonl"), lines(f"{d}/track.jsonl")
assert re[0]["header"]["background"] == live[0]["header"]["background"] == "flat:90", (re[0], live[0])
# Every recorded frame is tracked again: the live track's frames are frames.y4m's
# (same_frames below), so the re-track's lines are the live track's frames, one for one.
assert rt["poses"] == n_re == len(re) - 1 and rt["frames"] == n_re == meta["frames_recorded"], (rt, n_re, meta)
assert [l["ts_ns"] for l in re[1:]] == [l["ts_ns"] for l in live[1:]] or meta["frames_captured"] > meta["frames"], \
    "re-track and live track frames differ"
assert n_live == len(live) - 1 or meta["frames_captured"] > meta["frames"], (n_live, len(live))
rp = [l["pose"] for l in re[1:]]
ious = [p["iou"] for p in rp if "iou" in p]
assert abs(rt["mean_iou"] - sum(ious) / len(ious)) < 1e-3, rt
live_ious = [l["pose"]["iou"] for l in live[1:] if "iou" in l.get("pose", {})]
assert abs(rt["live_mean_iou"] - sum(live_ious) / len(live_ious)) < 1e-3, rt
assert rt["lost"] == sum(p["lost"] for p in rp if "iou" in p) and rt["recovered"] == sum(p.get("recovered", False) for p in rp), rt
assert rt["ms"] > 0, rt
lp = [l["pose"] for l in live[1:] if "pose" in l]
assert meta["live_track"] == {"lost": sum(p.get("lost", False) for p in lp),
                              "recovered": sum(p.get("recovered", False) for p in lp)}, meta["live_track"]
assert meta["background"] == {"body_background": "flat:90", "used": "flat:90", "calibration": False}, meta["background"]
# Against the truth: the re-track starts from the truth's pose (its joints on the truth's
# uv with the truth's offsets), and is not lost for good: its mean 2D error within 1.5x + 2 px
# of the live track's (measured 16.0 vs 13.9 px: the planar figure loses the 3D tracker
# either way, docs/daemon.md).
tr = truth2d.Truth(f"{fx}/planar_hop_320x240.truth.json")
e_live = truth2d.track_errors(tr, f"{d}/track.jsonl", truth2d.bvh_offsets(f"{d}/skeleton.bvh"))
e_re = truth2d.track_errors(tr, f"{d}/retrack.jsonl", truth2d.bvh_offsets(f"{d}/skeleton-solved.bvh"))
e_start = truth2d.track_errors(tr, f"{d}/retrack.jsonl")
assert e_start["start_errors"] and max(e_start["start_errors"]) < 0.01, max(e_start["start_errors"])
print("hop live:", truth2d.summary(e_live))
print("hop re-track:", truth2d.summary(e_re))
assert truth2d.mean(e_re) < 1.5 * truth2d.mean(e_live) + 2, (truth2d.mean(e_re), truth2d.mean(e_live))
assert rt["segments"] == 1, rt

# -- the re-track in two segments (retrack_threads=2), split at the loop's gap, where the
# tracker restarts from the truth's pose as one segment would: every frame once, in order,
# the second segment's first line that start, and the quality bound of one segment
d2 = f"{takes}/hop2"
st2 = json.load(open(f"{d2}/meta.json"))["steps"]["process"]
rt2 = st2["retrack"]
if "skipped" in rt2:
    print("hop2: not re-tracked:", rt2)   # the solve found nothing on this take's start
else:
    re2 = lines(f"{d2}/retrack.jsonl")
    assert rt2["segments"] == 2 and rt2["poses"] == len(re2) - 1 == rt2["frames"], rt2
    ts = [l["ts_ns"] for l in re2[1:]]
    # The clip's timestamps start again after its gap: in recording order, not sorted.
    live_ts = [l["ts_ns"] for l in lines(f"{d2}/track.jsonl")[1:]]
    # The live track holds exactly frames.y4m's frames (same_frames below), and the re-track
    # tracks every one of them again, in recording order (the clip's timestamps start again
    # after its gap: not sorted), across the segments' join.
    m2 = json.load(open(f"{d2}/meta.json"))
    if m2["frames_captured"] == m2["frames"]:
        assert ts == live_ts, ("re-track and live track frames differ", len(ts), len(live_ts),
                               sorted(set(ts) ^ set(live_ts)))
    else:   # the live tracking ring dropped frames (reported): they are re-tracked too
        assert len(ts) == m2["frames_recorded"] and [t for t in ts if t in set(live_ts)] == live_ts, \
            "re-track lines out of order"
    gaps = [i for i, l in enumerate(re2[1:]) if l.get("gap")]
    assert gaps and all(re2[1 + i]["pose"]["status"] == "start" for i in gaps), gaps
    e_live2 = truth2d.track_errors(tr, f"{d2}/track.jsonl", truth2d.bvh_offsets(f"{d2}/skeleton.bvh"))
    e_re2 = truth2d.track_errors(tr, f"{d2}/retrack.jsonl", truth2d.bvh_offsets(f"{d2}/skeleton-solved.bvh"))
    assert max(truth2d.track_errors(tr, f"{d2}/retrack.jsonl")["start_errors"]) < 0.01
    print("hop2 live:", truth2d.summary(e_live2))
    print("hop2 re-track, 2 segments:", truth2d.summary(e_re2), "mean IoU %.4f" % rt2["mean_iou"])
    assert truth2d.mean(e_re2) < 1.5 * truth2d.mean(e_live2) + 2, (truth2d.mean(e_re2), truth2d.mean(e_live2))
    if st2["from"] == "retrack.jsonl":
        same_poses(f"{d2}/take.bvh", f"{d2}/skeleton-solved.bvh", f"{d2}/retrack.jsonl")

# -- solve_method=chain: meta.json says so; solved, the re-track on its skeleton is take.bvh
# (retrack_always); nothing solved (the exact skeleton may leave the search no gain), the
# live track's, with the reason
d = f"{takes}/hopchain"
st = json.load(open(f"{d}/meta.json"))["steps"]["process"]
sv = st["solve"]
assert sv["method"] == "chain" and sv["frames"] == 10, sv
if "error" in sv:
    print("hopchain: nothing solved:", sv["error"])
    assert st["from"] == "track.jsonl", st
    same_poses(f"{d}/take.bvh", f"{d}/skeleton.bvh", f"{d}/track.jsonl")
else:
    print("hopchain: solved", sv["solved"], "in %.0f ms" % sv["ms"])
    assert sv["joints_solved"] >= 1 and len(sv["solved"].split(",")) == sv["joints_solved"], sv
    assert st["from"] == "retrack.jsonl", st
    same_poses(f"{d}/take.bvh", f"{d}/skeleton-solved.bvh", f"{d}/retrack.jsonl")

# -- the exact skeleton: the re-track replaces take.bvh only if its mean IoU is not under the
# live track's (less 0.005); otherwise meta.json says the live one was kept
d = f"{takes}/hopexact"
st = json.load(open(f"{d}/meta.json"))["steps"]["process"]
rt = st["retrack"]
if "skipped" in rt:   # nothing solved from where this take started in the clip
    print("hopexact: not solved:", st["solve"])
    assert st["from"] == "track.jsonl", st
    same_poses(f"{d}/take.bvh", f"{d}/skeleton.bvh", f"{d}/track.jsonl")
    worse = None
else:
    worse = rt["mean_iou"] < rt["live_mean_iou"] - 0.005
    print("hopexact: re-track IoU %.4f, live %.4f: %s" % (rt["mean_iou"], rt["live_mean_iou"], "kept live" if worse else "re-track"))
if worse:
    assert st["from"] == "track.jsonl" and "kept" in rt and "of the live track" in st["result"], st
    same_poses(f"{d}/take.bvh", f"{d}/skeleton.bvh", f"{d}/track.jsonl")
elif worse is not None:
    assert st["from"] == "retrack.jsonl" and "kept" not in rt, st
    same_poses(f"{d}/take.bvh", f"{d}/skeleton-solved.bvh", f"{d}/retrack.jsonl")

# -- not solved: the live track stays, and meta.json says why
def kept(name, solve_has):
    d = f"{takes}/{name}"
    meta = json.load(open(f"{d}/meta.json"))
    st = meta["steps"]["process"]
    assert meta["take_bvh"] and st["from"] == "track.jsonl" and "of the live track" in st["result"], st
    text = json.dumps(st["solve"])
    assert solve_has in text, (name, st["solve"])
    assert "skipped" in st["retrack"], st["retrack"]
    for f in ("take-live.bvh", "retrack.jsonl", "skeleton-solved.bvh"):
        try:
            open(f"{d}/{f}")
            raise AssertionError(f"{name}/{f} exists")
        except FileNotFoundError:
            pass
    same_poses(f"{d}/take.bvh", f"{d}/skeleton.bvh", f"{d}/track.jsonl")
    return st
st = kept("rest", "no joint solved")
assert st["solve"]["joints_solved"] == 0 and st["solve"]["frames"] == 30 and "nothing solved" in st["retrack"]["skipped"], st
kept("noframes", "no frames.y4m")
kept("off", "solve_frames=0")
EOF
for n in hop hop2 hopexact rest noframes off; do
	"$MOCAP" bvh info "$TAKES/$n/take.bvh" >/dev/null || fail "$n/take.bvh does not parse"
done
# The live track and frames.y4m hold the same frames in every take.
same_frames "$TAKES"/{hop,hop2,hopexact,hopchain,rest,noframes,off} || fail "live track against frames.y4m"
exit 0
