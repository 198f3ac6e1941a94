#!/usr/bin/env bash
# CI: prove the tracker core and the wire crate need neither std nor an allocator.
#
# thumbv7em-none-eabihf (Cortex-M4F) has no std and no global allocator, so this build
# fails if either crate (or a dependency such as nalgebra or libm) needs std, and the
# tracker is built without its optional `alloc` feature, so any `alloc::` use outside
# `#[cfg(feature = "alloc")]` code fails to compile (the crate only declares
# `extern crate alloc` under that feature). The source check below says the same in
# words: every `alloc` use in firmware/tracker/src sits under a cfg(feature) gate.
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TERM_COLOR=never
TARGET=thumbv7em-none-eabihf

echo "== rustup target $TARGET"
rustup target list --installed | grep -qx "$TARGET" || rustup target add "$TARGET"

echo "== build trax-tracker and trax-wire for $TARGET (no std, no alloc)"
# Only the two libraries: no dev-dependencies, no features, so the tracker's `alloc` is off.
cargo build -p trax-tracker -p trax-wire --target "$TARGET"

echo "== features seen by that build: trax-tracker must not have alloc or std"
feats=$(cargo tree -p trax-tracker --target "$TARGET" -e features -e normal -i trax-tracker 2>/dev/null \
    | grep -o 'trax-tracker feature "[a-z-]*"' | sort -u || true)
if echo "$feats" | grep -qE '"(alloc|std)"'; then
    echo "error: the no_std build of trax-tracker has these features on: $feats" >&2
    exit 1
fi

echo "== source check: alloc only under cfg(feature) in firmware/tracker/src"
# A line that names `alloc::` or `extern crate alloc` must be gated: the line itself, or
# one of the three lines above it, carries `#[cfg(feature = "alloc"|"std")]`, or it is
# inside a `#[cfg(test)]` module (tests may use std). Comments are not code.
bad=0
for f in firmware/tracker/src/*.rs; do
    out=$(awk -v file="$f" '
        /^#\[cfg\(test\)\]/ { intest = 1 }
        { line[NR] = $0 }
        /^[[:space:]]*\/\// { next }
        /(alloc::|extern crate alloc)/ && !intest {
            gated = 0
            for (k = NR; k >= NR - 3 && k >= 1; k--)
                if (line[k] ~ /#\[cfg\(feature = "(alloc|std)"\)\]/) gated = 1
            if (!gated) print file ":" NR ": " $0
        }
    ' "$f")
    if [ -n "$out" ]; then
        echo "$out" >&2
        bad=1
    fi
done
if [ "$bad" -ne 0 ]; then
    echo "error: alloc used outside #[cfg(feature = \"alloc\")] code (listed above)" >&2
    exit 1
fi
echo "ok: trax-tracker and trax-wire build for $TARGET without std or alloc"
