#!/usr/bin/env bash
# The robustness suite (docs/robustness.md): renders one held-out sequence per scenario with
# its own seeds (20010, 20020, ...: no training, validation or test seed), perturbs it
# (`mcmot perturb`, its own seed), tracks it with a checkpoint and the service's tracker, scores
# it against the renderer's ground truth (BEV at 1 m and 0.5 m), writes OUT/suite.json and
# prints one markdown table.
#   scripts/eval_suite.sh [BIN] [MODEL] [OUT] [FRAMES]
# FRAMES defaults to 100. TRACKER (default: none given, so `mcmot track` uses the checkpoint's
# stored kind, as the service does), WIDTH x HEIGHT
# (default 480x270, the bundled model's image size) and SCENARIOS (keys, e.g. "clean jpeg75")
# may be set in the environment, and SEED_OFFSET (default 0), added to every synth and perturb
# seed, draws a second set of held-out sequences of the same kinds (e.g. 1000). A scenario whose OUT/eval/<key>.json exists is not rerun:
# use a fresh OUT for a full run.
set -euo pipefail
BIN=${1:-target/release/mcmot}
MODEL=${2:-models/default.safetensors}
OUT=${3:-out/suite}
FRAMES=${4:-100}
TRACKER=${TRACKER:-}
TRACKER_ARGS=()
[ -n "$TRACKER" ] && TRACKER_ARGS=(--tracker "$TRACKER")
WIDTH=${WIDTH:-480}
HEIGHT=${HEIGHT:-270}
SEED_OFFSET=${SEED_OFFSET:-0}
PY=python3
[ -x .venv/bin/python ] && PY=.venv/bin/python
WILDTRACK="--scene configs/scenes/wildtrack.toml"
MULTIVIEWX="--scene configs/scenes/multiviewx.toml"
# A rig of its own seed (no training data uses --random-rig 20150 or its offsets): 5 cameras,
# 20 m x 14 m.
RANDOM_RIG="--random-rig $((20150 + SEED_OFFSET)) --rig-cameras 5 --rig-area 20x14"

# key | label | scene (`mcmot synth` options) | people | synth seed | perturb seed |
# `mcmot perturb` options ("" for none) | `mcmot track` options (optional)
ALL_SCENARIOS=(
    "clean|as rendered (20 people)|$WILDTRACK|20|20010|0|"
    "cast15|colour casts, channel gains [0.85, 1.15]|$WILDTRACK|20|20020|20021|--channel-gain 0.85,1.15"
    "cast30|colour casts, channel gains [0.7, 1.3]|$WILDTRACK|20|20030|20031|--channel-gain 0.7,1.3"
    "combined|casts [0.7, 1.3] + gamma [0.7, 1.4] + noise 6 + blur 1.0|$WILDTRACK|20|20040|20041|--channel-gain 0.7,1.3 --gamma 0.7,1.4 --noise 6 --blur 1.0"
    "brightness|brightness [0.7, 1.3]|$WILDTRACK|20|20050|20051|--brightness 0.7,1.3"
    "gamma|gamma [0.7, 1.4]|$WILDTRACK|20|20060|20061|--gamma 0.7,1.4"
    "noise6|sensor noise, sigma 6|$WILDTRACK|20|20070|20071|--noise 6"
    "blur1|blur, sigma 1.0 px|$WILDTRACK|20|20080|20081|--blur 1.0"
    "jpeg75|JPEG, quality 75|$WILDTRACK|20|20090|20091|--jpeg 75"
    "people35|35 people|$WILDTRACK|35|20100|0|"
    "people40|40 people|$WILDTRACK|40|20110|0|"
    "multiviewx|MultiviewX geometry (6 cameras, 25 m x 16 m)|$MULTIVIEWX|20|20120|0|"
    "drop-c3|camera C3 missing (black frames)|$WILDTRACK|20|20130|20131|--drop-camera C3"
    "absent-c3|camera C3 absent from a third of the timesteps (left out)|$WILDTRACK|20|20010|20011|--absent-camera C3"
    "half-rate|every second timestep, with timestamps|$WILDTRACK|20|20010|20011|--frame-stride 2|--frame-seconds 0.1"
    "half-rate-untimed|every second timestep, no timestamps (one step each)|$WILDTRACK|20|20010|20011|--frame-stride 2"
    "calib2|calibration noise, ~2 px|$WILDTRACK|20|20140|20141|--calibration-noise 2"
    "random-rig|random rig not seen in training (5 cameras, 20 m x 14 m)|$RANDOM_RIG|20|20150|0|"
)

