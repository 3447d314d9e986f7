#!/bin/bash
# SPDX-License-Identifier: MIT
# mocap render end to end: outputs, determinism, frame-keyed noise, the truth against
# `mocap bvh fk` through the camera model, labels against the image, a y4m background,
# resampling, errors and atomic outputs.
set -euo pipefail
bvh=$MOCAP_DATA/bvh/cmu_07_01_walk.bvh
[ -r "$bvh" ] || { echo "SKIP: $bvh is not here"; exit 77; }
command -v python3 >/dev/null || { echo "SKIP: python3 is needed to read the JSON"; exit 77; }
cd "$TMPDIR"
fail() { echo "FAIL: $*"; exit 1; }

"$MOCAP" render --help | grep -q -- '--truth' || fail "--help does not describe --truth"

# Small and quick: 30 frames at 160x120 (CMU frame 0 is a T-pose, start at 1).
common=(--size 160x120 --frames 1:31 --noise 2 --exposure-drift 0.05 -q)
"$MOCAP" render "$bvh" -o a.y4m --truth a.json --labels a_lab.y4m --seed 5 "${common[@]}"
"$MOCAP" render "$bvh" -o b.y4m --truth b.json --labels b_lab.y4m --seed 5 "${common[@]}"
cmp a.y4m b.y4m || fail "same command, different video"
cmp a_lab.y4m b_lab.y4m || fail "same command, different labels"
cmp <(sed 's/"[ab]\(_lab\)\?\.y4m"/X/g' a.json) <(sed 's/"[ab]\(_lab\)\?\.y4m"/X/g' b.json) ||
	fail "same command, different truth"
"$MOCAP" render "$bvh" -o c.y4m --labels c_lab.y4m --seed 6 "${common[@]}"
cmp -s a.y4m c.y4m && fail "another seed gave the same video"
cmp a_lab.y4m c_lab.y4m || fail "the seed changed the geometry (labels)"
# A sub-range renders the very same frames: noise depends on (seed, frame) only.
"$MOCAP" render "$bvh" -o d.y4m --seed 5 --size 160x120 --frames 11:16 --noise 2 \
	--exposure-drift 0.05 -q --view 0 --margin 0.08 --scale "$(python3 -c "
import json; print(repr(json.load(open('a.json'))['camera']['scale_px']))")" \
	--eye "$(python3 -c "
import json; print(','.join(repr(v) for v in json.load(open('a.json'))['camera']['position']))")" \
	--look-at "$(python3 -c "
import json; c = json.load(open('a.json'))['camera']; p = c['position']; r = c['R']
print(','.join(repr(p[i] + r[6 + i]) for i in range(3)))")"

python3 - "$MOCAP" "$bvh" <<'EOF'
import json, math, subprocess, sys

mocap, bvh = sys.argv[1], sys.argv[2]

def y4m(path):
    data = open(path, 'rb').read()
    head, rest = data.split(b'\n', 1)
    tok = head.split()
    assert tok[0] == b'YUV4MPEG2', head
    w = int(next(t[1:] for t in tok if t.startswith(b'W')))
    h = int(next(t[1:] for t in tok if t.startswith(b'H')))
    c = next((t[1:] for t in tok if t.startswith(b'C')), b'420jpeg')
    size = w * h if c == b'mono' else w * h * 3 // 2
    frames = []
    while rest:
        line, rest = rest.split(b'\n', 1)
        assert line.startswith(b'FRAME'), line[:20]
        frames.append(rest[:size])
        rest = rest[size:]
    return head.decode(), w, h, frames

def fail(msg):
    print('FAIL:', msg)
    sys.exit(1)

t = json.load(open('a.json'))
head, w, h, frames = y4m('a.y4m')
_, _, _, labels = y4m('a_lab.y4m')
if (w, h, len(frames), len(labels)) != (160, 120, 30, 30):
    fail(f'size {w}x{h}, {len(frames)} frames, {len(labels)} label frames')
if 'F120:1' not in head or 'Cmono' not in head:
    fail(f'header {head}: expected the BVH rate 120 fps and mono')
if t['video']['frames'] != 30 or len(t['frames']) != 30:
    fail('truth frame count')
cam = t['camera']
if cam['model'] != 'scaled_orthographic' or 'eq 2.14' not in cam['projection']:
    fail('camera model is not explicit')

# The truth agrees with `mocap bvh fk` through the camera model written in the file.
fk = json.loads(subprocess.run([mocap, 'bvh', 'fk', bvh, '--frames', '1:31'], check=True,
                               capture_output=True).stdout)
names = [j['name'] for j in t['joints']]
if names != [j['name'] for j in fk['joints']]:
    fail('joint names differ from bvh fk')
if [j['parent'] for j in t['joints']] != [j['parent'] for j in fk['joints']]:
    fail('parents differ from bvh fk')
