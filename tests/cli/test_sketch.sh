#!/bin/bash
# SPDX-License-Identifier: MIT
# mocap sketch: keys land exactly on their frames, the curve between them is the
# Catmull-Rom cubic (checked against an independent evaluation), unkeyed channels keep the
# skeleton's first frame, the shipped default sketch builds, and bad keys files fail with
# a "file:line" message and leave an existing output alone.
set -u
fail() { echo "FAIL: $*"; exit 1; }
command -v python3 >/dev/null || { echo "SKIP: python3 missing"; exit 77; }
T=$TMPDIR
skel=$MOCAP_ROOT/data/cmu_skeleton.bvh

"$MOCAP" sketch --help | grep -q 'Catmull-Rom' || fail "--help"
"$MOCAP" sketch >/dev/null 2>&1; [ $? -eq 2 ] || fail "no arguments should be a usage error"

cat >"$T/k.keys" <<EOF
# a test
skeleton $skel
fps 10
duration 3
LeftUpLeg.Xrotation  0:-20 0.5:30 1.5:10 2:40
Hips.Yposition       1:12
EOF
"$MOCAP" sketch "$T/k.keys" -o "$T/k.bvh" 2>"$T/log" || fail "sketch: $(cat "$T/log")"
"$MOCAP" bvh info "$T/k.bvh" | grep -q 'frames: *31' || fail "want 31 frames (3 s at 10 fps + 1)"
python3 - "$T/k.bvh" <<'EOF' || fail "values"
import sys
lines = open(sys.argv[1]).read().split("\n")
hier = lines[:lines.index("MOTION")]
names, chans = [], []
for l in hier:
    w = l.split()
    if w and w[0] in ("ROOT", "JOINT"):
        names.append(w[1])
    if w and w[0] == "CHANNELS":
        chans += [names[-1] + "." + c for c in w[2:]]
frames = [list(map(float, l.split())) for l in lines[lines.index("MOTION") + 3:] if l.strip()]
col = lambda n: [f[chans.index(n)] for f in frames]
leg, y = col("LeftUpLeg.Xrotation"), col("Hips.Yposition")
t = [0, 0.5, 1.5, 2]; v = [-20, 30, 10, 40]
def cr(x):   # non-uniform Catmull-Rom, one-sided end tangents, held outside the keys
    if x <= t[0]: return v[0]
    if x >= t[-1]: return v[-1]
    i = max(k for k in range(3) if t[k] <= x)
    m = lambda k: (v[min(k+1,3)] - v[max(k-1,0)]) / (t[min(k+1,3)] - t[max(k-1,0)])
    h = t[i+1] - t[i]; s = (x - t[i]) / h
    return ((2*s**3 - 3*s**2 + 1) * v[i] + (s**3 - 2*s**2 + s) * h * m(i)
            + (-2*s**3 + 3*s**2) * v[i+1] + (s**3 - s**2) * h * m(i+1))
# Keys exactly on their frames; between them the cubic (to the written precision).
for f, want in ((0, -20), (5, 30), (15, 10), (20, 40)):
    assert abs(leg[f] - want) < 1e-6, (f, leg[f], want)
for f in range(31):
    assert abs(leg[f] - cr(f / 10)) < 1e-6, (f, leg[f], cr(f / 10))
assert all(abs(x - 40) < 1e-9 for x in leg[20:]), "held after the last key"
assert all(abs(x - 12) < 1e-9 for x in y), "one key: constant"
# Untouched channels keep the skeleton's first frame (zeros, Hips X/Z positions 0).
assert all(f[chans.index("RightArm.Zrotation")] == 0 for f in frames)
# The curve is smooth: no step larger than the steepest slope allows.
assert max(abs(b - a) for a, b in zip(leg, leg[1:])) < 15
EOF

