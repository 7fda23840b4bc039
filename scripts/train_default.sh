#!/usr/bin/env bash
# Reproduces the bundled model (models/README.md): renders the training data (seed 1), runs the
# recipe, tunes the served tracker's thresholds on the held-back frames into
# models/default.safetensors, and tracks and scores the held-out test sequence (seed 2) with it.
# Four stages: the 240x135 recipe from scratch (5000 steps, about 47 minutes on 2 idle CPU
# cores; 65 when the bundled model trained), that checkpoint fine-tuned at the frames' full 480x270 (1500 steps, about 43
# minutes), then fine-tuned again with per-camera image augmentation (800 steps, about 25
# minutes), then fine-tuned on the training data together with domain-randomized renders from
# eight random camera rigs and from WILDTRACK's rig with crowds of up to 40 people (1200 steps,
# about 42 minutes; stage 4), then the association heads on cached features and the
# appearance head on crops (steps 6 and 7, about 45 minutes with their tuning): about 3 h 55 in
# all by the bundled run's rates, 3 h 20 – 3 h 35 by today's (docs/experiments.md, ninth and
# sixteenth sessions), not yet timed end to end.
set -euo pipefail
BIN=${1:-target/release/mcmot}
OUT=${2:-out/train-default}
RECIPE=${RECIPE:-configs/train/synth-small.toml}
# An empty stage is skipped: FINETUNE= AUGMENT= LAYOUTS= serves stage 1's checkpoint (as for the
# ablations of docs/experiments.md).
FINETUNE=${FINETUNE-configs/train/synth-small-480-finetune.toml}
# AUGMENT= LAYOUTS= serves stage 2's checkpoint (the model before augmentation).
AUGMENT=${AUGMENT-configs/train/synth-small-480-augment.toml}
# LAYOUTS= serves stage 3's checkpoint (the model trained on WILDTRACK's rig only).
LAYOUTS=${LAYOUTS-configs/train/synth-small-480-layouts.toml}
MODEL_OUT=${MODEL_OUT:-models/default.safetensors}
mkdir -p "$OUT"

if [ ! -d "$OUT/train" ]; then
    echo "== 1. training data: seed 1, 1200 frames, a new site look every 50, 7 WILDTRACK cameras -> $OUT/train"
    "$BIN" synth --scene configs/scenes/wildtrack.toml --out "$OUT/train" --frames 1200 --seed 1 \
        --backdrop-every 50
fi
# Validation sequences (seeds no training or test uses) for tuning re-identification: its
# horizon of several seconds needs more people leaving and coming back than the held-back
# frames show.
for SEED in 101 102 103; do
    if [ ! -d "$OUT/val-$SEED" ]; then
        echo "== 1b. validation sequence: seed $SEED, 100 frames -> $OUT/val-$SEED"
        "$BIN" synth --scene configs/scenes/wildtrack.toml --out "$OUT/val-$SEED" --frames 100 \
            --seed "$SEED"
    fi
done
# Stage 4's extra training data: eight random rigs (3 to 8 cameras around areas of random size;
# seeds no suite scenario uses) and WILDTRACK's rig with 20 to 40 people, every one with
# `--randomize all`. None is MultiviewX's geometry: that is the suite's held-out layout.
RIG_PEOPLE=(15 25 40 20 30 35 20 28)
LAYOUT_DATA=()
for i in 0 1 2 3 4 5 6 7; do
    SEED=$((3001 + i))
    LAYOUT_DATA+=(--extra-data "$OUT/layouts/rig-$SEED")
    [ -d "$OUT/layouts/rig-$SEED" ] && continue
    echo "== 1c. stage 4 data: random rig $SEED, 150 frames, ${RIG_PEOPLE[$i]} people"
    "$BIN" synth --random-rig "$SEED" --out "$OUT/layouts/rig-$SEED" --frames 150 --seed "$SEED" \
        --people "${RIG_PEOPLE[$i]}" --randomize all --backdrop-every 50
