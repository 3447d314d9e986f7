# SPDX-License-Identifier: MIT
# Sourced by the seed scripts: heredoc FILE PATTERN prints the body of the here-document
# whose opening line in FILE matches PATTERN (e.g. 'steps.json'), so the seeds are the
# very example files the CLI tests write, not copies that drift.
heredoc() {
	awk -v pat="$2" '
		!on && index($0, pat) && index($0, "<<") {
			t = substr($0, index($0, "<<") + 2); gsub(/[\047"]/, "", t); split(t, w, " "); tag = w[1]
			on = 1; next
		}
		on && $0 == tag { exit }
		on { print }' "$1"
}
