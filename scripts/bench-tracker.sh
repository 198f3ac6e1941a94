#!/usr/bin/env bash
# Tracker speed: the criterion `detect` bench (trax9 per stage and whole, the full pipeline,
# AprilTag 3 on the same frame) and the callgrind instruction counts of one detection.
#
# Usage: scripts/bench-tracker.sh [--no-apriltag] [--no-callgrind] [--runs N]
#   --no-apriltag   skip AprilTag 3 (built from source by its crate: needs a C compiler)
#   --no-callgrind  skip the instruction counts (needs valgrind: apt-get install valgrind)
#   --runs N        run the criterion bench N times (default 1) and quote each benchmark's
#                   best median: on a shared machine load only ever makes times slower
# Honours CARGO_TARGET_DIR. Needs python3 for the summary, printed at the end.
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
target="${CARGO_TARGET_DIR:-$root/target}"
apriltag=1
callgrind=1
runs=1
while [ $# -gt 0 ]; do
    case "$1" in
        --no-apriltag) apriltag=0 ;;
        --no-callgrind) callgrind=0 ;;
        --runs)
            shift
            runs="${1:-}"
            case "$runs" in '' | *[!0-9]* | 0)
                echo "bench-tracker: --runs needs a whole number >= 1" >&2
                exit 2
                ;;
            esac
            ;;
        -h | --help)
            sed -n '2,10p' "$0"
            exit 0
            ;;
        *)
            echo "bench-tracker: unknown option $1 (see --help)" >&2
            exit 2
            ;;
    esac
    shift
done
command -v python3 >/dev/null || {
    echo "bench-tracker: python3 is needed for the summary" >&2
    exit 1
}
if [ "$callgrind" = 1 ] && ! command -v valgrind >/dev/null; then
    echo "bench-tracker: valgrind not found (apt-get install valgrind), or use --no-callgrind" >&2
    exit 1
fi

features=()
[ "$apriltag" = 1 ] && features=(--features bench-apriltag)
tmp="$(mktemp -d -t bench-tracker.XXXXXX)"
trap 'rm -rf "$tmp"' EXIT
echo '{}' >"$tmp/best.json"

for run in $(seq 1 "$runs"); do
    echo "== criterion run $run of $runs (load: $(cut -d' ' -f1-3 /proc/loadavg))"
    cargo bench -p trax-tracker --bench detect "${features[@]}" 2>&1 | tee "$tmp/bench.log"
    # Keep each benchmark's best median (ns) over the runs.
    python3 - "$target/criterion" "$tmp/best.json" <<'PY'
import json, os, sys
crit, best_path = sys.argv[1], sys.argv[2]
best = json.load(open(best_path))
for key in ["trax9/detect", "trax9/threshold", "trax9/contours", "trax9/decode",
            "pipeline/process", "apriltag/detect"]:
    p = os.path.join(crit, key, "new", "estimates.json")
    if not os.path.exists(p):
        continue
    med = json.load(open(p))["median"]["point_estimate"]
    if key not in best or med < best[key]:
        best[key] = med
json.dump(best, open(best_path, "w"))
PY
done
counts="$(grep -E '^(trax9|pipeline|apriltag):' "$tmp/bench.log" || true)"

instr=""
april_instr=""
hot=""
if [ "$callgrind" = 1 ]; then
    cargo build --release -p trax-tracker --example callgrind "${features[@]}"
    # Counts only what runs inside measured_detect / measured_apriltag, after a warm-up call.
    count() {
        valgrind --tool=callgrind --toggle-collect='*measured_*' \
            --callgrind-out-file="$1" "$target/release/examples/callgrind" indirect 7 "${@:2}" \
            2>"$tmp/vg.log" >/dev/null
        grep -E 'Collected :' "$tmp/vg.log" | awk '{print $NF}'
    }
    if [ "$apriltag" = 1 ]; then
        april_instr="$(count "$tmp/april.cg" --apriltag)"
    fi
    instr="$(count "$tmp/trax9.cg")"
    hot="$(python3 - "$tmp/trax9.cg" <<'PY'
import re, subprocess, sys
out = sys.argv[1]

def annotate(*extra):
    args = ["callgrind_annotate", "--threshold=100", *extra, out]
    return subprocess.run(args, capture_output=True, text=True, check=True).stdout

