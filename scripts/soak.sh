#!/usr/bin/env bash
# Soak test of `mcmot serve` (not in CI): the release server with the bundled model, SESSIONS
# sessions posting STEPS timesteps each, all at once, each from its own curl loop. Reports the
# errors, the latency percentiles of the frame posts and the server's resident memory over
# time. Traffic goes to 127.0.0.1 only, and every loop is bounded by STEPS.
#
#   scripts/soak.sh                      # 8 sessions x 1000 steps
#   SESSIONS=2 STEPS=50 scripts/soak.sh  # a quick look
#
# Settings (environment): SESSIONS, STEPS, FRAMES (distinct frames, looped over), WIDTH and
# HEIGHT (rendered frame size), CAMERAS (ids, comma-separated; all seven by default),
# SAMPLE_S (seconds between memory samples), OUT (where the logs and the report go), BUILD=0
# (use target/release/mcmot as it is).
set -euo pipefail
cd "$(dirname "$0")/.."

SESSIONS=${SESSIONS:-8}
STEPS=${STEPS:-1000}
FRAMES=${FRAMES:-40}
WIDTH=${WIDTH:-320}
HEIGHT=${HEIGHT:-180}
CAMERAS=${CAMERAS:-}
SAMPLE_S=${SAMPLE_S:-15}
OUT=${OUT:-out/soak}
MODEL=models/default.safetensors

for tool in curl awk sort; do
    command -v "$tool" >/dev/null || { echo "soak.sh needs $tool" >&2; exit 1; }
done
[ -f "$MODEL" ] || { echo "soak.sh: no bundled model at $MODEL" >&2; exit 1; }
rm -rf "$OUT"
mkdir -p "$OUT/scenes" "$OUT/latency"
OUT=$(cd "$OUT" && pwd)

if [ "${BUILD:-1}" = 1 ]; then cargo build --release --quiet --bin mcmot; fi
BIN=target/release/mcmot

echo "soak: rendering $FRAMES frames of ${WIDTH}x${HEIGHT}" >&2
synth_args=(--out "$OUT/data" --frames "$FRAMES" --width "$WIDTH" --height "$HEIGHT" --seed 7)
[ -n "$CAMERAS" ] && synth_args+=(--cameras "$CAMERAS")
"$BIN" synth "${synth_args[@]}" >/dev/null 2>"$OUT/synth.log"
# The rendered dataset's own calibration, as a scene named `soak`.
{
    echo "calibrations = \"$OUT/data/calibrations\""
    sed 's/^name = .*/name = "soak"/' "$OUT/data/scene.toml"
} >"$OUT/scenes/soak.toml"
mapfile -t camera_ids < <(ls "$OUT/data/Image_subsets")
# Frame files are named by the dataset's own frame numbers (not 0, 1, 2, ...).
mapfile -t frame_files < <(ls "$OUT/data/Image_subsets/${camera_ids[0]}")

# Decoding slots for every session at once: the soak measures steady service, not the
# overload answers (tests/serve_overload.rs covers those).
MCMOT_SERVE_SCENES_DIR="$OUT/scenes" \
    MCMOT_SERVE_LISTEN=127.0.0.1:0 \
    MCMOT_SERVE_MAX_CONCURRENT_DECODES="$SESSIONS" \
    RUST_LOG=warn \
    "$BIN" serve --config configs/serve.toml --model "$MODEL" \
    >"$OUT/server.out" 2>"$OUT/server.log" &
server=$!
trap 'kill "$server" 2>/dev/null || true' EXIT
for _ in $(seq 600); do
    grep -q listening "$OUT/server.out" 2>/dev/null && break
    kill -0 "$server" 2>/dev/null || { cat "$OUT/server.log" >&2; exit 1; }
    sleep 0.1
done
url=$(sed -n 's/^mcmot serve listening on //p' "$OUT/server.out")
[ -n "$url" ] || { echo "soak: the server did not start" >&2; exit 1; }

