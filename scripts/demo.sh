#!/usr/bin/env bash
# The demo on the bundled defaults: render a held-out synthetic WILDTRACK-geometry sequence,
# draw one timestep, start `mcmot serve`, replay the sequence through its HTTP API, score the
# service's tracks with `mcmot eval`, and stop the server.
set -euo pipefail
BIN=${1:-target/release/mcmot}
OUT=${2:-out/demo}
SEED=${DEMO_SEED:-9001}
FRAMES=${DEMO_FRAMES:-40}
MODEL=${DEMO_MODEL:-models/default.safetensors}
mkdir -p "$OUT"

echo "== 1. synthetic sequence: seed $SEED (not a training seed), $FRAMES frames, 7 WILDTRACK cameras -> $OUT/data"
rm -rf "$OUT/data"
"$BIN" synth --scene configs/scenes/wildtrack.toml --out "$OUT/data" --frames "$FRAMES" --seed "$SEED"
"$BIN" inspect "$OUT/data"

echo "== 2. contact sheet of frame 0 (annotated boxes + projected 3D targets) -> $OUT/contact_sheet.png"
"$BIN" draw "$OUT/data" --frame 0 --out "$OUT/contact_sheet.png"

if [ ! -f "$MODEL" ]; then
    MODEL="$OUT/untrained.safetensors"
    echo "== no trained model is bundled yet: serving a RANDOMLY INITIALIZED small model ($MODEL);"
    echo "   the API works end to end, the tracks and the scores below are meaningless"
    "$BIN" init --config configs/model/small.toml --out "$MODEL"
fi

echo "== 3. mcmot serve on a free loopback port with $MODEL"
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

echo "== 4. replay the whole sequence through the HTTP API -> $OUT/replay"
"$BIN" replay --server "$URL" --data "$OUT/data" --split all --out "$OUT/replay"

echo "== 5. scores of the service's tracks (BEV at 1 m and 0.5 m, per camera at IoU 0.5)"
"$BIN" eval --data "$OUT/data" --pred "$OUT/replay" --split all

kill -TERM $SERVER
wait $SERVER
trap - EXIT
echo "== done: $OUT/contact_sheet.png, $OUT/replay/tracks_bev.csv, server log $OUT/serve.log"
