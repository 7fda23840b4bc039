#!/usr/bin/env bash
# Soak test of `mcmot serve` (not in CI): the release server with the bundled model, SESSIONS
# sessions posting STEPS timesteps each, all at once, each from its own curl loop. Reports the
# errors, the latency percentiles of the frame posts and the server's resident memory over
# time. Traffic goes to 127.0.0.1 only, and every loop is bounded by STEPS.
#
#   scripts/soak.sh                      # 8 sessions x 1000 steps
#   SESSIONS=2 STEPS=50 scripts/soak.sh  # a quick look
#   scripts/soak.sh --cluster 3          # through scripts/cluster.sh: Redis, 3 replicas,
#                                        # HAProxy; replica KILL (2) gets kill -9 halfway
#
# With --cluster, a 502, a 503 or a lost connection is retried (the same timestep), as a
# client of a replicated service should, and counted; the report gives each replica's memory.
# Settings (environment): SESSIONS, STEPS, FRAMES (distinct frames, looped over), WIDTH and
# HEIGHT (rendered frame size), CAMERAS (ids, comma-separated; all seven by default),
# SAMPLE_S (seconds between memory samples), OUT (where the logs and the report go), BUILD=0
# (use target/release/mcmot as it is), MCMOT_BIN (another binary; implies BUILD=0), KILL
# (with --cluster: the replica killed halfway; 0: none).
set -euo pipefail
cd "$(dirname "$0")/.."

CLUSTER=0
case "${1:-}" in
    --cluster) CLUSTER=${2:?--cluster needs a replica count}; shift 2 ;;
    "") ;;
    *) echo "usage: scripts/soak.sh [--cluster N]" >&2; exit 2 ;;
esac
KILL=${KILL:-2}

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

if [ -n "${MCMOT_BIN:-}" ]; then
    BIN=$MCMOT_BIN
else
    if [ "${BUILD:-1}" = 1 ]; then cargo build --release --quiet --bin mcmot; fi
    BIN=${CARGO_TARGET_DIR:-target}/release/mcmot
fi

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
if [ "$CLUSTER" -gt 0 ]; then
    export MCMOT_BIN=$BIN MCMOT_CLUSTER_DIR="$OUT/cluster" RUST_LOG=warn
    export MCMOT_SERVE_SCENES_DIR="$OUT/scenes" MCMOT_SERVE_MODEL="$PWD/$MODEL"
    export MCMOT_SERVE_MAX_CONCURRENT_DECODES="$SESSIONS"
    trap 'scripts/cluster.sh down >/dev/null 2>&1 || true' EXIT
    scripts/cluster.sh up "$CLUSTER" | tee "$OUT/cluster.txt" >&2
    url=$(awk '$1 == "proxy" {print $2}' "$OUT/cluster.txt")
    mapfile -t servers < <(awk '$1 == "replica" {print $3}' "$OUT/cluster.txt")
else
    MCMOT_SERVE_SCENES_DIR="$OUT/scenes" \
        MCMOT_SERVE_LISTEN=127.0.0.1:0 \
        MCMOT_SERVE_MAX_CONCURRENT_DECODES="$SESSIONS" \
        RUST_LOG=warn \
        "$BIN" serve --config configs/serve.toml --model "$MODEL" \
        >"$OUT/server.out" 2>"$OUT/server.log" &
    servers=($!)
    trap 'kill "${servers[0]}" 2>/dev/null || true' EXIT
    for _ in $(seq 600); do
        grep -q listening "$OUT/server.out" 2>/dev/null && break
        kill -0 "${servers[0]}" 2>/dev/null || { cat "$OUT/server.log" >&2; exit 1; }
        sleep 0.1
    done
    url=$(sed -n 's/^mcmot serve listening on //p' "$OUT/server.out")
fi
[ -n "$url" ] || { echo "soak: the server did not start" >&2; exit 1; }

# One column per server (0 once it is gone).
rss_kib() {
    local pid line=""
    for pid in "${servers[@]}"; do
        line+=" $(awk '/^VmRSS/ {v = $2} END {print v + 0}' "/proc/$pid/status" 2>/dev/null || echo 0)"
    done
    echo "${line# }"
}
start=$(date +%s)
(
    while kill -0 $$ 2>/dev/null; do
        echo "$(($(date +%s) - start)) $(rss_kib)"
        sleep "$SAMPLE_S"
    done
) >"$OUT/rss.txt" &
sampler=$!

