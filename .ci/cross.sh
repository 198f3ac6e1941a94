#!/usr/bin/env bash
# CI: build the board daemon for aarch64 and run the tracker and wire tests under qemu.
# Plain cargo (no Docker): Debian's cross gcc as linker, qemu-aarch64 as runner; both are
# configured in .cargo/config.toml. Installs what is missing (needs root or sudo for apt).
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TERM_COLOR=never
TARGET=aarch64-unknown-linux-gnu

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi

need=()
command -v aarch64-linux-gnu-gcc >/dev/null || need+=(gcc-aarch64-linux-gnu)
[ -e /usr/aarch64-linux-gnu/lib/libc.so.6 ] || need+=(libc6-dev-arm64-cross)
command -v qemu-aarch64 >/dev/null || need+=(qemu-user)
# bindgen (for the v4l crate behind the camera feature) needs libclang on the build machine.
dpkg -s libclang-dev >/dev/null 2>&1 || need+=(libclang-dev)
if [ ${#need[@]} -gt 0 ]; then
    echo "== apt: installing ${need[*]}"
    $SUDO apt-get update -qq
    $SUDO apt-get install -y -qq --no-install-recommends "${need[@]}"
fi

echo "== rustup target $TARGET"
rustup target list --installed | grep -qx "$TARGET" || rustup target add "$TARGET"

FEATURES=()
if dpkg -s libclang-dev >/dev/null 2>&1; then
    FEATURES=(--features camera)
else
    echo "== libclang-dev missing: building the daemon without camera support"
fi

echo "== build traxbox for $TARGET ${FEATURES[*]}"
cargo build --release --target "$TARGET" -p traxbox "${FEATURES[@]}"
OUT="${CARGO_TARGET_DIR:-target}/$TARGET/release/traxbox"
file "$OUT" 2>/dev/null || true

echo "== smoke test: the aarch64 daemon under qemu"
qemu-aarch64 -L /usr/aarch64-linux-gnu "$OUT" --version

echo "== tracker and wire tests under qemu"
# The three judges of covered and removed places over six lightings and three tables render
# hundreds of frames each: under emulation any takes longer than the rest together, and all
# run natively in the workspace tests. Everything else runs here.
cargo test --target "$TARGET" -p trax-tracker -p trax-wire -- \
    --skip covered_and_removed_places_are_told_apart_in_every_lighting \
    --skip a_plain_cover_of_the_tables_brightness_is_not_taken_for_bare_table \
    --skip a_tag_half_under_a_palm_among_edge_to_edge_cards_is_not_taken_for_bare_table
