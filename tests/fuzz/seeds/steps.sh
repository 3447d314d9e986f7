#!/bin/bash
# SPDX-License-Identifier: MIT
# Seeds for fuzz_steps: the footsteps of tests/cli/test_synth.sh and hand-made edge cases
# (out of order, huge times, escapes, trailing text).
# Usage: steps.sh OUTDIR
set -eu
out=$1
mkdir -p "$out"
. tests/fuzz/seeds/heredoc.sh
heredoc tests/cli/test_synth.sh 'steps.json' >"$out/steps.json"
printf '{"steps": [\n  {"foot": "middle", "pos": [0, 0, 0], "start": 0, "duration": 1}\n]}\n' >"$out/bad.json"
printf '{"steps":[]}' >"$out/empty.json"
printf '{"steps": [{"foot": "left", "pos": [1e308, -0, 2E-3], "start": 1e300, "duration": 1e-300}]}' >"$out/huge.json"
printf '{"steps": [{"duration": 1, "start": 2, "pos": [0,0,0], "foot": "right"}, {"foot": "left", "pos": [0,0,0], "start": 1, "duration": 1}]} x' >"$out/order.json"
printf '{"st\\u0065ps": [{"foot": "le\\"ft"}]}' >"$out/escape.json"