# With a cluster: kill -9 one replica once half of all frame posts are done.
killer=
if [ "$CLUSTER" -gt 0 ] && [ "$KILL" -gt 0 ]; then
    (
        while [ "$(cat "$OUT"/latency/*.txt 2>/dev/null | wc -l)" -lt $((SESSIONS * STEPS / 2)) ]; do
            kill -0 $$ 2>/dev/null || exit 0
            sleep 0.2
        done
        kill -KILL "${servers[KILL - 1]}"
        echo "soak: killed replica $KILL (pid ${servers[KILL - 1]}) at $(($(date +%s) - start)) s" >&2
        echo "$(($(date +%s) - start))" >"$OUT/killed_at"
    ) &
    killer=$!
fi

# One session's loop: open, STEPS frame posts (one line `status seconds` each), close.
# A 503 (full queue, store or no replica) is retried after its Retry-After, as a client
# should, and counted; with a cluster so are a 502 and a lost connection (000).
run_session() {
    local n=$1 log="$OUT/latency/$1.txt" id t f args answer code
    id=$(curl -sS --fail --retry 3 -H 'content-type: application/json' -d '{"scene":"soak"}' \
        "$url/v1/sessions" | sed -E 's/.*"session_id":"([0-9A-Za-z_-]+)".*/\1/')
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
            case "$code" in
                503) ;;
                502 | 000) [ "$CLUSTER" -gt 0 ] || break ;;
                *) break ;;
            esac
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
[ -z "$killer" ] || kill "$killer" 2>/dev/null || true
echo "$elapsed $(rss_kib)" >>"$OUT/rss.txt"
if [ "$CLUSTER" -gt 0 ]; then
    scripts/cluster.sh down
else
    kill -TERM "${servers[0]}"
    wait "${servers[0]}" || true
fi
trap - EXIT

cat "$OUT"/latency/*.txt >"$OUT/all.txt"
report() {
    local total ok retried errors
    total=$(wc -l <"$OUT/all.txt")
    ok=$(awk '$1 == 200' "$OUT/all.txt" | wc -l)
    retried=$(awk -v c="$CLUSTER" '$1 == 503 || (c > 0 && ($1 == 502 || $1 == "000"))' "$OUT/all.txt" | wc -l)
    errors=$((total - ok - retried))
    pct() { awk '$1 == 200 {print $2}' "$OUT/all.txt" | sort -n |
        awk -v p="$1" '{v[NR] = $1} END {i = int(NR * p / 100 + 0.999); if (i < 1) i = 1; printf "%.0f", v[i] * 1000}'; }
    echo "soak: $SESSIONS sessions x $STEPS steps, $(( ${#camera_ids[@]} )) cameras of ${WIDTH}x${HEIGHT}, $elapsed s, $(nproc) cores"
    if [ "$CLUSTER" -gt 0 ]; then
        echo "cluster: $CLUSTER replicas behind HAProxy, Redis store; replica $KILL killed (kill -9) at $(cat "$OUT/killed_at" 2>/dev/null || echo "no") s"
    fi
    echo
    echo "| frame posts | 200 | errors | retried | p50 ms | p95 ms | p99 ms | steps/s |"
    echo "|---|---|---|---|---|---|---|---|"
    echo "| $total | $ok | $errors | $retried | $(pct 50) | $(pct 95) | $(pct 99) | $(awk -v n="$ok" -v s="$elapsed" 'BEGIN {printf "%.1f", n / (s > 0 ? s : 1)}') |"
    echo
    local n=${#servers[@]} i header="| seconds |" rule="|---|"
    for ((i = 1; i <= n; i++)); do header+=" RSS MiB ($i) |"; rule+="---|"; done
    echo "$header"
    echo "$rule"
    # At most about ten rows: every k-th sample, and the last.
    awk -v rows=10 '{line[NR] = $0} END {k = int((NR + rows - 1) / rows); if (k < 1) k = 1;
        for (i = 1; i <= NR; i++) if ((i - 1) % k == 0 || i == NR) {
            n = split(line[i], f, " "); row = "| " f[1] " |";
            for (j = 2; j <= n; j++) row = row sprintf(" %.0f |", f[j] / 1024); print row }}' \
        "$OUT/rss.txt"
}
report | tee "$OUT/report.md"
