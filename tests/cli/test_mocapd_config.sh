#!/bin/bash
# SPDX-License-Identifier: MIT
# mocapd's configuration file: a good one starts the daemon; a bad one stops it at once
# (exit 2) with one line naming the file, the line and the reason, for every kind of
# refusal: unknown keys, out-of-range, negative, huge or trailing-garbage numbers, NaN,
# values too long for their field, lines too long for libinih, NUL bytes, indented lines
# that inih would have glued to the previous value, and a later error not reported with
# an earlier line's number.
set -u
. "$MOCAP_ROOT/daemon/testlib.sh"
C=$TMPDIR/conf
mkdir -p "$C"

cat >"$C/good.conf" <<'CONF'
# mocapd test configuration
[mocapd]
source = auto
paths = 2
  ring_frames = 16
sketch = /nonexistent/s.bvh   # the sketch is checked when texturing, not here
max_size = 640x480
[other-program]
paths = 999
CONF
"$MOCAPD" --config "$C/good.conf" --takes "$TAKES" --control "$CONTROL" --headless \
	>>"$LOG" 2>&1 &
PID=$!
wait_for "ctl status >/dev/null 2>&1" 100 || fail "mocapd did not start with good.conf"
kill -TERM "$PID"
wait "$PID" 2>/dev/null
PID=

cat >"$C/bad.conf" <<'CONF'
[mocapd]
paths = 3
paths = -18446744073709551615
CONF

# expect FILE LINE WORD: mocapd refuses FILE with exit 2 and one line "FILE:LINE: ...WORD..."
expect() {
	local out rc
	out=$("$MOCAPD" --config "$C/$1" --takes "$TAKES" --control "$CONTROL" --headless 2>&1)
	rc=$?
	[ "$rc" = 2 ] || fail "$1: exit $rc, not 2 ($out)"
	[ "$(printf '%s\n' "$out" | wc -l)" = 1 ] || fail "$1: not one line: $out"
	case $out in
	*"$C/$1:$2: "*"$3"*) ;;
	*) fail "$1: want line $2 and '$3', got: $out" ;;
	esac
}
conf() { printf "$2" >"$C/$1"; }
expect bad.conf 3 "bad value"
conf wrap-size.conf 'max_size = -4294966656x480\n'
expect wrap-size.conf 1 "bad value"
conf huge.conf '\n\nwatchdog_stale_s = 4294967297\n'
expect huge.conf 3 "bad value"
conf plus.conf 'calibrate_frames = +30\n'
expect plus.conf 1 "bad value"
conf garbage.conf 'ring_frames = 8 frames\n'
expect garbage.conf 1 "bad value"
conf nan.conf 'body_background = flat:nan\n'
expect nan.conf 1 "bad value"
conf unknown.conf '[mocapd]\ncolour = red\n'
expect unknown.conf 2 "unknown key"
conf long.conf "source = $(printf '%0300d' 0)\n"
expect long.conf 1 "too long"
conf control.conf "control = /run/$(printf '%0120d' 0)\n"
expect control.conf 1 "too long"
conf empty.conf 'takes =\n'
expect empty.conf 1 "takes"
conf nul.conf 'paths = 3\0junk\n'
expect nul.conf 1 "NUL"
conf syntax.conf 'paths = 3\n[mocapd\n'
expect syntax.conf 2 "not an INI line"
# The first error is the one named, with its own line (an error on line 2 was once
# reported with the text of a later line's).
conf two.conf 'paths = 3\npaths = 99\nring_frames = 1\n'
expect two.conf 2 "paths"
# A flag names itself: the same checks apply.
out=$("$MOCAPD" --config=/dev/null --paths=-4294967295 2>&1) && fail "--paths=-4294967295 was accepted"
case $out in *paths*) ;; *) fail "--paths error does not name the key: $out" ;; esac
echo "ok: good config starts, 15 bad ones refused with file:line"
