# SPDX-License-Identifier: MIT
# keypoints: the 2D joint error of a `mocap track` log on the real squats clip against the
# BlazePose (full) landmarks of shared/data/video/reference_keypoints (model outputs, not
# human annotation: a rough check of where the limbs are, good to a few pixels).
#   python3 bench/lib/keypoints.py TRACK.jsonl TAKE.bvh KEYPOINTS.json WIDTH
# WIDTH is the converted clip's width (320 or 640); the landmarks are in the original
# 720x1280 frames and are mapped as shared/data/README.md section 2.3 says. Prints the mean
# error per joint, per second of the clip, and the same figures for a model that never
# moves from the tracker's first pose (a floor: tracking must beat it to be worth anything).
import json
import sys

# BlazePose landmark index for each joint (the person's left/right), with the joint's names
# in the CMU skeletons of shared/data/bvh (the 01-86 sessions, then CMU 131's).
PAIRS = [("shoulder L", 11, ("LeftArm", "LeftShoulder")), ("shoulder R", 12, ("RightArm", "RightShoulder")),
         ("elbow L", 13, ("LeftForeArm", "LeftElbow")), ("elbow R", 14, ("RightForeArm", "RightElbow")),
         ("wrist L", 15, ("LeftHand", "LeftWrist")), ("wrist R", 16, ("RightHand", "RightWrist")),
         ("hip L", 23, ("LeftUpLeg", "LeftHip")), ("hip R", 24, ("RightUpLeg", "RightHip")),
         ("knee L", 25, ("LeftLeg", "LeftKnee")), ("knee R", 26, ("RightLeg", "RightKnee")),
         ("ankle L", 27, ("LeftFoot", "LeftAnkle")), ("ankle R", 28, ("RightFoot", "RightAnkle"))]


def bvh_joint_names(path):
    """Joint names in file order, End Sites named <parent>_End (as the log's uv list)."""
    names, stack, last = [], [], None
    for line in open(path):
        w = line.split()
        if not w:
            continue
        if w[0] in ("ROOT", "JOINT"):
            names.append(w[1])
            last = w[1]
        elif w[0] == "End":
            names.append(stack[-1] + "_End")
            last = names[-1]
        elif w[0] == "{":
            stack.append(last)
        elif w[0] == "}":
            stack.pop()
        elif w[0] == "MOTION":
            break
    return names


def to_clip(x, y, width):
    if width == 640:
        return 0.375 * x + 185.0, 0.375 * y
    if width == 320:
        return x * 136.0 / 720.0 + 92.0, y * 240.0 / 1280.0
    raise SystemExit(f"keypoints: no mapping for a width of {width}")


def main():
    if len(sys.argv) != 5:
        raise SystemExit("usage: keypoints.py TRACK.jsonl TAKE.bvh KEYPOINTS.json WIDTH")
    log, bvh, kp_path, width = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
    names = bvh_joint_names(bvh)
    idx = {}
    for joint, lm, alt in PAIRS:
        found = [names.index(a) for a in alt if a in names]
        if not found:
            raise SystemExit(f"keypoints: {bvh}: no joint named {' or '.join(alt)}")
        idx[joint] = found[0]
    kp = json.load(open(kp_path))
    poses = [json.loads(l) for l in open(log) if l.strip()]
    if not poses:
        raise SystemExit(f"keypoints: {log}: no frames")
    first = poses[0]["uv"]
    fps = 5.0
    rows = {"track": {}, "still": {}}
    per_frame = {"track": [], "still": []}
    lost = sum(1 for p in poses if p.get("lost"))
    for p in poses:
        f = p["frame"]
        if f >= len(kp):
            break
        for kind, uv in (("track", p["uv"]), ("still", first)):
            errs = []
            for joint, lm, _ in PAIRS:
                tx, ty = to_clip(kp[f][lm][0], kp[f][lm][1], width)
                u, v = uv[idx[joint]]
                e = ((u - tx) ** 2 + (v - ty) ** 2) ** 0.5
                rows[kind].setdefault(joint, []).append(e)
                errs.append(e)
            per_frame[kind].append(sum(errs) / len(errs))
    n = len(per_frame["track"])
    mean = lambda a: sum(a) / len(a) if a else float("nan")
    print(f"{n} frames at {width} px wide, {lost} lost; mean 2D error against BlazePose, px "
          f"(tracked | the first pose held still)")
    for joint, _, _ in PAIRS:
        print(f"  {joint:13s} {mean(rows['track'][joint]):7.1f} | {mean(rows['still'][joint]):7.1f}")
    secs = []
    step = int(fps)
    for s in range(0, n, step):
        secs.append(f"{mean(per_frame['track'][s:s + step]):.1f}|{mean(per_frame['still'][s:s + step]):.1f}")
    print("  per second:   " + " ".join(secs))
    print(f"  all joints    {mean(per_frame['track']):7.1f} | {mean(per_frame['still']):7.1f}"
          f"   (frame 0: {per_frame['track'][0]:.1f})")


if __name__ == "__main__":
    main()
