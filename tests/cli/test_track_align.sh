#!/bin/bash
# SPDX-License-Identifier: MIT
# mocap track --background take --align-background: the first 12 frames of the treadmill clip
# (a fixed camera) shifted by known whole pixels, as a camera that shakes would; the shifts
# are found (the kept frames' against their median on the stderr line, every tracked frame's
# against the background in the log), the model's IoU with the foreground is higher than without the alignment, and the
# option without --background take is a usage error.
set -u
fail() { echo "FAIL: $*"; exit 1; }
clip12=$MOCAP_DATA/video/treadmill_teenage-hooligan_320x240_gray_first12.y4m
skel131=$MOCAP_DATA/bvh/cmu_131_01_mj_start-walk-stop.bvh
[ -f "$clip12" ] && [ -f "$skel131" ] || { echo "SKIP: no $clip12 or $skel131"; exit 77; }
command -v python3 >/dev/null || { echo "SKIP: no python3"; exit 77; }
t=$TMPDIR

"$MOCAP" track --help | grep -q -- "--align-background" || fail "track --help names --align-background"
"$MOCAP" track "$clip12" --init "$skel131" --init-box 107,10,232,239 -o "$t/keep.bvh" --align-background \
	2> "$t/err"
[ $? = 2 ] && grep -q -- "--background take" "$t/err" || fail "--align-background without take: $(cat "$t/err")"

# Frame k moved by (dx, dy) whole pixels (edges replicated): the scene point x is at x + d.
python3 - "$clip12" "$t/shaken.y4m" <<'PY' || fail "making the shaken clip"
import sys
SHIFTS = [(0, 0), (2, -1), (-2, 1), (1, 2), (-1, -2), (3, 0), (0, 3), (-3, -1), (2, 2), (-2, 0), (1, -3), (0, 1)]
data = open(sys.argv[1], "rb").read()
head, rest = data.split(b"\n", 1)
w = int([p for p in head.split() if p.startswith(b"W")][0][1:])
h = int([p for p in head.split() if p.startswith(b"H")][0][1:])
out = [head + b"\n"]
pos = 0
for k, (dx, dy) in enumerate(SHIFTS):
    assert rest[pos:pos + 6] == b"FRAME\n"
    f = rest[pos + 6:pos + 6 + w * h]
    pos += 6 + w * h
    g = bytearray(w * h)
    for y in range(h):
        sy = min(max(y - dy, 0), h - 1)
        row = f[sy * w:(sy + 1) * w]
        for x in range(w):
            g[y * w + x] = row[min(max(x - dx, 0), w - 1)]
    out += [b"FRAME\n", bytes(g)]
open(sys.argv[2], "wb").write(b"".join(out))
PY

for mode in plain align; do
	extra=()
	[ $mode = align ] && extra=(--align-background)
	"$MOCAP" track "$t/shaken.y4m" --init "$skel131" --init-box 107,10,232,239 -o "$t/$mode.bvh" \
		--log "$t/$mode.jsonl" --background take "${extra[@]}" 2> "$t/$mode.err" \
		|| fail "track the shaken clip ($mode): $(cat "$t/$mode.err")"
done
# The kept frames' shifts against the estimate's view (their per-pixel median, near the middle
# of the shifts) span 6 px in x and in y, as the shifts do: measured 5.61 and 6.03. The
# median of 12 frames with a walker over a third of the columns, and the robust weights alone
# to keep him out (nothing is known of him yet), leave this fit the least accurate: 0.5 px.
python3 - "$t/align.err" <<'PY' || fail "kept frames' shifts: $(cat "$t/align.err")"
import re, sys
m = re.search(r"registered to their median: shift x (\S+)\.\.(\S+), y (\S+)\.\.(\S+) px", open(sys.argv[1]).read())
lo_x, hi_x, lo_y, hi_y = map(float, m.groups())
assert abs(hi_x - lo_x - 6) < 0.5 and abs(hi_y - lo_y - 6) < 0.5, m.group(0)
assert max(abs(lo_x), abs(hi_x), abs(lo_y), abs(hi_y)) < 4.5, m.group(0)
PY
grep -q "background registered: shift x" "$t/align.err" || fail "no registration summary: $(cat "$t/align.err")"
grep -q "background registered" "$t/plain.err" && fail "registered without --align-background"
python3 - "$t/plain.jsonl" "$t/align.jsonl" <<'PY' || fail "shifts or IoU"
import json, sys
SHIFTS = [(0, 0), (2, -1), (-2, 1), (1, 2), (-1, -2), (3, 0), (0, 3), (-3, -1), (2, 2), (-2, 0), (1, -3), (0, 1)]
plain = [json.loads(l) for l in open(sys.argv[1])]
align = [json.loads(l) for l in open(sys.argv[2])]
assert len(plain) == len(align) == 12
assert all("shift" not in d for d in plain)
# Each frame's shift against the background (the kept frames' median view) is the whole
# pixels given plus one offset (that view's), taken here as the median of the differences.
# But the clip's own frames 3-11 sit 0.15-0.26 px from its frames 0-2 already (trk_bgalign on
# the unshifted clip; its first 3 frames are another take, data README): measured within
# 0.27 px of that.
diff = sorted((d["shift"][0] - s[0], d["shift"][1] - s[1]) for d, s in zip(align, SHIFTS))
ox = sorted(a for a, b in diff)[6]
oy = sorted(b for a, b in diff)[6]
err = max(max(abs(d["shift"][0] - ox - s[0]), abs(d["shift"][1] - oy - s[1])) for d, s in zip(align, SHIFTS))
ip = sum(d["iou"] for d in plain[1:]) / 11
ia = sum(d["iou"] for d in align[1:]) / 11
print(f"worst shift error {err:.3f} px; mean IoU {ip:.2f} unaligned, {ia:.2f} aligned")
lp = sum(1 for d in plain if d.get("lost"))
la = sum(1 for d in align if d.get("lost"))
print(f"lost: {lp} unaligned, {la} aligned")
# Measured: mean IoU 0.41 unaligned, 0.50 aligned; 11 and 4 of 11 frames lost.
assert err < 0.35, err
assert ia > ip + 0.05, (ip, ia)
assert la < lp, (lp, la)
PY
exit 0
