#!/usr/bin/env bash
# The evaluation table of models/README.md: renders the held-out sequences (seeds no training
# used: 2 is the first held-out test sequence, 9001 the demo's, 9002 and 9003 two more), tracks
# each with a checkpoint and every tracker, and scores them (BEV at 1 m and 0.5 m, per camera).
#   scripts/eval_default.sh [BIN] [MODEL] [OUT] [CAMERAS]
# CAMERAS (e.g. C1) evaluates a model trained on those cameras alone on the same sequences.
set -euo pipefail
BIN=${1:-target/release/mcmot}
MODEL=${2:-models/default.safetensors}
OUT=${3:-out/eval-default}
CAMERAS=${4:-}
SEEDS=${SEEDS:-2 9001 9002 9003}
TRACKERS=${TRACKERS:-sort-heatmap sort queries}
mkdir -p "$OUT"
for SEED in $SEEDS; do
    DATA="$OUT/data-$SEED"
    [ -d "$DATA" ] || "$BIN" synth --scene configs/scenes/wildtrack.toml --out "$DATA" --frames 100 --seed "$SEED" > /dev/null
    for TRACKER in $TRACKERS; do
        PRED="$OUT/$(basename "$MODEL" .safetensors)${CAMERAS:+-$CAMERAS}-$TRACKER-$SEED"
        "$BIN" track --model "$MODEL" --data "$DATA" --split all --tracker "$TRACKER" \
            ${CAMERAS:+--cameras "$CAMERAS"} --out "$PRED" 2> "$PRED.log"
        echo "== seed $SEED, $TRACKER tracker, $MODEL${CAMERAS:+ on $CAMERAS}"
        "$BIN" eval --data "$DATA" --pred "$PRED" --split all
        "$BIN" eval --data "$DATA" --pred "$PRED" --split all --json > "$PRED.json"
    done
done
