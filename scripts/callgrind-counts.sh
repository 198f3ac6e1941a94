#!/usr/bin/env bash
# Instruction counts (valgrind --tool=callgrind) of one `Detector::detect` per lighting
# scenario on the benchmark frame (seed 7) and of one steady-state `Pipeline::process` on
# the default board scene, with the callgrind example of the tracker.
#
# Usage: scripts/callgrind-counts.sh [BINARY]
#   BINARY defaults to the tree's target/release/examples/callgrind, built first.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bin="${1:-}"
if [ -z "$bin" ]; then
    cargo build --release -q -p trax-tracker --example callgrind
    bin="${CARGO_TARGET_DIR:-$root/target}/release/examples/callgrind"
fi
command -v valgrind >/dev/null || { echo "callgrind-counts: valgrind not found (apt-get install valgrind)" >&2; exit 1; }
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
count() {
    valgrind --tool=callgrind --toggle-collect='*measured_*' --callgrind-out-file="$tmp/cg" \
        "$bin" "$@" 2>"$tmp/log" >/dev/null
    grep -E 'Collected :' "$tmp/log" | awk '{print $NF}'
}
for s in indirect dim dark_background direct_spot half_shadow gradient; do
    printf '%-16s %12s\n' "$s" "$(count "$s" 7)"
done
printf '%-16s %12s\n' pipeline "$(count --pipeline)"