mkdir -p "$OUT/data" "$OUT/pred" "$OUT/eval"
: > "$OUT/scenarios.tsv"
start_all=$(date +%s)
for spec in "${ALL_SCENARIOS[@]}"; do
    IFS='|' read -r key label scene people seed pseed options track_options <<< "$spec"
    seed=$((seed + SEED_OFFSET))
    [ "$pseed" = 0 ] || pseed=$((pseed + SEED_OFFSET))
    printf '%s\t%s\t%s\t%s\t%s\t%s\n' "$key" "$label" "$people" "$seed" "$pseed" "$options" \
        >> "$OUT/scenarios.tsv"
    if [ -n "${SCENARIOS:-}" ] && [[ " $SCENARIOS " != *" $key "* ]]; then continue; fi
    [ -f "$OUT/eval/$key.json" ] && continue
    start=$(date +%s)
    clean="$OUT/data/$key-clean"
    if [ ! -f "$clean/scene.toml" ]; then
        rm -rf "$clean.tmp"
        # shellcheck disable=SC2086 # the scene's options are words
        "$BIN" synth $scene --out "$clean.tmp" --frames "$FRAMES" --seed "$seed" \
            --people "$people" --width "$WIDTH" --height "$HEIGHT" 2> "$OUT/data/$key-synth.log"
        mv "$clean.tmp" "$clean"
    fi
    seq="$clean"
    if [ -n "$options" ]; then
        seq="$OUT/data/$key"
        rm -rf "$seq"
        # shellcheck disable=SC2086 # the options are words
        "$BIN" perturb --data "$clean" --out "$seq" --seed "$pseed" $options \
            2> "$OUT/data/$key-perturb.log"
    fi
    pred="$OUT/pred/$key"
    rm -rf "$pred"
    # shellcheck disable=SC2086 # the options are words
    "$BIN" track --model "$MODEL" --data "$seq" --split all "${TRACKER_ARGS[@]}" $track_options \
        --out "$pred" > "$pred.log" 2>&1
    # Scored against the renderer's truth: the clean sequence (its calibration is the true one),
    # or for a copy with frames left out, that copy (its annotations are the clean ones).
    truth="$clean"
    [[ "$options" == *--frame-stride* ]] && truth="$seq"
    "$BIN" eval --data "$truth" --pred "$pred" --split all --json > "$OUT/eval/$key.json.tmp"
    mv "$OUT/eval/$key.json.tmp" "$OUT/eval/$key.json"
    echo "$(( $(date +%s) - start ))" > "$OUT/eval/$key.seconds"
    echo "== $label: $(( $(date +%s) - start )) s" >&2
done
echo "suite: $(( $(date +%s) - start_all )) s for the scenarios run now" >&2

# suite.json and the markdown table from OUT/scenarios.tsv and OUT/eval/*.json.
suite_table() {
    "$PY" - "$OUT" "$MODEL" "${TRACKER:-stored in the checkpoint}" "$FRAMES" <<'PY'
import json, os, sys

out, model, tracker, frames = sys.argv[1:5]
keys = ["idf1", "mota", "hota", "recall", "precision", "idsw"]
rows = []
for line in open(os.path.join(out, "scenarios.tsv")):
    key, label, people, seed, pseed, options = line.rstrip("\n").split("\t")
    row = {"scenario": label, "key": key}
    row.update(synth_seed=int(seed), people=int(people), frames=int(frames))
    if options:
        row.update(perturb_seed=int(pseed), perturb=options)
    path = os.path.join(out, "eval", key + ".json")
    if not os.path.exists(path):
        row["status"] = "not run"
        rows.append(row)
        continue
    bev = json.load(open(path))["bev"]
    row["status"] = "ok"
    row["bev"] = {t: {k: bev[t][k] for k in keys} for t in ("1.0", "0.5")}
    seconds = os.path.join(out, "eval", key + ".seconds")
    if os.path.exists(seconds):
        row["seconds"] = int(open(seconds).read())
    rows.append(row)
suite = {"model": model, "tracker": tracker, "frames": int(frames), "scenarios": rows}
with open(os.path.join(out, "suite.json"), "w") as f:
    json.dump(suite, f, indent=2)
    f.write("\n")

def pair(row, k):
    if row.get("status") != "ok":
        return ""
    a, b = (row["bev"][t][k] for t in ("1.0", "0.5"))
    return f"{a} / {b}" if k == "idsw" else f"{100 * a:.1f} / {100 * b:.1f}"

print(f"BEV at 1 m / 0.5 m, {model}, {tracker} tracker, {frames} frames a sequence")
print()
print("| scenario | seeds | IDF1 | MOTA | HOTA | Rcll | Prcn | IDs |")
print("|---|---|---|---|---|---|---|---|")
for row in rows:
    if row["status"] == "ok":
        seeds = str(row["synth_seed"]) + (f", {row['perturb_seed']}" if "perturb" in row else "")
        cells = [pair(row, k) for k in keys]
    else:
        seeds, cells = "", [row["status"]] + [""] * 5
    print(f"| {row['scenario']} | {seeds} | " + " | ".join(cells) + " |")
PY
}
suite_table
