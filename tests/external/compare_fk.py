#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
# Compares two forward-kinematics JSON files (`mocap bvh fk --json`, blender_fk.py,
# three_fk.mjs) point by point and fails when they disagree by more than a fraction of
# the skeleton's size. Python 3 standard library only.
#
# Usage: compare_fk.py REF.json OTHER.json [REF2 OTHER2 ...] [--tol 1e-4] [--label NAME] [--every K]
#                      [--frames A:B] [--top N] [--row] [--any-pos-mode]
#
# - Joints and End Sites are matched by name; the parent of every matched point must
#   match too (so the hierarchy is checked, not only the numbers). A point that only one
#   side has is an error unless that side lists it under "missing" with a reason
#   (blender_fk.py does this for End Sites Blender cannot represent); those are printed.
# - Frames are matched by index: "frame_indices" when a file has it, else 0..n-1 when it
#   holds every frame, else the range given by --frames/--every (how it was produced).
# - Size = median over the compared frames of the bounding-box diagonal of the REF
#   points in that frame, roots excluded: the body's extent, independent of how far it
#   travels. A box over all frames would grow with the walk, and so would a box that
#   kept a root that stays at the origin while the hips walk away (Bandai's joint_Root,
#   the CC rig's RL_BoneRoot); either would loosen the tolerance.
# - The error of a point is the Euclidean distance in the files' own units. Prints max
#   (with joint and frame) and RMS over all matched points x frames, absolute and
#   relative to size; exits 1 when max > tol * size, 2 on unusable input.
import argparse
import json
import math
import os
import sys


def die(msg):
    sys.stderr.write("compare_fk: %s\n" % msg)
    sys.exit(2)


def load(path):
    try:
        with open(path, "r", encoding="utf-8") as f:
            doc = json.load(f)
    except (OSError, ValueError) as e:
        die("%s: %s" % (path, e))
    for key in ("joints", "frames", "n_frames"):
        if key not in doc:
            die("%s: no \"%s\"" % (path, key))
    return doc


def frame_indices(doc, path, every, frames):
    n = len(doc["frames"])
    if "frame_indices" in doc:
        idx = doc["frame_indices"]
    elif n == doc["n_frames"] and every == 1 and frames is None:
        idx = list(range(n))
    else:
        a, b = 0, doc["n_frames"]
        if frames:
            lo, _, hi = frames.partition(":")
            a = int(lo) if lo else 0
            b = int(hi) if hi else b
        idx = list(range(max(0, a), min(doc["n_frames"], b), every))
    if len(idx) != n:
        die("%s: %d frames in the file but %d frame indices (pass the --every/--frames "
            "it was made with)" % (path, n, len(idx)))
    return idx


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("files", nargs="+", metavar="REF OTHER",
                    help="pairs of files: REF OTHER [REF2 OTHER2 ...]")
    ap.add_argument("--tol", type=float, default=1e-4, help="max error / size (default 1e-4)")
    ap.add_argument("--label", default=None, help="name printed for OTHER (default: its source)")
    ap.add_argument("--every", type=int, default=1, help="stride used for files without frame_indices")
    ap.add_argument("--frames", default=None, help="A:B range used for files without frame_indices")
    ap.add_argument("--top", type=int, default=0, help="also print the N worst joints")
    ap.add_argument("--row", action="store_true", help="print one tab-separated result row")
    ap.add_argument("--any-pos-mode", action="store_true",
                    help="compare even if pos_mode differs (only meaningful where every joint "
                         "with position channels has OFFSET 0 0 0)")
    o = ap.parse_args()
    if len(o.files) % 2:
        ap.error("files come in pairs: REF OTHER")
    worst_status = 0
    for k in range(0, len(o.files), 2):
        o.ref, o.other = o.files[k], o.files[k + 1]
        worst_status = max(worst_status, compare(o))
    sys.exit(worst_status)


