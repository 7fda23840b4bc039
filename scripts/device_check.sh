#!/usr/bin/env bash
# The speed issue's checks on a CUDA machine (not run in CI: CI has no GPU). One command:
#
#   bash scripts/device_check.sh [OUT]        (default OUT: out/device-check)
#
# 1. `mcmot bench --device cuda` with the bundled model: ours and PyTorch eager in fp32 and
#    bf16 (autocast), the matmul peaks, HTTP end to end with the server on the GPU.
# 2. `thesis-r50` at 960x540 x 7 cameras (the bench's large model) on the GPU.
# 3. Parity: one held-out rendered sequence tracked on the CPU and on the GPU in fp32; the
#    BEV tracks must agree (same ids, positions within 1 cm), and both are scored.
# It prints one summary and leaves every file under OUT.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-out/device-check}
BIN=target/release/mcmot
PY=.venv/bin/python
mkdir -p "$OUT"
make setup build >/dev/null
"$PY" -c 'import torch, sys; sys.exit(0 if torch.cuda.is_available() else "no CUDA device: run this on a GPU machine")'

echo "== bench on cuda (fp32 and bf16; thesis-r50 960x540 x 7 cameras)"
"$BIN" bench --device cuda --model models/default.safetensors --out "$OUT/bench" --json \
    >"$OUT/bench.json" 2>"$OUT/bench.log"
"$BIN" bench --device cuda --model models/default.safetensors --out "$OUT/bench-table" --no-large \
    >"$OUT/bench.txt" 2>>"$OUT/bench.log"
cat "$OUT/bench.txt"

echo "== parity: the same sequence tracked on cpu and on cuda (fp32)"
rm -rf "$OUT/seq"
"$BIN" synth --scene configs/scenes/wildtrack.toml --out "$OUT/seq" --frames 40 --seed 9002 2>/dev/null
for device in cpu cuda; do
    "$BIN" track --model models/default.safetensors --data "$OUT/seq" --split all \
        --tracker sort-heatmap --device "$device" --precision fp32 --out "$OUT/track-$device" >/dev/null
    "$BIN" eval --data "$OUT/seq" --pred "$OUT/track-$device" --split all --json >"$OUT/eval-$device.json"
done
"$PY" - "$OUT" <<'PY'
import csv, json, sys
out = sys.argv[1]
def rows(device):
    with open(f"{out}/track-{device}/tracks_bev.csv") as f:
        return list(csv.DictReader(f))
cpu, cuda = rows("cpu"), rows("cuda")
assert len(cpu) == len(cuda), f"{len(cpu)} track rows on cpu, {len(cuda)} on cuda"
worst = 0.0
for a, b in zip(cpu, cuda):
    assert a["frame"] == b["frame"] and a["id"] == b["id"], f"rows differ: {a} vs {b}"
    worst = max(worst, abs(float(a["x"]) - float(b["x"])), abs(float(a["y"]) - float(b["y"])))
assert worst < 0.01, f"positions differ by {worst:.4f} m"
for device in ("cpu", "cuda"):
    bev = json.load(open(f"{out}/eval-{device}.json"))["bev"]["1.0"]
    print(f"{device}: BEV 1 m IDF1 {100 * bev['idf1']:.1f}%, MOTA {100 * bev['mota']:.1f}%")
print(f"parity: {len(cpu)} rows, same ids, positions within {worst * 100:.3f} cm")
json.dump({"rows": len(cpu), "max_position_diff_m": worst}, open(f"{out}/parity.json", "w"))
PY
echo "== done: $OUT"
