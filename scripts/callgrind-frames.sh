#!/usr/bin/env bash
# Instruction counts (valgrind --tool=callgrind) of `Detector::detect`, frame by frame, on
# the textured benchmark frames (trax_sim::textured: busy tables, hands, six lighting
# scenarios), and of one steady-state `Pipeline::process` on the daemon's sim scene.
# A measurement tool, not a CI check.
#
# Usage: scripts/callgrind-frames.sh [--json] [--keep DIR] SET N [SCENARIO]
#   SET       tuning or held_out (held_out is for reporting only: never tune on it)
#   N         frames per scenario (all six scenarios unless SCENARIO is given); the table
#             has one row per scenario, one for all frames, then one per table surface
#   --json    one JSON object per scenario and one for all, instead of the table
#   --keep    keep the per-frame callgrind dumps in DIR (DIR/cg.K is the K-th line of
#             DIR/frames.txt; DIR/counts.txt is that list with each count in front), e.g.
#             for `callgrind_annotate --inclusive=yes DIR/cg.K`
# BIN=path uses that callgrind example binary instead of building the tree's.
#
# One valgrind run renders every frame and calls `measured_detect` once per frame (after a
# warm-up detection of the same frame); `--dump-after` makes callgrind write one dump per
# call, whose `totals:` line is that frame's count.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
json=0
keep=""
while [ $# -gt 0 ]; do
    case "$1" in
        --json) json=1; shift ;;
        --keep) keep="$2"; shift 2 ;;
        *) break ;;
    esac
done
if [ $# -lt 2 ]; then
    sed -n '7,16p' "$0" >&2
    exit 2
fi
set_name="$1"
n="$2"
scenario="${3:-}"
bin="${BIN:-}"
if [ -z "$bin" ]; then
    cargo build --release -q -p trax-tracker --example callgrind
    bin="${CARGO_TARGET_DIR:-$root/target}/release/examples/callgrind"
fi
command -v valgrind >/dev/null || { echo "callgrind-frames: valgrind not found (apt-get install valgrind)" >&2; exit 1; }
if [ -n "$keep" ]; then
    mkdir -p "$keep"
    out="$keep"
else
    out="$(mktemp -d)"
    trap 'rm -rf "$out"' EXIT
fi
rm -f "$out"/cg "$out"/cg.*
# shellcheck disable=SC2086
valgrind --tool=callgrind --toggle-collect='*measured_*' --dump-after='*measured_detect*' \
    --callgrind-out-file="$out/cg" "$bin" --textured "$set_name" "$n" $scenario \
    >"$out/frames.txt" 2>"$out/valgrind.log" || { cat "$out/valgrind.log" >&2; exit 1; }
# Frame K's count is the totals line of dump K + 1.
k=0
: >"$out/counts.txt"
while read -r line; do
    k=$((k + 1))
    total="$(awk '/^totals:/ {print $2}' "$out/cg.$k")"
    echo "$total $line" >>"$out/counts.txt"
done <"$out/frames.txt"
valgrind --tool=callgrind --toggle-collect='*measured_*' --callgrind-out-file="$out/pipe" \
    "$bin" --pipeline >/dev/null 2>"$out/pipe.log"
pipe="$(awk '/Collected :/ {print $NF}' "$out/pipe.log")"
# counts.txt: COUNT frame K set S scenario NAME k I seed SEED surface SURF ...
summarise() {
    # stdin: lines of counts.txt for one group; $1 the group's name.
    sort -n | awk -v name="$1" -v json="$json" -v set="$set_name" '
        { c[NR] = $1; sum += $1; worst = $1; wseed = $11; wsurf = $13; wscen = $7 }
        END {
            if (NR == 0) exit
            med = (NR % 2) ? c[(NR + 1) / 2] : (c[NR / 2] + c[NR / 2 + 1]) / 2
            if (json)
                printf "{\"set\":\"%s\",\"group\":\"%s\",\"frames\":%d,\"mean\":%.0f,\"median\":%.0f,\"worst\":%d,\"worst_seed\":%s,\"worst_scenario\":\"%s\",\"worst_surface\":\"%s\"}\n", set, name, NR, sum / NR, med, worst, wseed, wscen, wsurf
            else
                printf "%-16s %6d %9.2f M %9.2f M %9.2f M  seed %s (%s, %s)\n", name, NR, sum / NR / 1e6, med / 1e6, worst / 1e6, wseed, wscen, wsurf
        }'
}
if [ "$json" -eq 0 ]; then
    echo "textured $set_name frames, Detector::detect instructions per frame (callgrind)"
    printf '%-16s %6s %11s %11s %11s  %s\n' scenario frames mean median worst "worst frame"
fi
for s in $(awk '{print $7}' "$out/counts.txt" | uniq); do
    awk -v s="$s" '$7 == s' "$out/counts.txt" | summarise "$s"
done
summarise all <"$out/counts.txt"
[ "$json" -eq 0 ] && echo "by table:"
for t in $(awk '{print $13}' "$out/counts.txt" | sort -u); do
    awk -v t="$t" '$13 == t' "$out/counts.txt" | summarise "$t"
done
if [ "$json" -eq 1 ]; then
    printf '{"pipeline_process":%s}\n' "$pipe"
else
    printf '%-16s %6s %9.2f M  (Pipeline::process, default board, steady state)\n' pipeline 1 "$(awk -v p="$pipe" 'BEGIN {print p / 1e6}')"
fi