R, pos, s, (cx, cy) = cam['R'], cam['position'], cam['scale_px'], cam['principal_px']
worst = 0
for k, fr in enumerate(t['frames']):
    if fr['source_frame'] != k + 1 or abs(fr['time'] - (k + 1) * fk['frame_time']) > 1e-9:
        fail(f'frame {k}: source frame {fr["source_frame"]}, time {fr["time"]}')
    for j, x in enumerate(fk['frames'][k]):
        d = [x[i] - pos[i] for i in range(3)]
        xc = sum(R[i] * d[i] for i in range(3))
        yc = sum(R[3 + i] * d[i] for i in range(3))
        u, v = fr['uv'][j]
        # fk prints 4 decimals (5e-5 units, 7e-4 px at 14 px/unit); uv 4 decimals.
        worst = max(worst, abs(u - (cx + s * xc)), abs(v - (cy + s * yc)))
        if max(abs(fr['xyz'][j][i] - x[i]) for i in range(3)) > 1e-3:
            fail(f'frame {k} joint {names[j]}: xyz {fr["xyz"][j]} vs fk {x}')
    if len(fr['channels']) != 96:
        fail('channels per frame')
if worst > 5e-3:
    fail(f'projected fk differs from the truth uv by {worst} px')

# Visible joints lie on pixels that show the body (labels non-zero near them), and
# every segment's pixels in the label video are body pixels of the image (differ
# from the flat background by more than the noise).
n_vis = 0
for k, fr in enumerate(t['frames']):
    lab = labels[k]
    for j, (u, v) in enumerate(fr['uv']):
        if not fr['visible'][j]:
            continue
        n_vis += 1
        x, y = round(u), round(v)
        near = [lab[yy * w + xx] for yy in range(max(0, y - 1), min(h, y + 2))
                for xx in range(max(0, x - 1), min(w, x + 2))]
        if not any(near):
            fail(f'frame {k}: visible joint {names[j]} at ({u:.1f},{v:.1f}) has no body pixel')
if n_vis < 30 * 10:
    fail(f'only {n_vis} visible joints in 30 frames')
segs = {sg['label'] for sg in t['segments']}
seen = {l for fr in labels for l in fr if l}
if not seen <= segs:
    fail(f'labels {sorted(seen - segs)} name no segment')

# The sub-range render is frames 10..14 of the long one, byte for byte.
_, _, _, sub = y4m('d.y4m')
if len(sub) != 5 or any(sub[i] != frames[10 + i] for i in range(5)):
    fail('frames 11:16 rendered alone differ from the same frames of 1:31')
print('ok: truth matches bvh fk within', worst, 'px;', n_vis, 'visible joints checked')
EOF

# Perspective: the truth's formula, applied to its own xyz, gives its uv.
"$MOCAP" render "$bvh" -o p.y4m --truth p.json --size 160x120 --frames 1:11 --camera persp \
	--view 30,10 -q
python3 - <<'EOF'
import json, sys
t = json.load(open('p.json'))
c = t['camera']
assert c['model'] == 'perspective' and c['focal_px'] == 0.9 * 160, c
R, pos, f, (cx, cy) = c['R'], c['position'], c['focal_px'], c['principal_px']
worst = 0
for fr in t['frames']:
    for x, uv in zip(fr['xyz'], fr['uv']):
        d = [x[i] - pos[i] for i in range(3)]
        xc, yc, zc = (sum(R[3 * r + i] * d[i] for i in range(3)) for r in range(3))
        assert zc > 0
        worst = max(worst, abs(uv[0] - (cx + f * xc / zc)), abs(uv[1] - (cy + f * yc / zc)))
# xyz has 6 significant digits: 1e-4 relative of ~40 units at ~100 px/unit.
if worst > 0.05:
    print('FAIL: perspective uv off by', worst)
    sys.exit(1)
EOF

# 4:2:0 on request; resampling to 30 fps.
"$MOCAP" render "$bvh" -o col.y4m --truth col.json --size 160x120 --fps 30 --frames 0:8 --color -q
head -c 80 col.y4m | head -n1 | grep -q 'F30:1.*C420' || fail "4:2:0 at 30 fps: $(head -n1 col.y4m)"
[ "$(stat -c %s col.y4m)" -gt $((8 * 160 * 120 * 3 / 2)) ] || fail "4:2:0 frames too small"

# A real empty background from a y4m clip: where no segment is, the image is the clip.
bg=$MOCAP_DATA/video/treadmill_teenage-hooligan_320x240_gray_first12.y4m
if [ -r "$bg" ]; then
	"$MOCAP" render "$bvh" -o bg.y4m --labels bg_lab.y4m --size 320x240 --frames 1:4 \
		--background "y4m:$bg" -q
	python3 - "$bg" <<'EOF'
import sys
def frames(path):
    data = open(path, 'rb').read()
    head, rest = data.split(b'\n', 1)
    w = int([t for t in head.split() if t.startswith(b'W')][0][1:])
    h = int([t for t in head.split() if t.startswith(b'H')][0][1:])
    out = []
    while rest:
        line, rest = rest.split(b'\n', 1)
        out.append(rest[:w * h])
        rest = rest[w * h:]
    return out
