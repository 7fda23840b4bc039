#!/usr/bin/env bash
# Reproduces the bundled model (models/README.md): renders the training data (seed 1), runs the
# recipe, tracks the held-out test sequence (seed 2) with both trackers, scores them, and
# copies the trained checkpoint to models/default.safetensors. About two hours on 2 CPU cores.
set -euo pipefail
BIN=${1:-target/release/mcmot}
OUT=${2:-out/train-default}
RECIPE=${RECIPE:-configs/train/synth-small.toml}
MODEL_OUT=${MODEL_OUT:-models/default.safetensors}
mkdir -p "$OUT"

if [ ! -d "$OUT/train" ]; then
    echo "== 1. training data: seed 1, 1200 frames, a new site look every 50, 7 WILDTRACK cameras -> $OUT/train"
    "$BIN" synth --scene configs/scenes/wildtrack.toml --out "$OUT/train" --frames 1200 --seed 1 \
        --backdrop-every 50
fi
if [ ! -d "$OUT/test" ]; then
    echo "== 2. held-out test sequence: seed 2, 100 frames -> $OUT/test"
    "$BIN" synth --scene configs/scenes/wildtrack.toml --out "$OUT/test" --frames 100 --seed 2
fi

echo "== 3. training with $RECIPE -> $OUT/run (resumes a stopped run)"
RESUME=""
[ -f "$OUT/run/state.json" ] && RESUME="--resume"
"$BIN" train --config "$RECIPE" --data "$OUT/train" --out "$OUT/run" $RESUME

for TRACKER in queries sort; do
    echo "== 4. $TRACKER tracker on the held-out sequence"
    "$BIN" track --model "$OUT/run/best.safetensors" --data "$OUT/test" --split all \
        --tracker "$TRACKER" --out "$OUT/test-$TRACKER"
    "$BIN" eval --data "$OUT/test" --pred "$OUT/test-$TRACKER" --split all
done

cp "$OUT/run/best.safetensors" "$MODEL_OUT"
echo "== done: $MODEL_OUT (training curves: $OUT/run/curves.png)"