rss_kib() { awk '/^VmRSS/ {print $2}' "/proc/$server/status" 2>/dev/null || echo 0; }
start=$(date +%s)
(
    while kill -0 "$server" 2>/dev/null; do
        echo "$(($(date +%s) - start)) $(rss_kib)"
        sleep "$SAMPLE_S"
    done
) >"$OUT/rss.txt" &
sampler=$!

# One session's loop: open, STEPS frame posts (one line `status seconds` each), close.
# A 503 (full queue) is retried after its Retry-After, as a client should, and counted.
run_session() {
    local n=$1 log="$OUT/latency/$1.txt" id t f args answer code
    id=$(curl -sS --fail -H 'content-type: application/json' -d '{"scene":"soak"}' \
        "$url/v1/sessions" | sed -E 's/.*"session_id":"([0-9a-f]+)".*/\1/')
    for ((t = 0; t < STEPS; t++)); do
        f=${frame_files[t % ${#frame_files[@]}]}
        args=(-F "timestep=$t")
        for camera in "${camera_ids[@]}"; do
            args+=(-F "$camera=@$OUT/data/Image_subsets/$camera/$f")
        done
        while :; do
            answer=$(curl -sS -o /dev/null -w '%{http_code} %{time_total}' "${args[@]}" \
                "$url/v1/sessions/$id/frames" || echo "000 0")
            code=${answer%% *}
            echo "$answer" >>"$log"
            [ "$code" = 503 ] || break
            sleep 1
        done
    done
    curl -sS -o /dev/null -X DELETE "$url/v1/sessions/$id"
    echo "soak: session $n done" >&2
}

echo "soak: $SESSIONS sessions x $STEPS steps against $url" >&2
pids=()
for ((n = 0; n < SESSIONS; n++)); do
    run_session "$n" &
    pids+=($!)
done
for pid in "${pids[@]}"; do wait "$pid"; done
elapsed=$(($(date +%s) - start))
kill "$sampler" 2>/dev/null || true
echo "$elapsed $(rss_kib)" >>"$OUT/rss.txt"
kill -TERM "$server"
wait "$server" || true
trap - EXIT

cat "$OUT"/latency/*.txt >"$OUT/all.txt"
report() {
    local total ok retried errors
    total=$(wc -l <"$OUT/all.txt")
    ok=$(awk '$1 == 200' "$OUT/all.txt" | wc -l)
    retried=$(awk '$1 == 503' "$OUT/all.txt" | wc -l)
    errors=$((total - ok - retried))
    pct() { awk '$1 == 200 {print $2}' "$OUT/all.txt" | sort -n |
        awk -v p="$1" '{v[NR] = $1} END {i = int(NR * p / 100 + 0.999); if (i < 1) i = 1; printf "%.0f", v[i] * 1000}'; }
    echo "soak: $SESSIONS sessions x $STEPS steps, $(( ${#camera_ids[@]} )) cameras of ${WIDTH}x${HEIGHT}, $elapsed s, $(nproc) cores"
    echo
    echo "| frame posts | 200 | errors | 503 retried | p50 ms | p95 ms | p99 ms | steps/s |"
    echo "|---|---|---|---|---|---|---|---|"
    echo "| $total | $ok | $errors | $retried | $(pct 50) | $(pct 95) | $(pct 99) | $(awk -v n="$ok" -v s="$elapsed" 'BEGIN {printf "%.1f", n / (s > 0 ? s : 1)}') |"
    echo
    echo "| seconds | RSS MiB |"
    echo "|---|---|"
    # At most about ten rows: every k-th sample, and the last.
    awk -v rows=10 '{t[NR] = $1; r[NR] = $2} END {k = int((NR + rows - 1) / rows); if (k < 1) k = 1;
        for (i = 1; i <= NR; i++) if ((i - 1) % k == 0 || i == NR) printf "| %d | %.0f |\n", t[i], r[i] / 1024}' \
        "$OUT/rss.txt"
}
report | tee "$OUT/report.md"