# The shipped default sketch builds and suits the daemon's texturing selections.
"$MOCAP" sketch "$MOCAP_ROOT/data/default_sketch.keys" -o "$T/default.bvh" 2>/dev/null || fail "default sketch"
"$MOCAP" bvh info "$T/default.bvh" | grep -q 'joints: *31 (1 root: Hips)' || fail "default sketch skeleton"

# Errors: file and line, exit 1, output untouched.
echo keep >"$T/out.bvh"
expect_error() { # want-text keys-line...
	local want=$1; shift
	printf '%s\n' "skeleton $skel" "$@" >"$T/bad.keys"
	"$MOCAP" sketch "$T/bad.keys" -o "$T/out.bvh" 2>"$T/err"; rc=$?
	[ $rc -eq 1 ] || fail "'$*': exit $rc"
	grep -q "$want" "$T/err" || fail "'$*': message $(cat "$T/err")"
	[ "$(cat "$T/out.bvh")" = keep ] || fail "'$*': the output was touched"
}
expect_error 'bad.keys:2: key times must increase' 'LeftUpLeg.Xrotation 0:1 0:2'
expect_error 'bad.keys:2: .*not TIME:VALUE' 'LeftUpLeg.Xrotation 0:1 x'
expect_error 'bad.keys:3: the skeleton .* has no channel Nope.Xrotation' 'fps 30' 'Nope.Xrotation 0:1'
expect_error 'bad.keys:2: unknown setting' 'tempo 3'
expect_error 'bad.keys:3: LeftLeg.Xrotation already has keys (line 2)' 'LeftLeg.Xrotation 0:1' 'LeftLeg.Xrotation 1:1'
expect_error 'no keys' 'fps 30'
# values near 1e308 overflowed the spline (the BVH writer then refused the frames without
# naming the keys line), and times are bounded as the synth steps are
expect_error 'bad.keys:2: .*not TIME:VALUE (0 <= time <= 1e+06 s' 'LeftUpLeg.Xrotation 0:1e308 1:-1e308 2:1e308'
expect_error 'bad.keys:2: .*not TIME:VALUE' 'LeftUpLeg.Xrotation 0:1 2e6:3'
# Seen while moving the parser out for the fuzzer: a NUL byte silently dropped the rest
# of the file.
printf 'skeleton %s\nLeftLeg.Xrotation 0:1\0\nNope.Xrotation 0:1\n' "$skel" >"$T/nul.keys"
"$MOCAP" sketch "$T/nul.keys" -o "$T/out.bvh" 2>"$T/err" && fail "a NUL byte accepted"
grep -q 'nul.keys:2: a NUL byte' "$T/err" || fail "NUL: message $(cat "$T/err")"
[ "$(cat "$T/out.bvh")" = keep ] || fail "NUL: the output was touched"
# Each keys line once took a fixed 16 KB for 1024 keys: 100000 one-key lines asked for
# 1.6 GB before any check ran (peak RSS 857 MB measured with the old parser). Now they
# cost their text (87 MB peak, the program's own size; under 300 MB with ASan too); the
# error names the first unknown channel.
awk 'BEGIN { for (i = 0; i < 100000; i++) printf "J%d.Xrotation 0:1\n", i }' >"$T/many.keys"
python3 - "$MOCAP" "$T/many.keys" "$skel" "$T/out.bvh" "$T/err" <<'EOF' || fail "100000 keys lines"
import resource, subprocess, sys
mocap, keys, skel, out, err = sys.argv[1:]
with open(err, "w") as e:
    rc = subprocess.call([mocap, "sketch", keys, "--skeleton", skel, "-o", out], stderr=e)
peak_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
msg = open(err).read()
assert rc == 1 and "many.keys:1: the skeleton" in msg and "no channel J0.Xrotation" in msg, (rc, msg[:300])
assert peak_mb < 300, f"peak RSS {peak_mb:.0f} MB"
EOF
ls -a "$T" | grep -q '\.tmp\.' && fail "a temporary file was left"
echo PASS
