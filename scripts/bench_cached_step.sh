#!/usr/bin/env bash
# A whole-model training step against a step on cached features (docs/experiments.md): stage 4
# of the bundled recipe (configs/train/synth-small-480-layouts.toml, batch 2: backbone, lift,
# BEV encoder, heads and decoder forward and backward) and `mcmot train-heads` with
# configs/train/association.toml at the same batch of 2 (the cached lifted features through the
# frozen BEV encoder, the association heads forward and backward), alternated ROUNDS times in
# one run. Prints each run's median step time, skipping the first 3 steps of each (warm-up).
#   scripts/bench_cached_step.sh [BIN] [DATA] [CACHE] [STEPS]
# DATA is a dataset the cache was written for (`mcmot cache-features`).
set -euo pipefail
BIN=${1:-target/release/mcmot}
DATA=${2:-out/train-default/train}
CACHE=${3:-out/cache/train}
STEPS=${4:-20}
ROUNDS=${ROUNDS:-2}
MODEL=${MODEL:-models/default.safetensors}
PY=python3
[ -x .venv/bin/python ] && PY=.venv/bin/python
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
sed -e "s/^steps = .*/steps = $STEPS/" -e "s/^batch = .*/batch = 2/" \
    configs/train/association.toml > "$WORK/heads.toml"
# The recipe file's relative paths resolve from its own directory.
sed -e "s/^steps = .*/steps = 1000000/" -e "s/^validate_every = .*/validate_every = 1000000/" \
    configs/train/synth-small-480-layouts.toml > configs/train/.bench-whole.toml
trap 'rm -rf "$WORK" configs/train/.bench-whole.toml' EXIT
median() {
    "$PY" - "$@" <<'PY'
import json, statistics, sys
kind, path = sys.argv[1:3]
rows = [json.loads(line) for line in open(path)]
rows = [r for r in rows if "elapsed_s" in r or "seconds" in r]
if kind == "whole":
    times = [b["elapsed_s"] - a["elapsed_s"] for a, b in zip(rows, rows[1:])]
else:
    times = [r["seconds"] for r in rows]
print(f"{statistics.median(times[3:]):.3f}")
PY
}
for round in $(seq 1 "$ROUNDS"); do
    rm -rf "$WORK/whole" "$WORK/heads"
    "$BIN" train --config configs/train/.bench-whole.toml --data "$DATA" --init "$MODEL" \
        --out "$WORK/whole" --stop-at "$STEPS" > "$WORK/whole.txt" 2>&1
    whole=$(median whole "$WORK/whole/log.jsonl")
    "$BIN" train-heads --config "$WORK/heads.toml" --init "$MODEL" --data "$DATA" \
        --cache "$CACHE" --out "$WORK/heads" > "$WORK/heads.txt" 2>&1
    heads=$(median heads "$WORK/heads/heads-log.jsonl")
    ratio=$("$PY" -c "print(f'{$whole / $heads:.1f}')")
    echo "round $round: whole-model step $whole s, cached heads step $heads s (batch 2 each): ${ratio}x"
done
