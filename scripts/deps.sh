#!/bin/bash
# SPDX-License-Identifier: MIT
# Installs the Debian 12 packages the project needs: the union of scripts/deps.d/*.txt
# (one package a line, '#' comments; each module keeps its own list). Idempotent and
# quick when everything is there: it asks apt only for what dpkg does not have.
# Lists named bench-*.txt hold what only benchmarks need (OpenCV as a yardstick, ...):
# they are installed with --bench, not for building and testing.
# Usage: scripts/deps.sh [--bench] [--print]
set -euo pipefail
cd "$(dirname "$0")/.."

bench=no print=no
for arg in "$@"; do
	case $arg in
	--bench) bench=yes ;;
	--print) print=yes ;;
	*) echo "usage: scripts/deps.sh [--bench] [--print]" >&2; exit 2 ;;
	esac
done
lists=()
for f in scripts/deps.d/*.txt; do
	case $(basename "$f") in
	bench-*) [ $bench = yes ] && lists+=("$f") ;;
	*) lists+=("$f") ;;
	esac
done
mapfile -t wanted < <(sed -e 's/#.*//' -e 's/[[:space:]]//g' "${lists[@]}" | grep -v '^$' | sort -u)
if [ $print = yes ]; then
	printf '%s\n' "${wanted[@]}"
	exit 0
fi

missing=()
for p in "${wanted[@]}"; do
	status=$(dpkg-query -W -f='${db:Status-Status}' "$p" 2>/dev/null || true)
	[ "$status" = "installed" ] || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
	echo "deps: all ${#wanted[@]} packages present"
	exit 0
fi

sudo=()
if [ "$(id -u)" -ne 0 ]; then
	command -v sudo >/dev/null || { echo "deps: need root (or sudo) to install: ${missing[*]}" >&2; exit 1; }
	sudo=(sudo)
fi
echo "deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
# A fresh machine has no package lists; an old list may name versions the mirror dropped.
"${sudo[@]}" apt-get update -q >/dev/null
"${sudo[@]}" apt-get install -y -q --no-install-recommends "${missing[@]}" >/dev/null
echo "deps: done"