done
for SPEC in 3101:400:35 3102:300:40 3103:300:20; do
    IFS=: read -r SEED FRAMES PEOPLE <<< "$SPEC"
    LAYOUT_DATA+=(--extra-data "$OUT/layouts/wt-$SEED")
    [ -d "$OUT/layouts/wt-$SEED" ] && continue
    echo "== 1c. stage 4 data: WILDTRACK's rig, seed $SEED, $FRAMES frames, $PEOPLE people"
    "$BIN" synth --scene configs/scenes/wildtrack.toml --out "$OUT/layouts/wt-$SEED" \
        --frames "$FRAMES" --seed "$SEED" --people "$PEOPLE" --randomize all --backdrop-every 50
done
# Harder validation sequences for the last tuning step: a crowd (seed 104, 35 people), and
# seeds 102 and 103 under per-camera colour casts (with gamma, noise and blur on 102).
if [ ! -d "$OUT/val-104-people35" ]; then
    "$BIN" synth --scene configs/scenes/wildtrack.toml --out "$OUT/val-104-people35" --frames 100 \
        --seed 104 --people 35
fi
if [ ! -d "$OUT/val-102-combined" ]; then
    "$BIN" perturb --data "$OUT/val-102" --out "$OUT/val-102-combined" --seed 1021 \
        --channel-gain 0.7,1.3 --gamma 0.7,1.4 --noise 6 --blur 1.0
fi
if [ ! -d "$OUT/val-103-cast30" ]; then
    "$BIN" perturb --data "$OUT/val-103" --out "$OUT/val-103-cast30" --seed 1031 \
        --channel-gain 0.7,1.3
fi
if [ ! -d "$OUT/test" ]; then
    echo "== 2. held-out test sequence: seed 2, 100 frames -> $OUT/test"
    "$BIN" synth --scene configs/scenes/wildtrack.toml --out "$OUT/test" --frames 100 --seed 2
fi

echo "== 3. training with $RECIPE -> $OUT/run (resumes a stopped run)"
RESUME=""
[ -f "$OUT/run/state.json" ] && RESUME="--resume"
"$BIN" train --config "$RECIPE" --data "$OUT/train" --out "$OUT/run" $RESUME
CHECKPOINT="$OUT/run/best.safetensors"
if [ -n "$FINETUNE" ]; then
    echo "== 3b. fine-tuning $CHECKPOINT with $FINETUNE -> $OUT/finetune (resumes a stopped run)"
    START=(--init "$CHECKPOINT")
    [ -f "$OUT/finetune/state.json" ] && START=(--resume)
    "$BIN" train --config "$FINETUNE" --data "$OUT/train" --out "$OUT/finetune" "${START[@]}"
    CHECKPOINT="$OUT/finetune/best.safetensors"
fi
if [ -n "$AUGMENT" ]; then
    echo "== 3c. fine-tuning $CHECKPOINT with augmentation, $AUGMENT -> $OUT/augment"
    START=(--init "$CHECKPOINT")
    [ -f "$OUT/augment/state.json" ] && START=(--resume)
    "$BIN" train --config "$AUGMENT" --data "$OUT/train" --out "$OUT/augment" "${START[@]}"
    CHECKPOINT="$OUT/augment/best.safetensors"
fi
if [ -n "$LAYOUTS" ]; then
    echo "== 3d. fine-tuning $CHECKPOINT on many layouts, $LAYOUTS -> $OUT/layouts-run"
    START=(--init "$CHECKPOINT")
    [ -f "$OUT/layouts-run/state.json" ] && START=(--resume)
    "$BIN" train --config "$LAYOUTS" --data "$OUT/train" "${LAYOUT_DATA[@]}" \
        --out "$OUT/layouts-run" "${START[@]}"
    CHECKPOINT="$OUT/layouts-run/best.safetensors"
fi

# The served association (configs/serve.toml) gets its thresholds, patience, the cap on SORT's
# Mahalanobis gate and the weight and gate of the looks (colours) tuned on the training data's
# held-back frames, then its re-identification also on the validation sequences; never on the
# test sequence (docs/experiments.md).
SERVE_TRACKER=${SERVE_TRACKER:-sort-heatmap}
echo "== 4. the $SERVE_TRACKER tracker config on the held-back frames -> $MODEL_OUT"
"$BIN" tune --model "$CHECKPOINT" --data "$OUT/train" --split test \
    --tracker "$SERVE_TRACKER" --candidates 0.5,0.6,0.7,0.8 \
    --track-candidates 0.1,0.2,0.3 --min-hits-candidates 1 \
    --patience-candidates 3,6 --match-dist-candidates 2.0,3.0,4.0 \
    --look-weight-candidates 0,4,8,16 --look-gate-candidates 0.25,0.35,0.5,2.5 --out "$MODEL_OUT" \
    | tee "$OUT/tune.txt"