def table(inclusive):
    # Inlined code is listed per source file: merge the pieces back per function.
    text = annotate("--auto=no", *(["--inclusive=yes"] if inclusive else []))
    agg = {}
    for line in text.splitlines():
        m = re.match(r"\s*([\d,]+)\s+\([^)]*\)\s+(.*)$", line)
        if not m or "PROGRAM TOTALS" in line:
            continue
        ir = int(m.group(1).replace(",", ""))
        rest = re.sub(r"\s+\[[^\]]*\]$", "", m.group(2))
        fn = rest.split(":", 1)[1] if ":" in rest and not rest.startswith("???") else rest
        if inclusive:
            # Inclusive costs of the pieces overlap: keep the largest.
            agg[fn] = max(agg.get(fn, 0), ir)
        else:
            agg[fn] = agg.get(fn, 0) + ir
    return agg

total = None
for name, inc in (("self", False), ("inclusive", True)):
    agg = table(inc)
    if inc:
        agg = {k: v for k, v in agg.items() if "trax_tracker" in k}
    if total is None:
        total = sum(agg.values()) or 1
    print(f"top 10 functions by {name} instructions:")
    for fn, ir in sorted(agg.items(), key=lambda kv: -kv[1])[:10]:
        print(f"  {ir:>11,}  {100.0 * ir / total:5.1f}%  {fn}")

# Hottest tracker source lines; numbers follow the annotator's "-- line N" marks.
lines, src, no = [], None, 0
for line in annotate("--auto=yes").splitlines():
    m = re.match(r"-- Auto-annotated source: (.*)$", line)
    if m:
        src, no = m.group(1), 0
        continue
    m = re.match(r"-- line (\d+) -+$", line)
    if m:
        no = int(m.group(1))
        continue
    if src is None or "firmware/tracker/src" not in src or no == 0:
        continue
    m = re.match(r"\s*([\d,]+|\.)\s+(?:\([^)]*\)\s+)?(.*)$", line)
    if not m:
        continue
    code = m.group(2).strip()
    # Call-cost lines ("=> callee") are inclusive, and "<counts for ...>" is a summary.
    if code.startswith(("=>", "<")) or "events annotated" in code:
        continue
    if m.group(1) != ".":
        where = src.split("firmware/tracker/")[-1] + f":{no}"
        lines.append((int(m.group(1).replace(",", "")), where, code[:60]))
    no += 1
print("top 10 tracker source lines by self instructions:")
for ir, where, code in sorted(lines, reverse=True)[:10]:
    print(f"  {ir:>11,}  {100.0 * ir / total:5.1f}%  {where:<22} {code}")
PY
)"
fi

echo
echo "== summary (best of $runs run(s); load now: $(cut -d' ' -f1-3 /proc/loadavg), $(nproc) cores)"
[ -n "$counts" ] && echo "$counts"
python3 - "$tmp/best.json" "$instr" "$april_instr" <<'PY'
import json, sys
b = json.load(open(sys.argv[1]))
instr, april = (int(v) if v else None for v in (sys.argv[2], sys.argv[3]))
ms = lambda k: b[k] / 1e6 if k in b else None
def line(label, k):
    v = ms(k)
    print(f"  {label:<38} {'n/a' if v is None else f'{v:8.3f} ms'}")
print("criterion medians per frame (640x480, 16 tags):")
line("trax9 detect (whole)", "trax9/detect")
line("  threshold", "trax9/threshold")
line("  contours", "trax9/contours")
line("  decode (quads, corners, code)", "trax9/decode")
line("pipeline process (default board)", "pipeline/process")
line("AprilTag 3 (tag36h11, decimate 2, 1 thr)", "apriltag/detect")
t, a = ms("trax9/detect"), ms("apriltag/detect")
if t and a:
    print(f"  AprilTag / trax9 time: {a / t:.1f}x (target >= 10x)")
if t:
    print(f"  trax9 <= 1.0 ms target: {'met' if t <= 1.0 else 'NOT met'}")
if instr:
    ok = "met" if instr <= 8_000_000 else "NOT met"
    print(f"callgrind: {instr:,} instructions for one trax9 detect() (<= 8,000,000 target: {ok})")
if instr and april:
    print(f"callgrind: {april:,} instructions for one AprilTag 3 detect() ({april / instr:.1f}x trax9)")
PY
[ -n "$hot" ] && echo "$hot"
exit 0
