#!/usr/bin/env bash
# The demo on the bundled defaults: render a held-out synthetic WILDTRACK-geometry sequence
# (a seed no training used), start `mcmot serve` with the bundled model, replay the sequence
# through its HTTP API, score the service's tracks with `mcmot eval`, draw one timestep's
# tracks on every camera and all tracks from above, and stop the server.
set -euo pipefail
BIN=${1:-target/release/mcmot}
OUT=${2:-out/demo}
SEED=${DEMO_SEED:-9001}
FRAMES=${DEMO_FRAMES:-100}
MODEL=${DEMO_MODEL:-models/default.safetensors}
mkdir -p "$OUT"

if [ ! -f "$MODEL" ]; then
    # Only where the bundled model (models/README.md) was removed: the API still runs end to end.
    MODEL="$OUT/untrained.safetensors"
    echo "== no model at models/default.safetensors: serving a RANDOMLY INITIALIZED small-240 model"
    echo "   ($MODEL); the API works end to end, the tracks and scores below are meaningless."
    echo "   DEMO_MODEL=path/to/checkpoint make demo serves a trained one (make train-default)."
    "$BIN" init --config configs/model/small-240.toml --out "$MODEL"
fi

echo "== 1. synthetic sequence: seed $SEED (not a training seed), $FRAMES frames, 7 WILDTRACK cameras -> $OUT/data"
rm -rf "$OUT/data"
"$BIN" synth --scene configs/scenes/wildtrack.toml --out "$OUT/data" --frames "$FRAMES" --seed "$SEED"
"$BIN" inspect "$OUT/data"

echo "== 2. mcmot serve on a free loopback port with $MODEL"
"$BIN" serve --model "$MODEL" --listen 127.0.0.1:0 > "$OUT/serve.out" 2> "$OUT/serve.log" &
SERVER=$!
trap 'kill -TERM $SERVER 2>/dev/null || true' EXIT
URL=""
for _ in $(seq 1 600); do
    URL=$(sed -n 's/^mcmot serve listening on //p' "$OUT/serve.out")
    [ -n "$URL" ] && break
    kill -0 $SERVER 2>/dev/null || { cat "$OUT/serve.log"; exit 1; }
    sleep 0.1
done
[ -n "$URL" ] || { echo "the server did not come up; see $OUT/serve.log"; exit 1; }
echo "   listening on $URL"

echo "== 3. replay the whole sequence through the HTTP API -> $OUT/replay"
"$BIN" replay --server "$URL" --data "$OUT/data" --split all --out "$OUT/replay"
kill -TERM $SERVER
wait $SERVER
trap - EXIT

echo "== 4. scores of the service's tracks (BEV at 1 m and 0.5 m, per camera at IoU 0.5)"
"$BIN" eval --data "$OUT/data" --pred "$OUT/replay" --split all

# A timestep in the middle of the sequence, where every track has had time to form.
FRAME=$(ls "$OUT/data/annotations_positions" | sed -n "$((FRAMES / 2))p" | sed 's/\.json$//; s/^0*//')
echo "== 5. pictures: frame ${FRAME:-0} on every camera with the service's boxes and track ids, and all tracks from above"
"$BIN" draw "$OUT/data" --frame "${FRAME:-0}" --tracks "$OUT/replay" --out "$OUT/contact_sheet.png"
"$BIN" draw-bev --data "$OUT/data" --pred "$OUT/replay" --split all --out "$OUT/bev.png"
echo "== done: $OUT/contact_sheet.png, $OUT/bev.png, $OUT/replay/tracks_bev.csv, server log $OUT/serve.log"