DET_THRESH=$(sed -n 's/^det_thresh \([0-9.]*\), .* stored in .*/\1/p' "$OUT/tune.txt")
echo "== 4b. re-identification by look on top of it, on the held-back frames and the validation sequences"
"$BIN" tune --model "$MODEL_OUT" --data "$OUT/train" --split test \
    --extra-data "$OUT/val-101" --extra-data "$OUT/val-102" --extra-data "$OUT/val-103" \
    --tracker "$SERVE_TRACKER" --candidates "$DET_THRESH" \
    --reid-patience-candidates 0,5,10,15,20 --reid-gate-candidates 0.1,0.15,0.2,0.25
# Colour casts make the looks less alike across cameras, so gates tuned on clean frames alone
# merge different people: the thresholds and gates once more, over clean, crowded and cast
# validation sequences (the other knobs keep what 4 and 4b chose).
echo "== 4c. thresholds and gates on the held-back frames and six validation sequences"
"$BIN" tune --model "$MODEL_OUT" --data "$OUT/train" --split test \
    --extra-data "$OUT/val-101" --extra-data "$OUT/val-102" --extra-data "$OUT/val-103" \
    --extra-data "$OUT/val-104-people35" --extra-data "$OUT/val-102-combined" \
    --extra-data "$OUT/val-103-cast30" --tracker "$SERVE_TRACKER" --candidates 0.5,0.6 \
    --track-candidates 0.1,0.2 --match-dist-candidates 3,4 --look-gate-candidates 0.25,0.5 \
    --reid-gate-candidates 0.1,0.15
# SORT's filter trusted the heatmap's positions too much (detection noise 0.15 m): a person's
# peak jumps a metre or more near the area's edge and where few cameras see them, the gate
# misses it and a new id starts. Its noises and gate, the edge margin (weak detections there
# are people walking out, whom nobody annotates), and the gates they interact with, once more
# over the same sequences.
echo "== 4d. the Kalman filter's noises, the edge margin and the gates on the same sequences"
"$BIN" tune --model "$MODEL_OUT" --data "$OUT/train" --split test \
    --extra-data "$OUT/val-101" --extra-data "$OUT/val-102" --extra-data "$OUT/val-103" \
    --extra-data "$OUT/val-104-people35" --extra-data "$OUT/val-102-combined" \
    --extra-data "$OUT/val-103-cast30" --tracker "$SERVE_TRACKER" --candidates 0.5,0.6 \
    --match-dist-candidates 2,3 --measure-std-candidates 0.4,0.6 --accel-std-candidates 0.5,1 \
    --edge-margin-candidates 0,0.5 --look-gate-candidates 0.35,0.45 --reid-gate-candidates 0.1,0.15
# The heatmap misses a person for a step here and there, mostly where few cameras see them:
# a confirmed track is still reported for a step or two at its prediction (status
# `predicted`), on the same sequences.
echo "== 4e. reporting coasting tracks at their prediction, on the same sequences"
"$BIN" tune --model "$MODEL_OUT" --data "$OUT/train" --split test \
    --extra-data "$OUT/val-101" --extra-data "$OUT/val-102" --extra-data "$OUT/val-103" \
    --extra-data "$OUT/val-104-people35" --extra-data "$OUT/val-102-combined" \
    --extra-data "$OUT/val-103-cast30" --tracker "$SERVE_TRACKER" --candidates 0.4,0.5,0.6 \
    --report-coasting-candidates 0,1,2,3 | tee "$OUT/tune-4e.txt"
# A client that falls behind posts every second timestep, with timestamps: one interval is
# then 1 s. Two people closer than about 1 m share one heatmap peak, and after 1 s unseen the
# second is no longer reported, or the filter's wide gate hands a neighbour's weak detection
# to their track. The heat at a missed track's prediction (coast_support) and a cap on the
# weak detections' distance (weak_match_dist), on the same sequences at both rates.
for SEQ in val-101 val-102 val-103 val-104-people35 val-102-combined val-103-cast30; do
    [ -d "$OUT/$SEQ-half" ] || "$BIN" perturb --data "$OUT/$SEQ" --out "$OUT/$SEQ-half" \
        --seed 1 --frame-stride 2
