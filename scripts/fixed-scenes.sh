#!/usr/bin/env bash
# Fixed-scene fingerprints for a change that must not change results (a refactor): every
# detection and pipeline report of `dump_detections`, the daemon's wire stream on rendered
# frame sequences (decoded, wall-clock fields masked), and black-box game outcomes.
#
# Usage: scripts/fixed-scenes.sh OUTDIR [GAMES]
#   Writes OUTDIR/{detections.txt, wire-SCENARIO.txt, games.json, SUMS}; run it before and
#   after a change and compare the two SUMS files (`diff A/SUMS B/SUMS`). GAMES defaults to 6.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
out="${1:?usage: scripts/fixed-scenes.sh OUTDIR [GAMES]}"
games="${2:-6}"
mkdir -p "$out"
out="$(cd "$out" && pwd)"
cd "$root"
target="${CARGO_TARGET_DIR:-$root/target}/release"
cargo build --release -q -p trax-tracker --features std --example dump_detections
cargo build --release -q -p trax-wire --features std --example dump_stream
cargo build --release -q -p traxbox --bin traxbox
cargo build --release -q -p trax-tests --bin blackbox
"$target/examples/dump_detections" 8 >"$out/detections.txt"
for s in indirect dim half_shadow direct_spot; do
    frames="$out/frames-$s"
    rm -rf "$frames"
    "$target/traxbox" sim render --seed 5 --scenario "$s" --tags 16 --frames 40 -o "$frames" >/dev/null
    "$target/traxbox" run --source "dir:$frames" --sink "file:$out/wire-$s.bin" --log-level warn 2>/dev/null
    "$target/examples/dump_stream" "$out/wire-$s.bin" |
        sed -E 's/processing_us: [0-9]+/processing_us: _/' >"$out/wire-$s.txt"
    rm -rf "$frames" "$out/wire-$s.bin"
done
"$target/blackbox" --games "$games" --player gentle --seeds tuning --jobs 2 --json "$out/games.json" >/dev/null
(cd "$out" && md5sum detections.txt wire-*.txt games.json >SUMS)
cat "$out/SUMS"
