# SPDX-License-Identifier: MIT
# Helpers the mocapd tests share (sourced): start a daemon on a private socket and takes
# directory under TMPDIR, talk to it with mocapctl, and always stop it on exit.
MOCAPD=$MOCAP_ROOT/$BUILD/mocapd
MOCAPCTL=$MOCAP_ROOT/$BUILD/mocapctl
TAKES=$TMPDIR/takes
CONTROL=$TMPDIR/control
LOG=$TMPDIR/mocapd.log
PID=
fail() { echo "FAIL: $*"; [ -r "$LOG" ] && tail -n 20 "$LOG"; exit 1; }
cleanup() { [ -n "$PID" ] && kill -KILL "$PID" 2>/dev/null; wait 2>/dev/null; }
trap cleanup EXIT
[ -x "$MOCAPD" ] && [ -x "$MOCAPCTL" ] || { echo "SKIP: $MOCAPD or $MOCAPCTL not built"; exit 77; }
command -v python3 >/dev/null || { echo "SKIP: python3 (for JSON checks) missing"; exit 77; }

ctl() { "$MOCAPCTL" --control "$CONTROL" "$@"; }
# wait_for 'shell test' [tenths of a second, default 100]
wait_for() {
	local i
	for ((i = 0; i < ${2:-100}; i++)); do
		eval "$1" && return 0
		sleep 0.1
	done
	return 1
}
json_ok() { python3 -c 'import json,sys; json.loads(sys.argv[1])' "$1" 2>/dev/null; }
# daemon_start [flags]: starts mocapd in the background and waits for its socket.
daemon_start() {
	"$MOCAPD" --takes "$TAKES" --control "$CONTROL" --headless --config=/dev/null "$@" >>"$LOG" 2>&1 &
	PID=$!
	wait_for "ctl status >/dev/null 2>&1" 100 || fail "mocapd did not answer on $CONTROL"
}
