#!/bin/bash
# SPDX-License-Identifier: MIT
# Seeds for fuzz_truth: the fixtures' truth files cut to their first frames (whole files
# are 70-160 KB of numbers; the structure is what the fuzzer should explore).
# Usage: truth.sh OUTDIR
set -eu
out=$1
mkdir -p "$out"
for f in tests/fixtures/*.truth.json; do
	head -c 6000 "$f" >"$out/$(basename "$f" .json)-head.json"
	cp "$f" "$out/"
done
