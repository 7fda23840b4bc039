#!/usr/bin/env bash
# Makes tests/fixtures/model/tiny-overfit.safetensors, the checkpoint that
# tests/track_overfit_fixture.rs tracks with: the tiny `bev` model trained once on the tiny
# synthetic scene of the overfit test (2 cameras, 3 people, 10 frames), with its det_thresh
# chosen on that scene. Run it only to remake the fixture: a retrain follows the host's float
# arithmetic, so its weights (and the IDF1 it reaches) differ from host to host. The test pins
# the outcome of one committed run instead.
#   bash scripts/make_overfit_fixture.sh [target/release/mcmot]
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${1:-target/release/mcmot}
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
# The same scene as tests/track_overfit_fixture.rs and tests/train_overfit.rs render.
"$BIN" synth --frames 10 --seed 5 --people 3 --cameras C1,C5 --width 192 --height 108 \
    --out "$WORK/data"
# One thread: one float reduction order for the whole run.
MCMOT_THREADS=1 "$BIN" train --config configs/train/tiny-overfit.toml --data "$WORK/data" \
    --out "$WORK/run"
cp "$WORK/run/best.safetensors" tests/fixtures/model/tiny-overfit.safetensors
echo "wrote tests/fixtures/model/tiny-overfit.safetensors"