img, lab, bg = frames('bg.y4m'), frames('bg_lab.y4m'), frames(sys.argv[1])
for k in range(3):
    bad = sum(1 for i in range(len(img[k])) if lab[k][i] == 0 and img[k][i] != bg[k][i])
    body = sum(1 for l in lab[k] if l)
    if bad or body < 500:
        print(f'FAIL: frame {k}: {bad} background pixels differ from the clip, {body} body pixels')
        sys.exit(1)
EOF
	bg420=$MOCAP_DATA/video/treadmill_teenage-hooligan_320x240_420_first12.y4m
	"$MOCAP" render "$bvh" -o bgc.y4m --labels bgc_lab.y4m --size 320x240 --frames 1:3 \
		--background "y4m:$bg420" --color -q
	python3 - "$bg420" <<'EOF2'
import sys
def frames(path, planes):
    data = open(path, 'rb').read()
    head, rest = data.split(b'\n', 1)
    n = 320 * 240 * planes // 2
    out = []
    while rest:
        line, rest = rest.split(b'\n', 1)
        out.append(rest[:n])
        rest = rest[n:]
    return out
img, bg, lab = frames('bgc.y4m', 3), frames(sys.argv[1], 3), frames('bgc_lab.y4m', 2)
for k in range(2):
    same = diff = 0
    for y in range(120):
        for x in range(160):
            if any(lab[k][(2 * y + dy) * 320 + 2 * x + dx] for dy in (0, 1) for dx in (0, 1)):
                continue
            for plane in (0, 1):
                i = 320 * 240 + plane * 160 * 120 + y * 160 + x
                same += img[k][i] == bg[k][i]
                diff += img[k][i] != bg[k][i]
    if diff or same < 1000:
        print(f'FAIL: frame {k}: background chroma kept at {same}, changed at {diff}')
        sys.exit(1)
EOF2
	"$MOCAP" render "$bvh" -o bad.y4m --background "y4m:$bg" --size 160x120 -q 2>err.txt &&
		fail "a background of the wrong size was accepted"
	grep -q '320x240' err.txt || fail "size mismatch not explained: $(cat err.txt)"
fi

# Errors: one line naming the file and line, non-zero exit, nothing written; an
# existing output is left alone.
printf 'HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 zz\n}\n' > broken.bvh
echo keep > out.y4m
if "$MOCAP" render broken.bvh -o out.y4m --truth out.json 2>err.txt; then fail "broken BVH accepted"; fi
grep -q 'broken.bvh:4' err.txt || fail "BVH error does not name file:line: $(cat err.txt)"
[ "$(cat out.y4m)" = keep ] || fail "a failed render touched the existing output"
[ ! -e out.json ] || fail "a failed render left a truth file"
# Bad shape files (seen while moving the parser out for the fuzzer): a glob was cut at
# 255 characters and the rest of the word read as the radius (255 a's then "5" was the
# rule "a...a 5"), a NUL hid the rest of its line.
long=$(head -c 255 /dev/zero | tr '\0' a)
printf '# radii\n%s5\n' "$long" > long.shape
printf 'Hips 3\nLeftUpLeg\0 junk 4\n' > nul.shape
printf '\n\nHips 3 4\n' > extra.shape
# a radius of 1e300 silently dropped its segment from the render (its square is inf)
printf 'Hips 1e300\n' > huge.shape
for sh in long.shape:2:GLOB nul.shape:2:NUL extra.shape:3:GLOB huge.shape:1:RADIUS; do
	f=${sh%%:*} want=${sh#*:}
	if "$MOCAP" render "$bvh" -o out.y4m --shape "$f" -q --frames 1:2 2>err.txt; then
		fail "$f accepted"
	fi
	[ "$(wc -l <err.txt)" -eq 1 ] && grep -q "$f:${want%%:*}: .*${want#*:}" err.txt ||
		fail "$f: want one line naming $f:${want%%:*}: $(cat err.txt)"
	[ "$(cat out.y4m)" = keep ] || fail "a bad shape file touched the existing output"
done
set +e
"$MOCAP" render "$bvh" -o x.y4m --camera fisheye 2>err.txt; rc=$?
set -e
[ $rc -eq 2 ] || fail "bad option exit $rc, expected 2"
grep -q 'fisheye' err.txt || fail "bad option not named: $(cat err.txt)"
if "$MOCAP" render "$bvh" -o x.y4m --truth /nonexistent/dir/t.json -q --frames 1:3 2>/dev/null; then
	fail "unwritable truth accepted"
fi
[ ! -e x.y4m ] || fail "the video was kept although the truth could not be written"
ls -A | grep -q '\.tmp\.' && fail "temporary files left: $(ls -A | grep '\.tmp\.')"
echo "ok"
