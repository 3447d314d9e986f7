#!/bin/bash
# SPDX-License-Identifier: MIT
# The BVH reader under a comma-decimal locale: builds de_DE.UTF-8 with localedef into a
# scratch LOCPATH and runs the reader's unit test there (its check_locale case).
set -u
command -v localedef >/dev/null || { echo "SKIP: localedef not installed (Debian package locales)"; exit 77; }
test_bin=$MOCAP_ROOT/$BUILD/tests/test_motion_bvh_read
[ -x "$test_bin" ] || { echo "FAIL: $test_bin not built"; exit 1; }
loc=$TMPDIR/locales
mkdir -p "$loc"
if ! localedef -i de_DE -f UTF-8 "$loc/de_DE.UTF-8" 2>"$TMPDIR/localedef.err"; then
	# localedef exits 1 on warnings but still writes the locale
	[ -d "$loc/de_DE.UTF-8" ] || { echo "SKIP: localedef failed: $(head -1 "$TMPDIR/localedef.err")"; exit 77; }
fi
out=$(cd "$MOCAP_ROOT" && LOCPATH=$loc "$test_bin" 2>&1)
rc=$?
echo "$out"
[ $rc -eq 0 ] || exit 1
if echo "$out" | grep -q "locale case not exercised"; then
	echo "FAIL: de_DE.UTF-8 was built but the test could not select it"
	exit 1
fi
exit 0
