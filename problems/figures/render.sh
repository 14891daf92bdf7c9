#!/usr/bin/env bash
# Regenerates the figures in problems/figures/ that README.md embeds: runs
# the cabinet, walk, carry, faults and free-flying problems with the release build and
# renders their SVG plots and animation pages to PNG in headless Chromium
# (Debian's `chromium`, as CI installs it). Run from anywhere:
#   problems/figures/render.sh [OUT]
# OUT (default problems/figures) also gets sources.sha256, the checksums of
# the pages it rendered: CI renders into a folder of its own and compares
# them with the committed ones, so a change that moves a figure without
# rendering it again fails there.
set -euo pipefail
cd "$(dirname "$0")/../.."
out="$(realpath -m "${1:-problems/figures}")"
mkdir -p "$out"
trident="${CARGO_TARGET_DIR:-target}/release/trident"
[ -x "$trident" ] || cargo build --release
browser="$(command -v chromium || command -v chromium-browser || command -v google-chrome || true)"
[ -n "$browser" ] || { echo "render.sh: no chromium on PATH" >&2; exit 1; }
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

# shot PNG URL WIDTH HEIGHT: a screenshot of URL at that window size.
shot() {
  "$browser" --headless --no-sandbox --disable-gpu --hide-scrollbars --no-first-run \
    --user-data-dir="$work/profile" --virtual-time-budget=5000 --window-size="$3,$4" \
    --screenshot="$1" "$2" >/dev/null 2>&1
  [ -s "$1" ] || { echo "render.sh: no screenshot $1" >&2; exit 1; }
}
# svg PNG SVG: the SVG at its own size.
svg() {
  local w h
  read -r w h < <(sed -n '1s/^<svg width="\([0-9]*\)" height="\([0-9]*\)".*/\1 \2/p' "$2")
  shot "$1" "file://$(realpath "$2")" "$w" "$h"
}

"$trident" run problems/cabinet.toml --out "$work/cabinet" >/dev/null
for f in tracking joints torque clearance manipulability snapshots; do
  svg "$out/cabinet-$f.png" "$work/cabinet/$f.svg"
done
cp "$work/cabinet/tracking.svg" "$out/cabinet-tracking.svg"
shot "$out/cabinet-animation.png" "file://$work/cabinet/animation.html#t=8" 1100 700

"$trident" run problems/walk.toml --out "$work/walk" >/dev/null
cp "$work/walk/tracking.svg" "$out/walk-tracking.svg"
shot "$out/walk-animation.png" "file://$work/walk/animation.html#t=30" 1100 700

"$trident" run problems/carry.toml --out "$work/carry" >/dev/null
cp "$work/carry/tracking.svg" "$out/carry-tracking.svg"
shot "$out/carry-animation.png" "file://$work/carry/animation.html#t=6" 1100 700

"$trident" run problems/cabinet_faults.toml --out "$work/faults" >/dev/null
cp "$work/faults/tracking.svg" "$out/faults-tracking.svg"

"$trident" run problems/free_flying.toml --out "$work/free" >/dev/null
shot "$out/free-flying-animation.png" "file://$work/free/animation.html#t=5" 1100 700
(
  cd "$work"
  sha256sum cabinet/{tracking,joints,torque,clearance,manipulability,snapshots}.svg cabinet/animation.html \
    walk/{tracking.svg,animation.html} carry/{tracking.svg,animation.html} faults/tracking.svg \
    free/animation.html
) >"$out/sources.sha256"
echo "render.sh: figures written to $out"
