#!/usr/bin/env bash
# The demo on the bundled defaults: render a held-out synthetic WILDTRACK-geometry sequence,
# summarize it, and draw one timestep of all cameras with boxes and projected 3D targets.
set -euo pipefail
BIN=${1:-target/release/mcmot}
OUT=${2:-out/demo}
SEED=${DEMO_SEED:-9001}
FRAMES=${DEMO_FRAMES:-40}
mkdir -p "$OUT"
echo "== mcmot demo: synthetic sequence (seed $SEED, $FRAMES frames, 7 WILDTRACK cameras) -> $OUT/data"
rm -rf "$OUT/data"
"$BIN" synth --scene configs/scenes/wildtrack.toml --out "$OUT/data" --frames "$FRAMES" --seed "$SEED"
echo "== what the dataset holds"
"$BIN" inspect "$OUT/data"
echo "== contact sheet of frame 0 (annotated boxes + projected 3D targets) -> $OUT/contact_sheet.png"
"$BIN" draw "$OUT/data" --frame 0 --out "$OUT/contact_sheet.png"
echo "== done: open $OUT/contact_sheet.png"
