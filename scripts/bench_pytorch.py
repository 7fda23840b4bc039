"""PyTorch eager-mode reference for the mcmot `bev` model: the latency our `mcmot bench` is held
to ("ours <= 1.05 x PyTorch eager, same model, same inputs, same threads").

The model is rebuilt from PyTorch's own modules (nn.Conv2d, nn.BatchNorm2d, nn.MultiheadAttention,
F.grid_sample, torch.topk, ...) with the Rust var-store names as module names, so our checkpoint
loads as a plain state_dict. Any `bev` config with a `light` backbone (`c3` output) works; the
dimensions come from the config JSON stored in the checkpoint.

`make bench` runs `mcmot bench`, which exports DIR and calls

    .venv/bin/python scripts/bench_pytorch.py --dir DIR --threads N --warmup W --steps 1 \
        --channels-last --interleaved

then writes step counts to its stdin, one per line, and reads back a JSON list of step times
for each, alternating these blocks with its own (so drifts of the machine hit both alike).

DIR holds `model.safetensors` (every parameter and buffer, config JSON under metadata key
`mcmot_config`; loaded strictly) and `inputs.safetensors`: `images` [V, 3, H, W] RGB in [0, 1],
the cached sampling grid `lift_grid` [V, Z*rows, columns, 2] and `lift_mask` [V, 1, Z*rows,
columns], `area` [4], `cell_size` [1], `grid_rows_columns` [2], optional track queries
`track_embeddings` [T, d] / `track_cylinders` [T, 4], and our outputs `expected_heatmap`,
`expected_proposals`, `expected_logits`, `expected_cylinders` (final decoder layer). The script
checks its outputs against them (exit 1 beyond 1e-3 absolute), times W + S forwards from `images`
to the final layer under torch.inference_mode() (the sampling grid is per-session geometry, not
timed, as in Rust) and prints one JSON object on stdout (with `parity_failures`); everything
else goes to stderr.

Without the Rust side: `--self-test --config configs/model/small.toml --cameras 7` runs and times
a random model on random images and a random sampling grid.
"""
import argparse
import json
import math
import os
import sys
import time
import tomllib

import torch
import torch.nn.functional as F
from safetensors import safe_open
from safetensors.torch import load_file
from torch import nn
from torch.utils.flop_counter import FlopCounterMode

CONFIG_KEY = "mcmot_config"  # src/model/checkpoint.rs
IMAGENET_MEAN = [0.485, 0.456, 0.406]
IMAGENET_STD = [0.229, 0.224, 0.225]
LIGHT_LAYERS = [(32, 2), (32, 1), (64, 2), (64, 1), (128, 2), (128, 1), (128, 2)]  # (channels, stride)
LIGHT_STRIDE8_LAYER = 5
EDGE = 1e-4  # normalized proposals stay this far inside (0, 1)
TOLERANCE = 1e-3
OUTPUTS = ["heatmap", "proposals", "logits", "cylinders"]
TWO_PI = 2 * math.pi
WILDTRACK_AREA = [-3.0, 9.0, -9.0, 27.0]


def log(*args):
    print(*args, file=sys.stderr)


def fail(message):
    log(f"bench_pytorch: {message}")
    sys.exit(1)


# ---------------------------------------------------------------- the model, with the Rust names
class ConvBnRelu(nn.Module):
    def __init__(self, c_in, c_out, stride=1, dilation=1):
        super().__init__()
        self.conv = nn.Conv2d(c_in, c_out, 3, stride, padding=dilation, dilation=dilation, bias=False)
        self.bn = nn.BatchNorm2d(c_out)  # eps 1e-5, as norm.rs

    def forward(self, x):
        return F.relu(self.bn(self.conv(x)))


