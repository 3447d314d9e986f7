# SPDX-License-Identifier: MIT
# Forward kinematics of a BVH file as Blender's own BVH importer computes it, written in
# the JSON schema of `mocap bvh fk` so tests/external/compare_fk.py can diff the two.
#
# Run:  blender --background --factory-startup --python-exit-code 1 \
#           --python tests/external/blender_fk.py -- IN.bvh OUT.json [IN2 OUT2 ...] \
#           [--every K | --max-frames N] [--frames A:B]
# --every K keeps frames 0, K, 2K...; --max-frames N picks K = ceil(frames / N) per file.
# Several IN OUT pairs share one Blender start-up (about 1.5 s each otherwise); the scene
# is emptied before every import.
#
# How Blender is driven (each choice keeps Blender's numbers comparable to ours):
# - bpy.ops.import_anim.bvh with rotate_mode='NATIVE', global_scale=1, frame_start=1,
#   use_fps_scale=False, update_scene_fps=False: BVH frame i becomes Blender frame 1+i
#   exactly (the importer keys frames at integers; we evaluate only at those, so the
#   LINEAR interpolation between keys never contributes).
# - axis_forward='Y', axis_up='Z': axis_conversion(Y, Z -> Y, Z) is the identity, so the
#   armature keeps the file's own axes. The script checks that matrix_world really is
#   the identity and still multiplies by it, so a future importer change cannot slip by.
# - Debian's Blender 3.4 importer calls open(path, 'rU'); Python 3.11 removed 'U'. We
#   wrap the module's read_bvh so that, only during that call, builtins.open turns 'rU'
#   into 'r' (text mode already has universal newlines, which is what 'U' meant). The
#   system installation is not touched.
# - Positions: a joint is the head of its pose bone; an End Site is the tail of its
#   parent's bone, which the importer puts at the End Site. Where the End Site offset is
#   shorter than 0.001 the importer moves the tail (it refuses zero-length bones), so
#   that End Site is not exposed by Blender: it is left out and listed under "missing"
#   (its position equals its parent joint's, which is compared).
# - Bone names: Blender truncates names to 63 bytes and renames duplicates (".001"); the
#   script records the importer's own BVH-name -> bone-name map instead of guessing.
import builtins
import json
import math
import os
import sys

import bpy
from mathutils import Matrix


def parse_args(argv):
    if "--" in argv:
        argv = argv[argv.index("--") + 1:]
    else:
        argv = []
    pos, every, frames = [], 1, None
    i = 0
    while i < len(argv):
        a = argv[i]
        if a == "--every":
            every = int(argv[i + 1])
            i += 2
        elif a == "--max-frames":
            every = -int(argv[i + 1])  # resolved per file: stride ceil(n / N)
            i += 2
        elif a == "--frames":
            frames = argv[i + 1]
            i += 2
        else:
            pos.append(a)
            i += 1
    if not pos or len(pos) % 2 or every == 0:
        sys.stderr.write("usage: blender --background --factory-startup --python "
                         "blender_fk.py -- IN.bvh OUT.json [IN2.bvh OUT2.json ...] "
                         "[--every K | --max-frames N] [--frames A:B]\n")
        sys.exit(2)
    return list(zip(pos[0::2], pos[1::2])), every, frames


def hierarchy(path):
    """Joint names, parents and End Site offsets in file order (structure only: every
    position in the output comes from Blender). Names with spaces are joined with '_'
    as the importer does."""
    joints = []  # dicts: name, parent, end_site, offset
    stack = []
    with open(path, "r", encoding="latin-1") as f:
        lines = [ln.split() for ln in f]
    i = 0
    while i < len(lines):
        t = lines[i]
        if not t:
            i += 1
            continue
        k = t[0].upper()
        if k in ("ROOT", "JOINT"):
            joints.append({"name": "_".join(t[1:]), "parent": stack[-1] if stack else -1,
                           "end_site": False})
            stack.append(len(joints) - 1)
            # The '{' line follows; the joint stays on the stack until its '}'.
            i += 2
            continue
        if k == "END" and len(t) > 1 and t[1].upper() == "SITE":
            off = [float(v) for v in lines[i + 2][1:4]]
            parent = stack[-1]
            joints.append({"name": joints[parent]["name"] + "_End", "parent": parent,
                           "end_site": True, "offset": off})
            stack.append(len(joints) - 1)
            i += 3
            continue
        if k == "}":
            stack.pop()
        if k == "MOTION":
            break
        i += 1
    return joints


def frame_list(n_frames, every, frames):
    a, b = 0, n_frames
    if frames:
        lo, _, hi = frames.partition(":")
        a = int(lo) if lo else 0
        b = int(hi) if hi else n_frames
        a, b = max(0, a), min(n_frames, b)
    return list(range(a, b, every))


def empty_scene():
    for coll in (bpy.data.objects, bpy.data.armatures, bpy.data.actions, bpy.data.meshes,
                 bpy.data.cameras, bpy.data.lights):
        for block in list(coll):
            coll.remove(block)


def main():
    pairs, every, frames_opt = parse_args(sys.argv)
    for src, out in pairs:
        convert(os.path.abspath(src), out, every, frames_opt)


