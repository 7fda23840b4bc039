#!/usr/bin/env bash
# Checks that two builds of mcmot give the same outputs byte for byte on one held-out synthetic
# sequence: `mcmot track` for every tracker kind (and the checkpoint's default), `mcmot replay`'s
# files, and the service's answers apart from `timings_ms` and `session_id`. For refactors
# that must not change behaviour.
#   [FRAMES=12] scripts/same_outputs.sh OLD_BIN NEW_BIN [MODEL] [OUT]
set -euo pipefail
cd "$(dirname "$0")/.."
OLD=$1
NEW=$2
MODEL=${3:-models/default.safetensors}
OUT=${4:-out/same-outputs}
PYTHON=${PYTHON:-.venv/bin/python}
FRAMES=${FRAMES:-12}
rm -rf "$OUT"
mkdir -p "$OUT"
"$NEW" synth --scene configs/scenes/wildtrack.toml --out "$OUT/data" --frames "$FRAMES" --seed 9001 \
    > /dev/null 2>&1

outputs() {
    local bin=$1 dest=$2
    for kind in default queries sort sort-heatmap; do
        local flag=()
        [ "$kind" != default ] && flag=(--tracker "$kind")
        "$bin" track --model "$MODEL" --data "$OUT/data" --split all --out "$dest/track-$kind" \
            "${flag[@]}" > /dev/null 2>&1
    done
    "$bin" serve --model "$MODEL" --listen 127.0.0.1:0 > "$dest/serve.out" 2> "$dest/serve.log" &
    local server=$!
    local url=""
    for _ in $(seq 1 600); do
        url=$(sed -n 's/^mcmot serve listening on //p' "$dest/serve.out")
        [ -n "$url" ] && break
        sleep 0.1
    done
    [ -n "$url" ] || { cat "$dest/serve.log"; kill $server; exit 1; }
    "$bin" replay --server "$url" --data "$OUT/data" --split all --out "$dest/replay" > /dev/null 2>&1
    "$PYTHON" scripts/dump_answers.py "$url" "$OUT/data" "$dest/answers.jsonl"
    kill -TERM $server
    wait $server || true
    rm "$dest/serve.out" "$dest/serve.log"
}

outputs "$OLD" "$OUT/old"
outputs "$NEW" "$OUT/new"
if diff -r "$OUT/old" "$OUT/new" > "$OUT/diff.txt"; then
    echo "same outputs: $(find "$OUT/new" -type f | wc -l) files byte-identical ($OUT)"
else
    echo "outputs differ ($OUT/diff.txt):"
    head -20 "$OUT/diff.txt"
    exit 1
fi