class LightBackbone(nn.Module):
    """`backbone.0`: the light CNN (`body`) and the `c3` neck."""

    def __init__(self, neck_channels):
        super().__init__()
        self.body = nn.Module()
        c_in, layers = 3, []
        for c_out, stride in LIGHT_LAYERS:
            layers.append(ConvBnRelu(c_in, c_out, stride))
            c_in = c_out
        self.body.layers = nn.ModuleList(layers)
        self.neck = nn.Module()
        self.neck.stride8 = nn.Conv2d(128, neck_channels, 1)
        self.neck.stride16 = nn.Conv2d(128, neck_channels, 1)
        self.register_buffer("mean", torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("std", torch.tensor(IMAGENET_STD).view(1, 3, 1, 1), persistent=False)

    def forward(self, images):
        x = (images - self.mean) / self.std
        for i, layer in enumerate(self.body.layers):
            x = layer(x)
            if i == LIGHT_STRIDE8_LAYER:
                stride8 = x
        s8 = self.neck.stride8(stride8)
        up = F.interpolate(self.neck.stride16(x), size=s8.shape[2:], mode="bilinear", align_corners=False)
        return s8 + up


class Mlp(nn.Module):
    def __init__(self, dims):
        super().__init__()
        self.layers = nn.ModuleList(nn.Linear(a, b) for a, b in zip(dims[:-1], dims[1:]))

    def forward(self, x):
        for i, layer in enumerate(self.layers):
            x = layer(x)
            if i < len(self.layers) - 1:
                x = F.relu(x)
        return x


class DenseHead(nn.Module):
    def __init__(self, d):
        super().__init__()
        self.shared = nn.Conv2d(d, d, 3, padding=1)
        self.heatmap = nn.Conv2d(d, 1, 1)
        self.offset = nn.Conv2d(d, 2, 1)
        self.height = nn.Conv2d(d, 1, 1)
        self.radius = nn.Conv2d(d, 1, 1)

    def forward(self, memory):
        x = F.relu(self.shared(memory))
        return self.heatmap(x)[0, 0], self.offset(x)[0], self.height(x)[0, 0], self.radius(x)[0, 0]


class Bev(nn.Module):
    """`bev`: the lifted heights mixed to d, dilated conv-BN-ReLU layers, the dense head."""

    def __init__(self, lifted, d, dilations):
        super().__init__()
        self.input_proj = nn.Conv2d(lifted, d, 1)
        self.encoder = nn.Module()
        self.encoder.layers = nn.ModuleList(ConvBnRelu(d, d, 1, dilation) for dilation in dilations)
        self.head = DenseHead(d)

    def encode(self, lifted):
        x = F.relu(self.input_proj(lifted))
        for layer in self.encoder.layers:
            x = layer(x)
        return x


class BevDecoderLayer(nn.Module):
    def __init__(self, d, heads, ffn):
        super().__init__()
        self.sample_proj = nn.Linear(d, d)
        # Same parameters and arithmetic as attention.rs (q scaled by head_dim^-0.5 after the
        # in-projection); eval mode, so attention dropout is off.
        self.self_attn = nn.MultiheadAttention(d, heads)
        self.linear1 = nn.Linear(d, ffn)
        self.linear2 = nn.Linear(ffn, d)
        self.norm1 = nn.LayerNorm(d)  # eps 1e-5, tch's default
        self.norm2 = nn.LayerNorm(d)
        self.norm3 = nn.LayerNorm(d)

    def forward(self, tgt, sampled, query_pos):  # [Q, d] each
        tgt = self.norm1(tgt + self.sample_proj(sampled))
        q = (tgt + query_pos)[:, None]  # [Q, 1, d]: sequence first, one batch
        attended = self.self_attn(q, q, tgt[:, None], need_weights=False)[0][:, 0]
        tgt = self.norm2(tgt + attended)
        return self.norm3(tgt + self.linear2(F.relu(self.linear1(tgt))))


def sine_encode(values, features):
    """DETR's interleaved sin/cos features of already-scaled values: [...] -> [..., features]."""
    # dim_t in float64 then float32, as position.rs builds it.
    dim_t = torch.tensor([10000.0 ** (2 * (i // 2) / features) for i in range(features)], dtype=torch.float32)
    scaled = values[..., None] / dim_t
    return torch.stack((scaled[..., 0::2].sin(), scaled[..., 1::2].cos()), dim=-1).flatten(-2)


def sine_points(points, d):
    scaled = points * TWO_PI
    return torch.cat([sine_encode(scaled[:, 0], d // 2), sine_encode(scaled[:, 1], d // 2)], -1)


def inverse_sigmoid(x, eps=1e-5):
    x = x.clamp(0, 1)
    return torch.log(x.clamp(min=eps) / (1 - x).clamp(min=eps))


class BevGrid:
    """The ground grid (bev.rs): `grid_sample` coordinates of normalized area points."""

    def __init__(self, area, cell, rows, columns):
        self.area, self.cell, self.rows, self.columns = area, cell, rows, columns
        self.width, self.height = area[1] - area[0], area[3] - area[2]
        # The grid may extend past the area by less than a cell, so x_n is not the grid fraction.
        self.scale_x = 2 * self.width / (cell * columns)
        self.scale_y = 2 * self.height / (cell * rows)

    def sample_coordinates(self, points):
        return torch.stack([points[:, 0] * self.scale_x - 1.0, points[:, 1] * self.scale_y - 1.0], -1)


def lift(features, grid, mask, heights):
    """[V, C, h, w] -> [1, Z*C, rows, columns]: per height, the mean over the cameras that see it."""
    c = features.shape[1]
    rows, columns = grid.shape[1] // heights, grid.shape[2]
    sampled = F.grid_sample(features, grid, mode="bilinear", padding_mode="zeros", align_corners=False)
    lifted = (sampled * mask).sum(0) / mask.sum(0).clamp(min=1.0)
    return lifted.view(c, heights, rows, columns).transpose(0, 1).reshape(1, heights * c, rows, columns)


def sample_memory(memory, bev, points):
    """Bilinear samples of memory [1, d, rows, columns] at normalized points [Q, 2] -> [Q, d]."""
    grid = bev.sample_coordinates(points).view(1, 1, -1, 2)
    return F.grid_sample(memory, grid, mode="bilinear", padding_mode="zeros", align_corners=False)[0, :, 0].T


def top_k_proposals(heatmap, offset, height, radius, bev, k):
    """The K strongest 3x3 local maxima (CenterNet's max-pool NMS) as normalized cylinders [K, 4]."""
    heat = heatmap.sigmoid()
    peaks = F.max_pool2d(heat[None], 3, 1, 1)[0]
    kept = heat * (heat == peaks).to(heat.dtype)
    _, indices = kept.flatten().topk(k, 0, largest=True, sorted=True)
    row = torch.div(indices, bev.columns, rounding_mode="floor")
    column = indices.remainder(bev.columns)

    def gather(m):
        return m.flatten(-2).index_select(-1, indices)

    off = gather(offset)
    x = (column.float() + 0.5 + off[0]) * bev.cell
    y = (row.float() + 0.5 + off[1]) * bev.cell
    x_n = (x / bev.width).clamp(EDGE, 1 - EDGE)
    y_n = (y / bev.height).clamp(EDGE, 1 - EDGE)
    h_n = gather(height).sigmoid().clamp(EDGE, 1 - EDGE)
    r_n = gather(radius).sigmoid().clamp(EDGE, 1 - EDGE)
    return torch.stack([x_n, y_n, h_n, r_n], 1)


class BevMcmot(nn.Module):
    """`Mcmot::forward` of a `bev` model (mcmot.rs `forward_bev`)."""

    def __init__(self, config):
        super().__init__()
        backbone, bev = config["backbone"], config["bev"]
        if config["architecture"] != "bev" or backbone["kind"] != "light" or backbone["output"] != "c3":
            fail(
                "the reference covers `bev` models with a `light` backbone and `c3` output; got "
                f"{config['architecture']} / {backbone['kind']} / {backbone['output']}"
            )
        d, neck = config["d_model"], backbone.get("neck_channels", 64)
        self.d, self.k, self.heights = d, config["queries"]["count"], len(bev["heights"])
        self.backbone = nn.ModuleList([LightBackbone(neck)])
        self.bev = Bev(self.heights * neck, d, bev["encoder_dilations"])
        self.transformer = nn.Module()
        self.transformer.decoder = nn.Module()
        self.transformer.decoder.layers = nn.ModuleList(
            BevDecoderLayer(d, config["heads"], config["ffn_dim"]) for _ in range(config["decoder_layers"])
        )
        self.query_pos_head = Mlp([d, d, d])
        self.class_embed = nn.Linear(d, 2)
        self.bbox_embed = Mlp([d, d, d, 4])

    def forward(self, images, lift_grid, lift_mask, bev, track_embeddings, track_cylinders):
        features = self.backbone[0](images)
        memory = self.bev.encode(lift(features, lift_grid, lift_mask, self.heights))
        heatmap, offset, height, radius = self.bev.head(memory)
        proposals = top_k_proposals(heatmap, offset, height, radius, bev, self.k)
        tgt = torch.cat([track_embeddings, sample_memory(memory, bev, proposals[:, :2])])
        reference = torch.cat([inverse_sigmoid(track_cylinders), inverse_sigmoid(proposals)])
        for layer in self.transformer.decoder.layers:
            points = reference[:, :2].sigmoid()
            sampled = sample_memory(memory, bev, points)
            tgt = layer(tgt, sampled, self.query_pos_head(sine_points(points, self.d)))
            # Every layer's heads run, as in Rust (aux outputs), and refine the reference.
            logits = self.class_embed(tgt)
            reference = self.bbox_embed(tgt) + reference
            cylinders = reference.sigmoid()
        return {"heatmap": heatmap, "proposals": proposals, "logits": logits, "cylinders": cylinders}


# ---------------------------------------------------------------- loading and inputs
ASSOCIATION_HEADS = ("bev.motion.", "bev.embedding.", "appearance.")


def load_model(path):
    with safe_open(path, "pt") as f:
        metadata = f.metadata() or {}
        tensors = {name: f.get_tensor(name) for name in f.keys()}
    if CONFIG_KEY not in metadata:
        fail(f"{path} has no `{CONFIG_KEY}` metadata: not an mcmot checkpoint")
    config = json.loads(metadata[CONFIG_KEY])
    # The association heads (motion, re-identification) are not part of the timed step: the
    # served config reads neither, and Mcmot::forward runs them only when asked. The appearance
    # head runs after the step, on the tracker's crops (the service's `track` time).
    tensors = {k: v for k, v in tensors.items() if not k.startswith(ASSOCIATION_HEADS)}
    model = BevMcmot(config).eval()
    # num_batches_tracked is PyTorch's training counter; the Rust batch norm has none.
    expected = {k: v for k, v in model.state_dict().items() if not k.endswith("num_batches_tracked")}
    missing = sorted(set(expected) - set(tensors))
    unexpected = sorted(set(tensors) - set(expected))
    mismatched = [
        f"{k}: file {list(tensors[k].shape)}, model {list(v.shape)}"
        for k, v in expected.items()
        if k in tensors and tensors[k].shape != v.shape
    ]
    if missing or unexpected or mismatched:
        fail(
            f"{path} does not match the reference model: missing {missing}, unexpected {unexpected}, "
            f"mismatched {mismatched}"
        )
    model.load_state_dict({k: v.float() for k, v in tensors.items()}, strict=False)
    return model, config


def read_inputs(path, model, config):
    inputs = load_file(path)
    required = ["images", "lift_grid", "lift_mask", "area", "cell_size", "grid_rows_columns"]
    absent = [k for k in required + [f"expected_{o}" for o in OUTPUTS] if k not in inputs]
    if absent:
        fail(f"{path} lacks {absent}")
    rows, columns = (int(v) for v in inputs["grid_rows_columns"].tolist())
    bev = BevGrid(inputs["area"].tolist(), inputs["cell_size"].item(), rows, columns)
    w, h = config["image_size"]
    v = inputs["images"].shape[0]
    shapes = {
        "images": [v, 3, h, w],
        "lift_grid": [v, model.heights * rows, columns, 2],
        "lift_mask": [v, 1, model.heights * rows, columns],
    }
    for name, shape in shapes.items():
        if list(inputs[name].shape) != shape:
            fail(f"{path}: `{name}` has shape {list(inputs[name].shape)}, expected {shape}")
    tracks = (
        inputs.get("track_embeddings", torch.zeros(0, model.d)).float(),
        inputs.get("track_cylinders", torch.zeros(0, 4)).float(),
    )
    args = (inputs["images"].float(), inputs["lift_grid"].float(), inputs["lift_mask"].float(), bev, *tracks)
    return args, {o: inputs[f"expected_{o}"].float() for o in OUTPUTS}


def self_test_inputs(config, cameras, area, seed):
    """A random model (batch-norm statistics too) with random images and a random sampling grid
    in which each camera sees about 40% of the points."""
    torch.manual_seed(seed)
    model = BevMcmot(config).eval()
    with torch.no_grad():
        for m in model.modules():
            if isinstance(m, nn.BatchNorm2d):
                m.running_mean.normal_(0, 0.1)
                m.running_var.uniform_(0.5, 1.5)
                m.weight.uniform_(0.5, 1.5)
                m.bias.normal_(0, 0.1)
    cell = config["bev"]["cell_size"]
    # BevGrid::new: the tolerance keeps an exact multiple from gaining a cell.
    columns = max(1, math.ceil((area[1] - area[0]) / cell - 1e-9))
    rows = max(1, math.ceil((area[3] - area[2]) / cell - 1e-9))
    if model.k > rows * columns:
        fail(f"queries.count {model.k} exceeds the {rows * columns} cells of the BEV grid")
    w, h = config["image_size"]
    z = model.heights
    mask = (torch.rand(cameras, 1, z * rows, columns) < 0.4).float()
    grid = (torch.rand(cameras, z * rows, columns, 2) * 2 - 1) * mask.permute(0, 2, 3, 1)
    bev = BevGrid(area, cell, rows, columns)
    args = (torch.rand(cameras, 3, h, w), grid, mask, bev, torch.zeros(0, model.d), torch.zeros(0, 4))
    return model, args


# ---------------------------------------------------------------- parity, FLOPs, timing
def compare(outputs, expected):
    diffs = {}
    for name in OUTPUTS:
        got, want = outputs[name], expected[name]
        if got.shape != want.shape:
            fail(f"`{name}` has shape {list(got.shape)}, ours {list(want.shape)}")
        diff = (got - want).abs().max().item() if got.numel() else 0.0
        if not math.isfinite(diff):
            fail(f"`{name}` differs by {diff} (non-finite outputs)")
        diffs[name] = diff
    return diffs


def parity_failures(diffs):
    failures = [n for n in ("heatmap", "proposals") if diffs[n] > TOLERANCE]
    # Different proposals make different queries: the decoder outputs are then not comparable.
    if "proposals" not in failures:
        failures += [n for n in ("logits", "cylinders") if diffs[n] > TOLERANCE]
    return failures


def count_flops(forward):
    # FlopCounterMode counts matmul / conv / attention FLOPs only (2 per multiply-add);
    # grid_sample, pooling, norms and pointwise ops are not counted.
    with torch.inference_mode(), FlopCounterMode(display=False) as counter:
        forward()
    return counter.get_total_flops()


def synchronize():
    """Waits for queued CUDA kernels, so a step's time is its whole time."""
    if torch.cuda.is_available() and torch.cuda.is_initialized():
        torch.cuda.synchronize()


def time_steps(forward, warmup, steps):
    with torch.inference_mode():
        for _ in range(warmup):
            forward()
        times = []
        for _ in range(steps):
            synchronize()
            start = time.perf_counter()
            forward()
            synchronize()
            times.append((time.perf_counter() - start) * 1e3)
    return times


def nearest_rank(times, p):
    """The same percentile as `mcmot bench` (src/bench/timing.rs), so medians compare."""
    ordered = sorted(times)
    return ordered[min(max(math.ceil(p * len(ordered)), 1), len(ordered)) - 1]


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--dir", help="the directory `mcmot bench` exported")
    parser.add_argument("--threads", type=int, help="intra-op threads (default: torch's)")
    parser.add_argument("--warmup", type=int, default=3)
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument(
        "--channels-last",
        action="store_true",
        help="weights and images in torch.channels_last, the layout mcmot serves with",
    )
    parser.add_argument(
        "--interleaved",
        action="store_true",
        help="after the parity line, read step counts from stdin and answer each with a JSON list "
        "of step times (ms), so the caller can alternate its own timing blocks with ours",
    )
    parser.add_argument(
        "--bf16",
        action="store_true",
        help="run under torch.autocast(bfloat16), PyTorch's own mixed precision; parity is then "
        "reported but not enforced",
    )
    parser.add_argument("--device", default="cpu", help="torch device: cpu, cuda or cuda:N")
    parser.add_argument("--self-test", action="store_true", help="a random model, no DIR needed")
    parser.add_argument("--config", help="model config TOML for --self-test")
    parser.add_argument("--cameras", type=int, default=7, help="cameras for --self-test")
    parser.add_argument("--area", type=float, nargs=4, default=WILDTRACK_AREA, help="xmin xmax ymin ymax (m)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    if args.steps < 1:
        parser.error("--steps must be at least 1")
    if args.self_test:
        if not args.config:
            parser.error("--self-test needs --config")
        with open(args.config, "rb") as f:
            config = tomllib.load(f)
        model, inputs = self_test_inputs(config, args.cameras, args.area, args.seed)
        expected = None
    else:
        if not args.dir:
            parser.error("--dir is required (or --self-test)")
        model, config = load_model(os.path.join(args.dir, "model.safetensors"))
        inputs, expected = read_inputs(os.path.join(args.dir, "inputs.safetensors"), model, config)

    if args.threads:
        torch.set_num_threads(args.threads)

    device = torch.device(args.device)
    model = model.to(device)
    inputs = tuple(x.to(device) if isinstance(x, torch.Tensor) else x for x in inputs)
    if expected is not None:
        expected = {k: v.to(device) for k, v in expected.items()}
    if args.channels_last:
        model = model.to(memory_format=torch.channels_last)
        inputs = (inputs[0].contiguous(memory_format=torch.channels_last), *inputs[1:])

    def forward():
        if args.bf16:
            with torch.autocast(inputs[0].device.type, dtype=torch.bfloat16):
                outputs = model(*inputs)
            return {k: v.float() for k, v in outputs.items()}
        return model(*inputs)

    diffs, failures = {}, []
    if expected is not None:
        with torch.inference_mode():
            diffs = compare(forward(), expected)
        failures = [] if args.bf16 else parity_failures(diffs)
        log("max |PyTorch - ours|:", ", ".join(f"{k} {v:.2e}" for k, v in diffs.items()))
    flops = count_flops(forward)
    times = time_steps(forward, args.warmup, args.steps)
    median, p90 = nearest_rank(times, 0.5), nearest_rank(times, 0.9)
    v, _, h, w = inputs[0].shape
    log(
        f"{config['name']}: {v} cameras at {w}x{h}, {torch.get_num_threads()} threads: median "
        f"{median:.1f} ms, min {min(times):.1f} ms, {flops / 1e9:.2f} GFLOP/forward"
    )
    print(
        json.dumps(
            {
                "pytorch_step_ms": median,
                "pytorch_step_ms_p90": p90,
                "pytorch_step_ms_min": min(times),
                "threads": torch.get_num_threads(),
                "steps": args.steps,
                "forward_flops": flops,
                "max_abs_diff": diffs,
                "parity_failures": failures,
                "torch_version": torch.__version__,
                "precision": "bf16" if args.bf16 else "fp32",
            }
        )
    )
    if failures:
        fail(
            f"PyTorch and ours disagree beyond {TOLERANCE} on {failures} "
            "(proposals can differ from ties among equal heatmap peaks)"
        )
    if args.interleaved:
        sys.stdout.flush()
        for line in sys.stdin:
            print(json.dumps(time_steps(forward, 0, int(line))), flush=True)


if __name__ == "__main__":
    main()
