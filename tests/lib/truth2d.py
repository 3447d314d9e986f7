# SPDX-License-Identifier: MIT
# truth2d: the 2D joints of a pose, computed from a render truth file's own hierarchy and
# camera (BVH forward kinematics: local = offset, then the channels in their order,
# degrees; scaled orthographic projection), so a check of the daemon's track does not
# trust the daemon's own projection; and the 2D error of a track.jsonl against the truth.
# Shared by tests/cli/test_mocapd_track.sh, test_mocapd_solve.sh and bench/daemon_track.sh:
#   sys.path.insert(0, ROOT + "/tests/lib"); import truth2d
# or from a shell: python3 tests/lib/truth2d.py TRUTH.json TRACK.jsonl [SKELETON.bvh]
import json
import math
import sys


def _rot(axis, deg):
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return {"X": [[1, 0, 0], [0, c, -s], [0, s, c]], "Y": [[c, 0, s], [0, 1, 0], [-s, 0, c]],
            "Z": [[c, -s, 0], [s, c, 0], [0, 0, 1]]}[axis]


def _mul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def _mv(a, v):
    return [sum(a[i][k] * v[k] for k in range(3)) for i in range(3)]


def bvh_offsets(path):
    """Every OFFSET of a BVH file, in file order (joints and End Sites, as the truth's
    joints list): a solved skeleton's bone lengths on the truth's hierarchy."""
    return [[float(x) for x in l.split()[1:4]] for l in open(path) if l.strip().startswith("OFFSET")]


class Truth:
    def __init__(self, path):
        self.data = json.load(open(path))
        self.frames = self.data["frames"]
        self.joints = self.data["joints"]
        cam = self.data["camera"]
        self.cam = cam
        self.R = [cam["R"][0:3], cam["R"][3:6], cam["R"][6:9]]

    def frame(self, seq):
        """The truth of a source sequence number (a looped clip)."""
        return self.frames[seq % len(self.frames)]

    def uv_of(self, ch, offsets=None):
        """2D joints of channel values ch on the truth's hierarchy (offsets: another
        skeleton's OFFSETs in the same order, e.g. bvh_offsets of a solved one)."""
        world, k = [], 0
        for n, j in enumerate(self.joints):
            t = list(offsets[n] if offsets else j["offset"])
            r = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
            for c in j["channels"]:
                if c.endswith("position"):
                    t["XYZ".index(c[0])] += ch[k]
                else:
                    r = _mul(r, _rot(c[0], ch[k]))
                k += 1
            if j["parent"] >= 0:
                pr, pt = world[j["parent"]]
                t = [a + b for a, b in zip(_mv(pr, t), pt)]
                r = _mul(pr, r)
            world.append((r, t))
        cam = self.cam
        return [[cam["principal_px"][0] + cam["scale_px"] * q[0], cam["principal_px"][1] + cam["scale_px"] * q[1]]
                for q in (_mv(self.R, [a - b for a, b in zip(t, cam["position"])]) for r, t in world)]


def track_errors(truth, track_path, offsets=None):
    """The poses of a track.jsonl (or retrack.jsonl) against the truth: a dict with the
    per-joint errors of tracked poses (visible joints, start poses apart), of start poses,
    the poses, and lost / recovered / dropped counts."""
    lines = [json.loads(l) for l in open(track_path)]
    out = {"header": lines[0].get("header", {}), "errors": [], "start_errors": [], "poses": [],
           "lost": 0, "recovered": 0, "dropped": 0}
    for l in lines[1:]:
        out["dropped"] += l.get("dropped", 0)
        p = l.get("pose")
        if not p:
            continue
        out["poses"].append(l)
        t = truth.frame(l["seq"])
        e = [math.dist(a, b) for a, b, v in zip(truth.uv_of(p["ch"], offsets), t["uv"], t["visible"]) if v]
        (out["start_errors"] if p["status"] == "start" else out["errors"]).extend(e)
        out["lost"] += p.get("lost", False)
        out["recovered"] += p.get("recovered", False)
    return out


def summary(r):
    e = sorted(r["errors"])
    if not e:
        return "no tracked poses"
    return (f"{len(r['poses'])} poses, 2D error mean {sum(e) / len(e):.2f} px, p95 {e[int(0.95 * len(e))]:.1f} px, "
            f"lost {r['lost']}, recovered {r['recovered']}")


def mean(r):
    return sum(r["errors"]) / len(r["errors"])


if __name__ == "__main__":
    if len(sys.argv) not in (3, 4):
        sys.exit("usage: truth2d.py TRUTH.json TRACK.jsonl [SKELETON.bvh]")
    tr = Truth(sys.argv[1])
    print(summary(track_errors(tr, sys.argv[2], bvh_offsets(sys.argv[3]) if len(sys.argv) == 4 else None)))
