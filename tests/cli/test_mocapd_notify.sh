#!/bin/bash
# SPDX-License-Identifier: MIT
# mocapd and systemd, for real: the sd_notify protocol read off a datagram socket named by
# NOTIFY_SOCKET (READY, STATUS, WATCHDOG while the pipeline runs, RELOADING on SIGHUP,
# STOPPING on SIGTERM); socket activation with a listening socket passed as fd 3; and the
# unit files checked by systemd-analyze verify.
set -u
. "$MOCAP_ROOT/daemon/testlib.sh"
clip=$MOCAP_ROOT/tests/fixtures/walk_cmu07_320x240.y4m.xz
[ -r "$clip" ] || { echo "SKIP: replay fixture $clip is not here"; exit 77; }

python3 - "$MOCAPD" "$TMPDIR" "file:$clip?realtime=1&loop=1" "$MOCAPCTL" <<'EOF' || fail "notify protocol"
import os, signal, socket, subprocess, sys, time
mocapd, tmp, source, ctl = sys.argv[1:]
path = tmp + "/notify"
s = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
s.bind(path)
s.settimeout(0.2)
env = dict(os.environ, NOTIFY_SOCKET=path, WATCHDOG_USEC="1500000")
env.pop("LISTEN_FDS", None)
p = subprocess.Popen([mocapd, "--takes", tmp + "/takes", "--control", tmp + "/control", "--headless",
                      "--config=/dev/null", "--source", source], env=env, stderr=open(tmp + "/notify.log", "w"))
msgs = []
def collect(seconds, until=None):
    end = time.time() + seconds
    while time.time() < end:
        try:
            m = s.recv(4096).decode()
        except socket.timeout:
            continue
        msgs.append(m)
        if until and until in m:
            return True
    return False
assert collect(20, "READY=1"), ("no READY=1", msgs)
ready = [m for m in msgs if "READY=1" in m][0]
assert "STATUS=idle" in ready and "MAINPID=%d" % p.pid in ready, ready
# The watchdog interval is 1.5 s: pings at a third of it while the threads are alive.
n0 = sum("WATCHDOG=1" in m for m in msgs)
collect(3)
pings = sum("WATCHDOG=1" in m for m in msgs) - n0
assert pings >= 3, ("watchdog pings in 3 s:", pings, msgs)
assert any(m.startswith("STATUS=") for m in msgs[1:]), msgs
# A take shows in STATUS.
subprocess.run([ctl, "--control", tmp + "/control", "start", "nt"], check=True, stdout=subprocess.DEVNULL)
assert collect(5, "STATUS=record nt"), ("no STATUS for the take", msgs[-5:])
subprocess.run([ctl, "--control", tmp + "/control", "stop"], check=True, stdout=subprocess.DEVNULL)
p.send_signal(signal.SIGHUP)
assert collect(5, "RELOADING=1"), ("no RELOADING=1", msgs[-5:])
assert collect(5, "READY=1"), ("no READY=1 after the reload", msgs[-5:])
p.send_signal(signal.SIGTERM)
assert collect(10, "STOPPING=1"), ("no STOPPING=1", msgs[-5:])
assert p.wait(20) == 0, "exit status"
assert os.path.isdir(tmp + "/takes/nt"), "the take was not saved"

# Socket activation: a listening socket as fd 3 with LISTEN_FDS/LISTEN_PID, as systemd passes it.
ls = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
ls.bind(tmp + "/activated")
ls.listen(4)
pid = os.fork()
if pid == 0:
    os.dup2(ls.fileno(), 3)
    env = dict(os.environ, LISTEN_FDS="1", LISTEN_PID=str(os.getpid()))
    env.pop("NOTIFY_SOCKET", None)
    err = os.open(tmp + "/activated.log", os.O_WRONLY | os.O_CREAT, 0o644)
    os.dup2(err, 2)
    os.execve(mocapd, [mocapd, "--takes", tmp + "/takes", "--control", tmp + "/unused",
                       "--headless", "--config=/dev/null", "--source", source], env)
ls.close()
ok = False
for _ in range(100):
    r = subprocess.run([ctl, "--control", tmp + "/activated", "status"], capture_output=True, text=True)
    if r.returncode == 0 and r.stdout.startswith("ok {"):
        ok = True
        break
    time.sleep(0.1)
os.kill(pid, signal.SIGTERM)
_, st = os.waitpid(pid, 0)
assert ok, ("no answer on the passed socket", open(tmp + "/activated.log").read())
assert not os.path.exists(tmp + "/unused"), "--control was bound despite the passed socket"
assert "socket from systemd" in open(tmp + "/activated.log").read()
assert os.WIFEXITED(st) and os.WEXITSTATUS(st) == 0, st
EOF

# The units as installed, checked by systemd itself.
if command -v systemd-analyze >/dev/null; then
	u=$TMPDIR/units
	mkdir -p "$u"
	sed "s|@BINDIR@|$MOCAP_ROOT/$BUILD|g" "$MOCAP_ROOT/systemd/mocapd.service.in" >"$u/mocapd.service"
	cp "$MOCAP_ROOT/systemd/mocapd.socket" "$u/"
	(cd "$u" && systemd-analyze verify ./mocapd.service ./mocapd.socket) >"$TMPDIR/verify" 2>&1 ||
		fail "systemd-analyze verify: $(cat "$TMPDIR/verify")"
	score=$(cd "$u" && systemd-analyze security --offline=yes ./mocapd.service 2>/dev/null |
		sed -n 's/.*Overall exposure level for mocapd.service: \([0-9.]*\).*/\1/p')
	echo "systemd-analyze security: exposure $score"
	[ -n "$score" ] && awk -v s="$score" 'BEGIN { exit !(s <= 2.0) }' || fail "exposure $score above 2.0"
else
	echo "note: systemd-analyze not installed; unit check skipped"
fi
echo PASS
