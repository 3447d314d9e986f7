#!/bin/bash
# SPDX-License-Identifier: MIT
# Runs every unit test program and CLI test script; ends on the summary line CI reads:
#   tests: N passed, N failed, N skipped
# A test exits 0 (pass), 77 (skip: it says what it missed) or anything else (fail).
# Usage: tests/run.sh BUILD_DIR [NAME_GLOB]
set -u
build=${1:-build}
only=${2:-*}
export BUILD=$build
export MOCAP=$PWD/$build/mocap
export MOCAP_ROOT=$PWD
export MOCAP_DATA=${MOCAP_DATA:-$PWD/../shared/data}
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=0:halt_on_error=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
timeout_s=${TEST_TIMEOUT:-600}
logdir=$build/test-logs
mkdir -p "$logdir"
tmproot=$(mktemp -d)
trap 'rm -rf "$tmproot"' EXIT

passed=0 failed=0 skipped=0
failures=()
tests=()
for t in "$build"/tests/test_*; do
	[ -x "$t" ] && tests+=("$t")
done
for t in tests/cli/test_*.sh; do
	[ -f "$t" ] && tests+=("$t")
done

for t in "${tests[@]}"; do
	name=$(basename "$t")
	name=${name%.sh}
	# shellcheck disable=SC2053
	[[ $name == $only ]] || continue
	log=$logdir/$name.log
	work=$tmproot/$name
	mkdir -p "$work"
	start=$EPOCHREALTIME
	if [[ $t == *.sh ]]; then
		TMPDIR=$work timeout "$timeout_s" bash "$t" >"$log" 2>&1
	else
		TMPDIR=$work timeout "$timeout_s" "$t" >"$log" 2>&1
	fi
	rc=$?
	secs=$(awk -v a="$start" -v b="$EPOCHREALTIME" 'BEGIN { printf "%.1f", b - a }')
	case $rc in
	0)  passed=$((passed + 1)); echo "PASS $name (${secs}s)" ;;
	77) skipped=$((skipped + 1)); echo "SKIP $name: $(grep -m1 -i 'skip' "$log" | cut -c1-160)" ;;
	*)  failed=$((failed + 1)); failures+=("$name"); echo "FAIL $name (exit $rc, ${secs}s)"
	    tail -n 40 "$log" | sed 's/^/    /' ;;
	esac
done
[ ${#failures[@]} -gt 0 ] && echo "failed: ${failures[*]}"
echo "tests: $passed passed, $failed failed, $skipped skipped"
[ "$failed" -eq 0 ] && [ $((passed + skipped)) -gt 0 ]