def compare(o):
    ref, oth = load(o.ref), load(o.other)
    label = o.label or oth.get("source", os.path.basename(o.other))
    name = os.path.basename(ref.get("file", o.ref))
    problems = []

    if ref["n_frames"] != oth["n_frames"]:
        problems.append("n_frames %d vs %d" % (ref["n_frames"], oth["n_frames"]))
    if "frame_time" in ref and "frame_time" in oth:
        ft_r, ft_o = float(ref["frame_time"]), float(oth["frame_time"])
        if abs(ft_r - ft_o) > 1e-6 * max(abs(ft_r), 1e-9):
            problems.append("frame_time %.9g vs %.9g" % (ft_r, ft_o))
    if not o.any_pos_mode and ref.get("pos_mode") and oth.get("pos_mode") and ref["pos_mode"] != oth["pos_mode"]:
        problems.append("pos_mode %s vs %s (compare like with like)" % (ref["pos_mode"], oth["pos_mode"]))

    def names(doc):
        out = {}
        for k, j in enumerate(doc["joints"]):
            if j["name"] in out:
                die("duplicate point name %r" % j["name"])
            p = j.get("parent", -1)
            out[j["name"]] = (k, doc["joints"][p]["name"] if p is not None and p >= 0 else None)
        return out

    rn, on = names(ref), names(oth)
    explained = {m["name"]: m["reason"] for doc in (ref, oth) for m in doc.get("missing", [])
                 if not m.get("kept")}
    notes = ["%s: %s" % (m["name"], m["reason"]) for doc in (ref, oth)
             for m in doc.get("missing", []) if m.get("kept")]
    common = [n for n in rn if n in on]
    absent = [n for n in list(rn) + [n for n in on if n not in rn] if not (n in rn and n in on)]
    unexplained = [n for n in absent if n not in explained]
    if unexplained:
        problems.append("points on one side only: %s" % ", ".join(unexplained[:8]))
    # A parent may legitimately be skipped only if it is itself an explained absence.
    for n in common:
        pr, po = rn[n][1], on[n][1]
        if pr != po and not (pr in explained or po in explained):
            problems.append("%s: parent %s vs %s" % (n, pr, po))
    if not common:
        die("%s: no point names in common" % name)

    ri = frame_indices(ref, o.ref, o.every, o.frames)
    oi = frame_indices(oth, o.other, o.every, o.frames)
    opos = {f: k for k, f in enumerate(oi)}
    pairs = [(k, opos[f], f) for k, f in enumerate(ri) if f in opos]
    if not pairs:
        die("%s: no frames in common" % name)

    body = [k for k, j in enumerate(ref["joints"]) if j.get("parent", -1) not in (-1, None)]
    if not body:
        body = list(range(len(ref["joints"])))
    sizes = []
    worst = (-1.0, None, None)
    sum2 = 0.0
    count = 0
    per_joint = {n: 0.0 for n in common}
    for kr, ko, f in pairs:
        fr, fo = ref["frames"][kr], oth["frames"][ko]
        lo = [math.inf] * 3
        hi = [-math.inf] * 3
        for p in (fr[k] for k in body):
            for a in range(3):
                lo[a] = min(lo[a], p[a])
                hi[a] = max(hi[a], p[a])
        sizes.append(math.sqrt(sum((hi[a] - lo[a]) ** 2 for a in range(3))))
        for n in common:
            p, q = fr[rn[n][0]], fo[on[n][0]]
            d = math.sqrt((p[0] - q[0]) ** 2 + (p[1] - q[1]) ** 2 + (p[2] - q[2]) ** 2)
            if not math.isfinite(d):
                d = math.inf
            sum2 += d * d
            count += 1
            if d > per_joint[n]:
                per_joint[n] = d
            if d > worst[0]:
                worst = (d, n, f)
    sizes.sort()
    m = len(sizes)
    size = sizes[m // 2] if m % 2 else 0.5 * (sizes[m // 2 - 1] + sizes[m // 2])
    if not size > 0:
        die("%s: skeleton size is zero" % name)
    rms = math.sqrt(sum2 / count)
    rel_max, rel_rms = worst[0] / size, rms / size
    ok = rel_max <= o.tol and not problems

    npts = len(set(rn) | set(on))
    if o.row:
        print("\t".join([name, label, "%.6g" % size, "%.3e" % worst[0], "%.3e" % rel_max,
                         "%.3e" % rms, "%.3e" % rel_rms, str(worst[1]), str(worst[2]),
                         "%d/%d" % (len(common), npts), str(len(pairs)),
                         "OK" if ok else "FAIL"]))
    else:
        print("%s vs %s: max %.3e (%.2e of size %.4g) at %s frame %s, rms %.3e (%.2e), "
              "%d/%d points x %d frames: %s"
              % (name, label, worst[0], rel_max, size, worst[1], worst[2], rms, rel_rms,
                 len(common), npts, len(pairs), "OK" if ok else "FAIL (tol %g)" % o.tol))
    by_reason = {}
    for n in absent:
        if n in explained:
            by_reason.setdefault(explained[n], []).append(n)
    for reason, ns in by_reason.items():
        print("  not compared (%d): %s%s: %s" % (len(ns), ", ".join(ns[:4]),
                                                  ", ..." if len(ns) > 4 else "", reason))
    for note in notes:
        print("  note: %s" % note)
    for p in problems:
        print("  problem: %s" % p)
    if o.top:
        for n, d in sorted(per_joint.items(), key=lambda kv: -kv[1])[:o.top]:
            print("  worst joint %-28s max %.3e (%.2e of size)" % (n, d, d / size))
    return 0 if ok else 1


if __name__ == "__main__":
    main()
