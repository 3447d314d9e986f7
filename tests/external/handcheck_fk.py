#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
# Hand check of one point of a BVH file: walks the chain from the root to JOINT at FRAME
# in double precision, printing every local offset, rotation and world position, so a
# disagreement between mocap, Blender and three.js can be settled by reading the steps.
# Written from the BVH definition alone (it shares no code with any of the three):
#   world_j = world_parent * T(t_j) * R_j,  R_j = product of the axis rotations in the
#   order of the CHANNELS line (Zrotation Xrotation Yrotation -> Rz * Rx * Ry),
#   t_j = OFFSET, or the position channels ("replace") or OFFSET + channels ("add").
# Usage: handcheck_fk.py FILE.bvh JOINT FRAME [--pos-mode replace|add]
#        JOINT may be "<parent>_End" for an End Site.
#        handcheck_fk.py FILE.bvh --json OUT.json [--pos-mode ...] [--every K]
#        writes every point of every K-th frame in the schema of `mocap bvh fk`, a third
#        opinion for compare_fk.py (slow: pure Python, about 1 s per 1000 frames x 30 joints).
import argparse
import math


def parse(path):
    with open(path, "r", encoding="latin-1") as f:
        toks = f.read().split()
    i = 1 if toks[0].upper() == "HIERARCHY" else 0
    joints = []  # name, parent, offset, channels
    stack = []
    while toks[i].upper() != "MOTION":
        t = toks[i].upper()
        if t in ("ROOT", "JOINT"):
            joints.append({"name": toks[i + 1], "parent": stack[-1] if stack else -1})
            i += 2
        elif t == "END":
            joints.append({"name": joints[stack[-1]]["name"] + "_End", "parent": stack[-1],
                           "channels": [], "end": True})
            i += 2
        elif t == "{":
            stack.append(len(joints) - 1)
            i += 1
        elif t == "}":
            stack.pop()
            i += 1
        elif t == "OFFSET":
            joints[-1]["offset"] = [float(v) for v in toks[i + 1:i + 4]]
            i += 4
        elif t == "CHANNELS":
            n = int(toks[i + 1])
            joints[-1]["channels"] = toks[i + 2:i + 2 + n]
            i += 2 + n
        else:
            raise SystemExit("unexpected token %r" % toks[i])
    n_frames = int(toks[i + 2])
    frame_time = float(toks[i + 5])
    i += 6  # MOTION Frames: N Frame Time: T
    nch = sum(len(j["channels"]) for j in joints)
    return joints, toks[i:i + n_frames * nch], nch, frame_time


def matmul(a, b):
    return [[sum(a[r][k] * b[k][c] for k in range(4)) for c in range(4)] for r in range(4)]


def axis_rot(axis, deg):
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    m = [[1.0 if r == c_ else 0.0 for c_ in range(4)] for r in range(4)]
    a, b = {"X": (1, 2), "Y": (2, 0), "Z": (0, 1)}[axis]
    m[a][a], m[a][b], m[b][a], m[b][b] = c, -s, s, c
    return m


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("file")
    ap.add_argument("joint", nargs="?")
    ap.add_argument("frame", type=int, nargs="?")
    ap.add_argument("--pos-mode", choices=("replace", "add"), default="replace")
    ap.add_argument("--json")
    ap.add_argument("--every", type=int, default=1)
    o = ap.parse_args()
    joints, data, nch, frame_time = parse(o.file)
    if o.json:
        write_json(o, joints, data, nch, frame_time)
        return
    if o.joint is None or o.frame is None:
        ap.error("JOINT and FRAME are needed without --json")
    chain_steps(o, joints, data, nch)


def local_matrix(jt, vals, pos_mode):
    t = list(jt["offset"])
    pos = {ch[0].upper(): v for ch, v in zip(jt["channels"], vals)
           if ch.lower().endswith("position")}
    for a, axis in enumerate("XYZ"):
        if axis in pos:
            t[a] = pos[axis] + (t[a] if pos_mode == "add" else 0.0)
    local = [[1.0 if r == c else 0.0 for c in range(4)] for r in range(4)]
    for a in range(3):
        local[a][3] = t[a]
    rots = [(ch[0].upper(), v) for ch, v in zip(jt["channels"], vals)
            if ch.lower().endswith("rotation")]
    for axis, deg in rots:
        local = matmul(local, axis_rot(axis, deg))
    return local, t, rots


def frame_values(joints, data, nch, frame):
    row = [float(v) for v in data[frame * nch:(frame + 1) * nch]]
    values, k = [], 0
    for j in joints:
        values.append(row[k:k + len(j["channels"])])
        k += len(j["channels"])
    return values


def write_json(o, joints, data, nch, frame_time):
    import json
    n_frames = len(data) // nch
    wanted = list(range(0, n_frames, o.every))
    frames = []
    for f in wanted:
        values = frame_values(joints, data, nch, f)
        world = []
        for j, jt in enumerate(joints):
            local = local_matrix(jt, values[j], o.pos_mode)[0]
            world.append(local if jt["parent"] < 0 else matmul(world[jt["parent"]], local))
        frames.append([[w[0][3], w[1][3], w[2][3]] for w in world])
    doc = {"file": o.file, "frame_time": frame_time, "n_frames": n_frames, "pos_mode": o.pos_mode,
           "source": "handcheck_fk.py", "frame_indices": wanted,
           "joints": [{"name": j["name"], "parent": j["parent"], "end_site": j.get("end", False)}
                      for j in joints],
           "missing": [], "frames": frames}
    with open(o.json, "w") as f:
        json.dump(doc, f)


def chain_steps(o, joints, data, nch):
    values = frame_values(joints, data, nch, o.frame)
    target = next(i for i, j in enumerate(joints) if j["name"] == o.joint)
    chain = []
    while target != -1:
        chain.append(target)
        target = joints[target]["parent"]
    world = [[1.0 if r == c else 0.0 for c in range(4)] for r in range(4)]
    for j in reversed(chain):
        jt = joints[j]
        local, t, rots = local_matrix(jt, values[j], o.pos_mode)
        world = matmul(world, local)
        print("%-24s t=(%.6f %.6f %.6f) rot=%s -> world (%.9f %.9f %.9f)"
              % (jt["name"], t[0], t[1], t[2],
                 " ".join("%s%.4f" % r for r in rots) or "-", world[0][3], world[1][3], world[2][3]))


if __name__ == "__main__":
    main()