done
echo "== 4f. coasting on heat and the weak detections' reach, every timestep and every second"
"$BIN" tune --model "$MODEL_OUT" --data "$OUT/train" --split test \
    --extra-data "$OUT/val-101" --extra-data "$OUT/val-102" --extra-data "$OUT/val-103" \
    --extra-data "$OUT/val-104-people35" --extra-data "$OUT/val-102-combined" \
    --extra-data "$OUT/val-103-cast30" --extra-data "$OUT/val-101-half" \
    --extra-data "$OUT/val-102-half" --extra-data "$OUT/val-103-half" \
    --extra-data "$OUT/val-104-people35-half" --extra-data "$OUT/val-102-combined-half" \
    --extra-data "$OUT/val-103-cast30-half" --frame-seconds 0.1 --tracker "$SERVE_TRACKER" \
    --candidates "$(sed -n 's/^det_thresh \([0-9.]*\), .* stored in .*/\1/p' "$OUT/tune-4e.txt")" \
    --coast-support-candidates 0,0.3 --weak-match-dist-candidates 0,0.75,1,1.5,2 \
    | tee "$OUT/tune-4f.txt"
# A camera that sends no frame for a timestep leaves the cells it sees to fewer views, and fewer
# views leave more ghosts: a detection there may need a higher score to start a track. Tuned on
# copies of the six validation sequences with one camera absent from every third timestep.
ABSENT=(val-101:C1 val-102:C3 val-103:C5 val-104-people35:C2 val-102-combined:C4 val-103-cast30:C6)
for i in "${!ABSENT[@]}"; do
    SEQ=${ABSENT[$i]%%:*}
    [ -d "$OUT/$SEQ-absent" ] || "$BIN" perturb --data "$OUT/$SEQ" --out "$OUT/$SEQ-absent" \
        --seed $((31001 + i)) --absent-camera "${ABSENT[$i]##*:}"
done
echo "== 4g. the score that starts a track where an absent camera would see"
"$BIN" tune --model "$MODEL_OUT" --data "$OUT/val-101-absent" --split all \
    --extra-data "$OUT/val-102-absent" --extra-data "$OUT/val-103-absent" \
    --extra-data "$OUT/val-104-people35-absent" --extra-data "$OUT/val-102-combined-absent" \
    --extra-data "$OUT/val-103-cast30-absent" --tracker "$SERVE_TRACKER" \
    --candidates "$(sed -n 's/^det_thresh \([0-9.]*\), .* stored in .*/\1/p' "$OUT/tune-4f.txt")" \
    --absent-view-thresh-candidates 0,0.6,0.7,0.8,0.9,1 | tee "$OUT/tune-4g.txt"

