#!/bin/bash
# SPDX-License-Identifier: MIT
# Seeds for fuzz_mocapd_config: the shipped /etc/mocapd.conf, every key of `mocapd --help`
# with the first value its line names, the configs of tests/cli/test_mocapd_config.sh, and
# hand-made edge cases (sections, ':' and inline comments, indentation, CRLF, a BOM, long
# lines, a NUL, numbers that wrap or overflow).
# Usage: mocapd_config.sh OUTDIR
set -eu
out=$1
mkdir -p "$out"
. tests/fuzz/seeds/heredoc.sh
cp systemd/mocapd.conf "$out/shipped.conf"
# "  paths=P   ..." and "  record_frames=yes|no ..." of the usage text in daemon/mocapd.c
sed -n 's/^\t"  \([a-z_]*\)=\([^ |"]*\).*/\1 = \2/p' daemon/mocapd.c |
	sed 's/= WxH$/= 640x480/; s/= [NPS]$/= 2/; s/= [A-Z][A-Za-z.]*$/= \/tmp\/x/' >"$out/help.conf"
for name in good.conf bad.conf; do
	heredoc tests/cli/test_mocapd_config.sh "$name" >"$out/$name"
done
printf '[other]\npaths = 99\n[mocapd]\npaths: 4\n; c\n# c\nsketch = /s.bvh ; inline\n' >"$out/sections.conf"
printf '\xef\xbb\xbfsource = auto\r\ntakes = /tmp/t\r\n  paths = 5\r\n\tring_frames = 16\r\n' >"$out/crlf.conf"
printf 'paths = 3\0junk\n' >"$out/nul.conf"
printf 'source = %0250d\n' 0 >"$out/long.conf"
printf 'paths = -18446744073709551615\nmax_size = -4294966656x480\nwatchdog_stale_s = 4294967297\n' >"$out/wrap.conf"
printf 'body_background = flat:nan\nbody_background = flat: 1e2\ncalibrate_frames = +30\n' >"$out/float.conf"
printf 'control = /%0120d\ntakes =\n[mocapd\n=x\n' 0 >"$out/odd.conf"
# leading zeros past 32 digits (the fuzzer's own check once had 32-byte buffers for them)
printf 'max_size=640x%0100d\npaths=%0080d\n' 480 3 >"$out/zeros.conf"