def convert(src, out, every, frames_opt):
    import io_anim_bvh.import_bvh as ib  # the importer the operator will call

    real_open = builtins.open
    real_read_bvh = ib.read_bvh
    real_dict2arm = ib.bvh_node_dict2armature
    captured = {}

    def open_without_U(file, mode="r", *args, **kwargs):
        if isinstance(mode, str) and "U" in mode:
            mode = mode.replace("U", "") or "r"
            kwargs.setdefault("encoding", "latin-1")
        return real_open(file, mode, *args, **kwargs)

    def read_bvh(*args, **kwargs):
        builtins.open = open_without_U
        try:
            return real_read_bvh(*args, **kwargs)
        finally:
            builtins.open = real_open

    def dict2armature(context, bvh_name, bvh_nodes, *args, **kwargs):
        arm = real_dict2arm(context, bvh_name, bvh_nodes, *args, **kwargs)
        # After the call each node's .temp is (pose_bone, ...): the bone Blender made.
        captured["names"] = {name: node.temp[0].name for name, node in bvh_nodes.items()}
        captured["frame_time"] = args[0] if args else kwargs.get("bvh_frame_time")
        captured["n_frames"] = max(len(n.anim_data) for n in bvh_nodes.values()) - 1
        captured["object"] = arm.name
        return arm

    ib.read_bvh = read_bvh
    ib.bvh_node_dict2armature = dict2armature

    # An empty scene: --factory-startup still has a cube, camera and light, and a
    # previous file's armature must not be picked up.
    empty_scene()
    try:
        res = bpy.ops.import_anim.bvh(
            filepath=src, target="ARMATURE", global_scale=1.0, frame_start=1,
            use_fps_scale=False, update_scene_fps=False, update_scene_duration=False,
            use_cyclic=False, rotate_mode="NATIVE", axis_forward="Y", axis_up="Z")
    finally:
        ib.read_bvh = real_read_bvh
        ib.bvh_node_dict2armature = real_dict2arm
    if "FINISHED" not in res:
        sys.stderr.write("blender_fk: import of %s failed: %r\n" % (src, res))
        sys.exit(1)

    arm = bpy.data.objects[captured["object"]]
    mw = arm.matrix_world.copy()
    ident_err = max(abs(mw[r][c] - (1.0 if r == c else 0.0)) for r in range(4) for c in range(4))
    if ident_err > 1e-6:
        sys.stderr.write("blender_fk: armature matrix_world is not the identity (%g)\n" % ident_err)
        sys.exit(1)

    joints = hierarchy(src)
    names = captured["names"]
    missing = []
    out_joints = []  # (index in joints, kind, bone name)
    for j, jt in enumerate(joints):
        if not jt["end_site"]:
            bone = names.get(jt["name"])
            if bone is None:
                missing.append({"name": jt["name"], "reason": "no bone made by the importer"})
                continue
            if bone != jt["name"]:
                missing.append({"name": jt["name"], "reason": "renamed by Blender to %r (kept)" % bone,
                                "kept": True})
            out_joints.append((j, "head", bone))
        else:
            parent = joints[jt["parent"]]
            bone = names.get(parent["name"])
            length = math.sqrt(sum(v * v for v in jt["offset"]))
            if bone is None:
                missing.append({"name": jt["name"], "reason": "parent bone missing"})
            elif length <= 0.001:
                missing.append({"name": jt["name"],
                                "reason": "End Site offset <= 0.001: the importer moves the tail "
                                          "of a zero-length bone, so Blender has no such point"})
            else:
                out_joints.append((j, "tail", bone))

    # Output joints: names as in the file, parents re-indexed within the output list.
    index_of = {j: k for k, (j, _, _) in enumerate(out_joints)}
    js = []
    for j, kind, bone in out_joints:
        p = joints[j]["parent"]
        while p != -1 and p not in index_of:
            p = joints[p]["parent"]
        js.append({"name": joints[j]["name"], "parent": index_of.get(p, -1) if p != -1 else -1,
                   "end_site": joints[j]["end_site"]})

    scene = bpy.context.scene
    if every < 0:
        every = max(1, -(-captured["n_frames"] // -every))
    wanted = frame_list(captured["n_frames"], every, frames_opt)
    out_frames = []
    for i in wanted:
        scene.frame_set(1 + i)
        depsgraph = bpy.context.evaluated_depsgraph_get()
        pose = arm.evaluated_get(depsgraph).pose.bones
        row = []
        for _, kind, bone in out_joints:
            pb = pose[bone]
            p = mw @ (pb.head if kind == "head" else pb.tail)
            row.append([p[0], p[1], p[2]])
        out_frames.append(row)

    doc = {"file": src, "frame_time": captured["frame_time"], "n_frames": captured["n_frames"],
           "pos_mode": "replace", "source": "blender %s io_anim_bvh" % bpy.app.version_string,
           "frame_indices": wanted, "joints": js, "missing": missing, "frames": out_frames}
    tmp = out + ".tmp"
    with real_open(tmp, "w") as f:
        json.dump(doc, f, separators=(",", ":"))
    os.replace(tmp, out)
    print("blender_fk: %s: %d frames x %d points, %d not exposed"
          % (os.path.basename(src), len(wanted), len(js),
             sum(1 for m in missing if not m.get("kept"))))


try:
    main()
except SystemExit:
    raise
except Exception:
    import traceback
    traceback.print_exc()
    sys.exit(1)