# The association heads (docs/training.md, "Training on cached features"): the tuned detector
# stays frozen; its backbone-and-lift features of the training frames are cached for two
# renders (as rendered, and augmented), and the motion and re-identification heads train on
# the cache. The served config stays the colour looks' of steps 4f and 4g (the heads' cues
# off): on the same sequences the learned cues alone reached IDF1 87.7 % against the looks' 93.1 %
# (docs/experiments.md, eleventh session). 6d tunes the learned cues with the looks off into
# $OUT/heads/learned.safetensors, the checkpoint to compare and to build on.
HEADS=${HEADS-configs/train/association.toml}
if [ -n "$HEADS" ]; then
    if [ ! -f "$OUT/cache/train/render-1.safetensors" ]; then
        echo "== 6. feature cache of the training frames -> $OUT/cache/train"
        "$BIN" cache-features --model "$MODEL_OUT" --data "$OUT/train" --config "$HEADS" \
            --out "$OUT/cache/train" --seed-offset 100
    fi
    echo "== 6b. association heads on the cache, $HEADS -> $OUT/heads"
    "$BIN" train-heads --config "$HEADS" --init "$MODEL_OUT" --data "$OUT/train" \
        --cache "$OUT/cache/train" --out "$OUT/heads"
    echo "== 6c. the heads' checkpoint with steps 4f and 4g's tracker config -> $MODEL_OUT"
    TUNED=$(sed -n 's/^det_thresh \(.*\) (IDF1 .* stored in .*/\1/p' "$OUT/tune-4g.txt")
    knob() { echo "$TUNED" | tr ',' '\n' | sed -n "s/^ *$1 //p"; }
    "$BIN" tune --model "$OUT/heads/heads.safetensors" --data "$OUT/val-101" --split test \
        --tracker "$SERVE_TRACKER" --candidates "$(echo "$TUNED" | cut -d, -f1)" \
        --report-coasting-candidates "$(knob report_coasting)" \
        --coast-support-candidates "$(knob coast_support)" \
        --weak-match-dist-candidates "$(knob weak_match_dist)" \
        --absent-view-thresh-candidates "$(knob absent_view_thresh)" \
        --look-weight-candidates "$(knob look_weight)" --look-gate-candidates "$(knob look_gate)" \
        --reid-patience-candidates "$(knob reid_patience)" --reid-gate-candidates "$(knob reid_gate)" \
        --motion-weight-candidates 0 --embedding-weight-candidates 0 --out "$MODEL_OUT"
    echo "== 6d. the learned cues' knobs, looks off, on the held-back frames and six validation sequences"
    "$BIN" tune --model "$OUT/heads/heads.safetensors" --data "$OUT/train" --split test \
        --extra-data "$OUT/val-101" --extra-data "$OUT/val-102" --extra-data "$OUT/val-103" \
        --extra-data "$OUT/val-104-people35" --extra-data "$OUT/val-102-combined" \
        --extra-data "$OUT/val-103-cast30" --tracker "$SERVE_TRACKER" --candidates 0.5 \
        --motion-weight-candidates 0,0.5 --embedding-weight-candidates 0,2,4 \
        --embedding-gate-candidates 0.3,0.5,0.8,2 --embedding-reid-patience-candidates 0,10 \
        --embedding-reid-gate-candidates 0.15,0.3 --out "$OUT/heads/learned.safetensors" \
        | tee "$OUT/tune-heads.txt"
fi

# The learned appearance (docs/training.md, "The learned appearance"): a small CNN over each
# camera's crop of a person, trained on the annotated people of every training render (the
# detector stays as it is), takes the colour looks' place. 7b tunes its embedding's knobs with
# the looks off, on the held-back frames and the six validation sequences, into $MODEL_OUT.
APPEARANCE=${APPEARANCE-configs/train/appearance.toml}
if [ -n "$APPEARANCE" ]; then
    echo "== 7. the appearance head on the training renders' crops, $APPEARANCE -> $OUT/appearance"
    "$BIN" train-appearance --config "$APPEARANCE" --init "$MODEL_OUT" --data "$OUT/train" \
        "${LAYOUT_DATA[@]/#--extra-data/--data}" --out "$OUT/appearance"
    echo "== 7b. the embedding's knobs, looks off -> $MODEL_OUT"
    "$BIN" tune --model "$OUT/appearance/appearance.safetensors" --data "$OUT/train" --split test \
        --extra-data "$OUT/val-101" --extra-data "$OUT/val-102" --extra-data "$OUT/val-103" \
        --extra-data "$OUT/val-104-people35" --extra-data "$OUT/val-102-combined" \
        --extra-data "$OUT/val-103-cast30" --tracker "$SERVE_TRACKER" --candidates 0.5 \
        --embedding-weight-candidates 4,8,16 --embedding-gate-candidates 0.2,0.3,0.5 \
        --embedding-reid-patience-candidates 0,15,25 --embedding-reid-gate-candidates 0.05,0.1,0.2 \
        --out "$MODEL_OUT" | tee "$OUT/tune-appearance.txt"
fi

echo "== 5. $SERVE_TRACKER tracker on the held-out sequence"
"$BIN" track --model "$MODEL_OUT" --data "$OUT/test" --split all --tracker "$SERVE_TRACKER" \
    --out "$OUT/test-$SERVE_TRACKER"
"$BIN" eval --data "$OUT/test" --pred "$OUT/test-$SERVE_TRACKER" --split all
echo "== done: $MODEL_OUT (training curves: $(dirname "$CHECKPOINT")/curves.png; every tracker on four seeds:"
echo "   scripts/eval_default.sh $BIN $MODEL_OUT)"
