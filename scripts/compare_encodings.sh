#!/usr/bin/env bash
# The encoding comparison of docs/experiments.md: the bundled recipe (`small-240`: calibrated BEV
# lifting) against the thesis's encoding (`small-240-global`: camera + sine2d tokens, global
# attention), both trained STEPS steps of the same schedule on the same data and seed, each
# tuned for its trackers on the held-back frames, then scored on the held-out sequences.
#   scripts/compare_encodings.sh [BIN] [TRAIN_DATA] [OUT] [STEPS]
set -euo pipefail
BIN=${1:-target/release/mcmot}
TRAIN=${2:-out/train-default/train}
OUT=${3:-out/compare-encodings}
STEPS=${4:-1000}
GRID=(--candidates 0.3,0.4,0.5,0.6,0.7,0.8,0.9)
SORT_GRID=(--track-candidates 0.1,0.2,0.3,0.4,1.0 --min-hits-candidates 1,2)
mkdir -p "$OUT"
[ -d "$TRAIN" ] || "$BIN" synth --scene configs/scenes/wildtrack.toml --out "$TRAIN" --frames 1200 \
    --seed 1 --backdrop-every 50
for RECIPE in synth-small synth-small-global; do
    RUN="$OUT/$RECIPE"
    RESUME=""
    [ -f "$RUN/state.json" ] && RESUME="--resume"
    echo "== $RECIPE: $STEPS steps -> $RUN"
    "$BIN" train --config "configs/train/$RECIPE.toml" --data "$TRAIN" --out "$RUN" \
        --stop-at "$STEPS" $RESUME
    TRACKERS="queries sort"
    [ "$RECIPE" = synth-small ] && TRACKERS="sort-heatmap queries"
    for TRACKER in $TRACKERS; do
        TUNED="$OUT/$RECIPE-$TRACKER.safetensors"
        EXTRA=()
        [ "$TRACKER" != queries ] && EXTRA=("${SORT_GRID[@]}")
        echo "== $RECIPE: tuning $TRACKER on the held-back frames -> $TUNED"
        "$BIN" tune --model "$RUN/latest.safetensors" --data "$TRAIN" --split test \
            --tracker "$TRACKER" "${GRID[@]}" "${EXTRA[@]}" --out "$TUNED"
        TRACKERS="$TRACKER" scripts/eval_default.sh "$BIN" "$TUNED" "$OUT/eval"
    done
done
