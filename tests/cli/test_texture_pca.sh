#!/bin/bash
# SPDX-License-Identifier: MIT
# mocap texture --method pca (thesis chapter 4) through the same selectors as the
# fragment method: on a take textured with itself, the synthesized arm channels must
# follow the take's own arms far better than its mean pose does (the legs that drive
# the matching are the same motion), the window variant at least as well; bad values
# are refused.
set -u
B=$MOCAP_DATA/bvh
take=$B/bandai1_walk_normal_001.bvh
[ -r "$take" ] || { echo "SKIP: shared BVH data not in $B"; exit 77; }
command -v python3 >/dev/null || { echo "SKIP: python3 not installed (used to compare curves)"; exit 77; }
fail() { echo "FAIL: $*"; exit 1; }
T=$TMPDIR
sel=(--match 'UpperLeg_L.Yrotation,LowerLeg_L.Yrotation,UpperLeg_R.Yrotation'
	--synthesize 'UpperArm_?.Yrotation')

"$MOCAP" texture --help | grep -q -- '--method fragment|pca' || fail "--help lacks --method"
"$MOCAP" texture --data "$take" --sketch "$take" "${sel[@]}" --method pca -P 3 -o "$T/pca.bvh" \
	2>"$T/log" || { cat "$T/log"; fail "pca run failed"; }
grep -q "makes one result" "$T/log" || fail "no note that -P does not apply"
[ ! -e "$T/pca-2.bvh" ] || fail "PCA wrote more than one result"
"$MOCAP" texture --data "$take" --sketch "$take" "${sel[@]}" --method pca --pca-window 15 \
	-o "$T/win.bvh" 2>/dev/null || fail "window run failed"
"$MOCAP" bvh info "$T/pca.bvh" >/dev/null || fail "PCA result does not parse"

python3 - "$take" "$T/pca.bvh" "$T/win.bvh" <<'PY' || fail "PCA arms do not follow the take"
import sys, math
def load(path):
    names, chans, rows, motion = [], [], [], False
    for line in open(path):
        w = line.split()
        if not w: continue
        if motion:
            if w[0] in ("Frames:", "Frame"): continue
            rows.append([float(x) for x in w]); continue
        if w[0] in ("ROOT", "JOINT"): names.append(w[1])
        elif w[0] == "CHANNELS": chans += [names[-1] + "." + c for c in w[2:]]
        elif w[0] == "MOTION": motion = True
    return chans, rows
ch0, truth = load(sys.argv[1])
for path in sys.argv[2:]:
    ch1, res = load(path)
    assert len(res) == len(truth), (len(res), len(truth))
    for name in ("UpperArm_L.Yrotation", "UpperArm_R.Yrotation"):
        a, b = ch0.index(name), ch1.index(name)
        x = [r[a] for r in truth]; y = [r[b] for r in res]
        mean = sum(x) / len(x)
        sd = math.sqrt(sum((v - mean) ** 2 for v in x) / len(x))
        rms = math.sqrt(sum((u - v) ** 2 for u, v in zip(x, y)) / len(x))
        print(f"{path.split('/')[-1]} {name}: rms error {rms:.2f} deg, take's std {sd:.2f} deg")
        # the mean pose would be off by sd; PCA on the same take must do far better
        if not rms < 0.5 * sd: sys.exit(1)
PY

"$MOCAP" texture --data "$take" --sketch "$take" "${sel[@]}" --method eigen -o "$T/x.bvh" 2>/dev/null
[ $? -eq 2 ] || fail "bad --method not refused"
"$MOCAP" texture --data "$take" --sketch "$take" "${sel[@]}" --method pca --pca-coef guess -o "$T/x.bvh" 2>/dev/null
[ $? -eq 2 ] || fail "bad --pca-coef not refused"
echo ok
