#!/usr/bin/env bash
# CI: build the host (trax-game) and the demo (trax-demo) for Windows (x86_64-pc-windows-gnu,
# Debian's mingw-w64 as linker, set in .cargo/config.toml), run their tests that need no
# display under wine, then play a 30 s headless demo under wine and check that its summary
# shows a scored game. Installs what is missing (needs root or sudo for apt).
#
# Debian 12's wine (8.0) lacks bcryptprimitives.dll, which Rust's std for Windows imports
# (ProcessPrng). For the runs here only, a one-function stand-in is built and put beside the
# exes in the target directory; it is never packaged (Windows 10 and later have the real one).
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TERM_COLOR=never
TARGET=x86_64-pc-windows-gnu
SECONDS_PLAYED=30
start=$(date +%s)
stamp() { echo "== [$(( $(date +%s) - start )) s] $*"; }

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi

need=()
command -v x86_64-w64-mingw32-gcc >/dev/null || need+=(gcc-mingw-w64-x86-64)
command -v wine >/dev/null || need+=(wine wine64)
if [ ${#need[@]} -gt 0 ]; then
    stamp "apt: installing ${need[*]}"
    $SUDO apt-get update -qq
    $SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need[@]}"
fi

stamp "rustup target $TARGET"
rustup target list --installed | grep -qx "$TARGET" || rustup target add "$TARGET"

OUT="${CARGO_TARGET_DIR:-$PWD/target}/$TARGET/debug"
mkdir -p "$OUT/deps"

stamp "bcryptprimitives.dll stand-in (tests under wine only)"
src=$(mktemp -d)
trap 'rm -rf "$src"' EXIT
cat >"$src/bcryptprimitives.c" <<'EOF'
/* ProcessPrng for wine 8, which lacks bcryptprimitives.dll: for tests under wine only. */
#include <windows.h>
#include <ntsecapi.h>
__declspec(dllexport) BOOL WINAPI ProcessPrng(PBYTE data, SIZE_T len)
{
    return RtlGenRandom(data, (ULONG)len);
}
EOF
x86_64-w64-mingw32-gcc -shared -O2 -o "$src/bcryptprimitives.dll" "$src/bcryptprimitives.c" -ladvapi32
# Beside the test exes (deps) and beside the binaries the tests start (trax-demo.exe, ...).
cp "$src/bcryptprimitives.dll" "$OUT/deps/"
cp "$src/bcryptprimitives.dll" "$OUT/"

export WINEDEBUG=-all
export CARGO_TARGET_X86_64_PC_WINDOWS_GNU_RUNNER=wine
stamp "wine prefix"
# The first call creates ~/.wine (its setup complains about syswow64: no 32-bit wine here).
wine cmd /c exit >/dev/null 2>&1 || true

stamp "tests under wine: host-game and trax-demo (display and pty tests are cfg'd out)"
cargo test --target "$TARGET" -p host-game -p trax-demo

stamp "headless demo under wine: $SECONDS_PLAYED simulated seconds"
summary=$(mktemp)
wine "$OUT/trax-demo.exe" --headless --seconds "$SECONDS_PLAYED" --seed 7 >"$summary"
frames=$(grep -o '"frames": [0-9]*' "$summary" | head -1 | grep -o '[0-9]*$' || true)
best=$(grep -o '"score": [0-9]*' "$summary" | grep -o '[0-9]*$' | sort -n | tail -1 || true)
echo "summary: ${frames:-no} frames, best game score ${best:-none}"
if [ "${frames:-0}" -ne $((SECONDS_PLAYED * 30)) ] || [ "${best:-0}" -le 0 ]; then
    echo "error: the headless demo under wine did not play a scored game in $SECONDS_PLAYED s:"
    cat "$summary"
    rm -f "$summary"
    exit 1
fi
rm -f "$summary"

stamp "done"
