#!/bin/sh
# Opens the demo window under a virtual X server, takes a screenshot and checks that the
# track and the train are drawn (their exact colours from host-game's renderer).
#
#   scripts/window-check.sh [SECONDS]      (default 12: the first game starts after ~7 s)
#
# Needs xvfb-run, xauth and xwd (apt-get install xvfb xauth x11-apps); installs them when
# run as root and they are missing. TRAX_DEMO=path/to/trax-demo skips the build.
set -eu
cd "$(dirname "$0")/.."
secs=${1:-12}
if ! command -v xvfb-run >/dev/null || ! command -v xwd >/dev/null; then
    if [ "$(id -u)" = 0 ]; then
        apt-get install -y --no-install-recommends xvfb xauth x11-apps
    else
        echo "window-check: needs xvfb-run and xwd: sudo apt-get install xvfb xauth x11-apps" >&2
        exit 2
    fi
fi
if [ -z "${TRAX_DEMO:-}" ]; then
    cargo build --release -p trax-demo --bin trax-demo
    TRAX_DEMO=${CARGO_TARGET_DIR:-target}/release/trax-demo
fi
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
# Inside the X server: the demo in the background, a screenshot shortly before it ends.
xvfb-run -a -s "-screen 0 1024x768x24" sh -c "
    '$TRAX_DEMO' --seconds $secs > '$out/game.log' 2>&1 &
    pid=\$!
    sleep $((secs - 2))
    xwd -root -silent > '$out/shot.xwd'
    wait \$pid
"
python3 - "$out/shot.xwd" <<'PY'
import struct, sys
data = open(sys.argv[1], "rb").read()
h = struct.unpack(">25I", data[:100])
header, width, height = h[0], h[4], h[5]
byte_order, bpp, bpl, ncolors = h[7], h[11], h[12], h[19]
if bpp != 32:
    sys.exit(f"window-check: expected a 32-bit screenshot, got {bpp} bits per pixel")
pix = data[header + 12 * ncolors:]
fmt = "<I" if byte_order == 0 else ">I"
counts = {"track": 0, "train": 0, "panel": 0}
want = {"track": (150, 104, 56), "train": (232, 36, 36), "panel": (20, 22, 26)}
for y in range(0, height):
    row = pix[y * bpl:(y + 1) * bpl]
    for x in range(0, width):
        v = struct.unpack_from(fmt, row, 4 * x)[0]
        c = ((v >> 16) & 255, (v >> 8) & 255, v & 255)
        for k, w in want.items():
            if c == w:
                counts[k] += 1
print(f"window-check: {width}x{height} screenshot: track {counts['track']} px, train {counts['train']} px, panel {counts['panel']} px")
if counts["panel"] < 1000:
    sys.exit("window-check: FAILED: the game window is not on screen")
if counts["track"] < 100 or counts["train"] < 30:
    sys.exit("window-check: FAILED: track or train not drawn")
print("window-check: OK")
PY
