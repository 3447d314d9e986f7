#!/bin/bash
# SPDX-License-Identifier: MIT
# Runs every libFuzzer target in BUILD/fuzz for SECONDS each, seeded from the directories
# listed in tests/fuzz/seeds/<name>.dirs ($MOCAP_DATA expands to ../shared/data) and/or
# made by tests/fuzz/seeds/<name>.sh OUTDIR, with a
# corpus kept in BUILD/corpus/<name>. Prints executions per target; fails on a crash.
# Usage: scripts/fuzz.sh BUILD SECONDS
set -euo pipefail
build=${1:-build-fuzz}
secs=${2:-60}
export MOCAP_DATA=${MOCAP_DATA:-$PWD/../shared/data}
status=0
for bin in "$build"/fuzz/fuzz_*; do
	[ -x "$bin" ] || continue
	name=$(basename "$bin")
	short=${name#fuzz_}
	corpus=$build/corpus/$short
	mkdir -p "$corpus"
	seeds=()
	if [ -x "tests/fuzz/seeds/$short.sh" ]; then
		"tests/fuzz/seeds/$short.sh" "$build/seeds/$short"
		seeds+=("$build/seeds/$short")
	fi
	if [ -f "tests/fuzz/seeds/$short.dirs" ]; then
		while read -r d; do
			d=$(eval echo "$d")
			[ -d "$d" ] && seeds+=("$d")
		done <"tests/fuzz/seeds/$short.dirs"
	fi
	log=$build/$name.log
	# -rss_limit_mb guards against a parser that believes a huge size field
	if "$bin" -max_total_time="$secs" -print_final_stats=1 -rss_limit_mb=2048 \
		-timeout=10 -artifact_prefix="$build/" \
		"$corpus" "${seeds[@]}" >"$log" 2>&1; then
		execs=$(grep -m1 'stat::number_of_executed_units' "$log" | awk '{print $2}')
		echo "fuzz: $name: ${execs:-?} executions in ${secs}s, no crash"
	else
		echo "fuzz: $name: FAILED (see $log)"
		grep -E 'ERROR|SUMMARY|Test unit written' "$log" | head -5
		status=1
	fi
done
exit $status
