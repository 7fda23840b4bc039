"""PyTorch reference for the mcmot model: builds the same layers from PyTorch's own
modules, exports random weights and recorded inputs/outputs to tests/fixtures/model/, which the
Rust tests `tests/model_parity.rs` and `tests/model_names.rs` compare against.

    .venv/bin/pip install -r scripts/requirements-fixtures.txt
    .venv/bin/python scripts/model_parity.py

The model mirrors configs/model/tiny-global.toml and tiny-bev.toml; the Rust tests load these
weights strictly, so any drift in names or shapes fails there.
"""
import json
import math
import os

import cv2
import numpy as np
import torch
import torch.nn.functional as F
from safetensors.torch import save_file
from torch import nn

OUT = os.path.join(os.path.dirname(__file__), "..", "tests", "fixtures", "model")
TWO_PI = 2 * math.pi


# ---------------------------------------------------------------- cameras (metres, OpenCV)
def look_at_camera(name, eye, target, width, height, focal, distortion):
    """A camera at `eye` looking at `target` with z up in the world, as rvec/tvec."""
    eye, target = np.asarray(eye, float), np.asarray(target, float)
    forward = target - eye
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    rotation = np.stack([right, down, forward])  # world → camera rows
    rvec, _ = cv2.Rodrigues(rotation)
    tvec = -rotation @ eye
    k = np.array([[focal, 0, width / 2], [0, focal, height / 2], [0, 0, 1.0]])
    return {
        "name": name,
        "K": k.tolist(),
        "distortion": list(distortion),
        "rvec": rvec.ravel().tolist(),
        "tvec": tvec.ravel().tolist(),
        "width": width,
        "height": height,
    }


def camera_arrays(camera):
    k = np.array(camera["K"])
    rvec = np.array(camera["rvec"])
    tvec = np.array(camera["tvec"])
    rotation, _ = cv2.Rodrigues(rvec)
    return k, np.array(camera["distortion"]), rvec, tvec, rotation


# ---------------------------------------------------------------- building blocks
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


class BasicBlock(nn.Module):
    def __init__(self, c_in, width, stride):
        super().__init__()
        self.conv1 = nn.Conv2d(c_in, width, 3, stride, 1, bias=False)
        self.bn1 = nn.BatchNorm2d(width)
        self.conv2 = nn.Conv2d(width, width, 3, 1, 1, bias=False)
        self.bn2 = nn.BatchNorm2d(width)
        self.downsample = None
        if stride != 1 or c_in != width:
            self.downsample = nn.Sequential(nn.Conv2d(c_in, width, 1, stride, bias=False), nn.BatchNorm2d(width))

    def forward(self, x):
        y = F.relu(self.bn1(self.conv1(x)))
        y = self.bn2(self.conv2(y))
        identity = x if self.downsample is None else self.downsample(x)
        return F.relu(y + identity)


class ResNet18Body(nn.Module):
    """torchvision's ResNet-18 up to layer4, with a configurable base width."""

    def __init__(self, base):
        super().__init__()
        self.conv1 = nn.Conv2d(3, base, 7, 2, 3, bias=False)
        self.bn1 = nn.BatchNorm2d(base)
        c_in = base
        for stage in range(4):
            width = base << stage
            blocks = [BasicBlock(c_in, width, 2 if stage > 0 else 1), BasicBlock(width, width, 1)]
            setattr(self, f"layer{stage + 1}", nn.Sequential(*blocks))
            c_in = width

    def forward(self, x):
        x = F.max_pool2d(F.relu(self.bn1(self.conv1(x))), 3, 2, 1)
        for stage in range(4):
            x = getattr(self, f"layer{stage + 1}")(x)
        return x


class BackboneBase(nn.Module):
    def __init__(self, base):
        super().__init__()
        self.body = ResNet18Body(base)


def normalize_images(images):
    mean = torch.tensor([0.485, 0.456, 0.406]).view(1, 3, 1, 1)
    std = torch.tensor([0.229, 0.224, 0.225]).view(1, 3, 1, 1)
    return (images - mean) / std


def sine_encode(values, features, temperature=10000.0):
    """DETR's sine features of scaled values: [...] → [..., features]."""
    dim_t = torch.arange(features, dtype=torch.float32)
    dim_t = temperature ** (2 * (dim_t // 2) / features)
    scaled = values[..., None] / dim_t
    return torch.stack((scaled[..., 0::2].sin(), scaled[..., 1::2].cos()), dim=-1).flatten(-2)


def detr_sine2d(h, w, d):
    """DETR's PositionEmbeddingSine(d/2, normalize=True) for an unpadded map, written as DETR."""
    not_mask = torch.ones(1, h, w)
    y_embed = not_mask.cumsum(1, dtype=torch.float32)
    x_embed = not_mask.cumsum(2, dtype=torch.float32)
    eps = 1e-6
    y_embed = y_embed / (y_embed[:, -1:, :] + eps) * TWO_PI
    x_embed = x_embed / (x_embed[:, :, -1:] + eps) * TWO_PI
    num_pos_feats = d // 2
    dim_t = torch.arange(num_pos_feats, dtype=torch.float32)
    dim_t = 10000 ** (2 * (dim_t // 2) / num_pos_feats)
    pos_x = x_embed[:, :, :, None] / dim_t
    pos_y = y_embed[:, :, :, None] / dim_t
    pos_x = torch.stack((pos_x[:, :, :, 0::2].sin(), pos_x[:, :, :, 1::2].cos()), dim=4).flatten(3)
    pos_y = torch.stack((pos_y[:, :, :, 0::2].sin(), pos_y[:, :, :, 1::2].cos()), dim=4).flatten(3)
    return torch.cat((pos_y, pos_x), dim=3).permute(0, 3, 1, 2)[0]  # [d, h, w]


def inverse_sigmoid(x, eps=1e-5):
    x = x.clamp(0, 1)
    return torch.log(x.clamp(min=eps) / (1 - x).clamp(min=eps))


# ---------------------------------------------------------------- DETR's transformer layers
class TransformerEncoderLayer(nn.Module):
    def __init__(self, d, heads, ffn, dropout):
        super().__init__()
        self.self_attn = nn.MultiheadAttention(d, heads, dropout=dropout)
        self.linear1 = nn.Linear(d, ffn)
        self.dropout = nn.Dropout(dropout)
        self.linear2 = nn.Linear(ffn, d)
        self.norm1 = nn.LayerNorm(d)
        self.norm2 = nn.LayerNorm(d)

    def forward(self, src, pos):  # [S, B, d]
        q = k = src + pos
        src = self.norm1(src + self.self_attn(q, k, value=src)[0])
        return self.norm2(src + self.linear2(F.relu(self.linear1(src))))


class TransformerDecoderLayer(nn.Module):
    def __init__(self, d, heads, ffn, dropout):
        super().__init__()
        self.self_attn = nn.MultiheadAttention(d, heads, dropout=dropout)
        self.multihead_attn = nn.MultiheadAttention(d, heads, dropout=dropout)
        self.linear1 = nn.Linear(d, ffn)
        self.linear2 = nn.Linear(ffn, d)
        self.norm1 = nn.LayerNorm(d)
        self.norm2 = nn.LayerNorm(d)
        self.norm3 = nn.LayerNorm(d)

    def forward(self, tgt, memory, pos, query_pos):
        q = k = tgt + query_pos
        tgt = self.norm1(tgt + self.self_attn(q, k, value=tgt)[0])
        tgt = self.norm2(tgt + self.multihead_attn(tgt + query_pos, memory + pos, value=memory)[0])
        return self.norm3(tgt + self.linear2(F.relu(self.linear1(tgt))))


class Encoder(nn.Module):
    def __init__(self, layers, *args):
        super().__init__()
        self.layers = nn.ModuleList(TransformerEncoderLayer(*args) for _ in range(layers))

    def forward(self, src, pos):
        for layer in self.layers:
            src = layer(src, pos)
        return src


class Decoder(nn.Module):
    def __init__(self, layers, d, *args):
        super().__init__()
        self.layers = nn.ModuleList(TransformerDecoderLayer(d, *args) for _ in range(layers))
        self.norm = nn.LayerNorm(d)

    def forward(self, tgt, memory, pos, query_pos):
        intermediate = []
        for layer in self.layers:
            tgt = layer(tgt, memory, pos, query_pos)
            intermediate.append(self.norm(tgt))
        return torch.stack(intermediate)


class Transformer(nn.Module):
    def __init__(self, d, heads, enc, dec, ffn, dropout):
        super().__init__()
        self.encoder = Encoder(enc, d, heads, ffn, dropout)
        self.decoder = Decoder(dec, d, heads, ffn, dropout)


class GroundEmbed(nn.Module):
    FEATURES = 32

    def __init__(self, heights, d):
        super().__init__()
        self.heights = heights
        self.mlp = Mlp([len(heights) * 2 * self.FEATURES, d, d])
        self.no_ground = nn.Parameter(torch.randn(d))

    def rays(self, cameras, area, fh, fw, stride):
        """Hits of each token's ray with each height, from numpy (zero-distortion cameras)."""
        hits, valid = [], []
        for camera in cameras:
            k, _, _, tvec, rotation = camera_arrays(camera)
            centre = -rotation.T @ tvec
            for i in range(fh):
                for j in range(fw):
                    direction = rotation.T @ (np.linalg.inv(k) @ np.array([stride * j, stride * i, 1.0]))
                    direction /= np.linalg.norm(direction)
                    points, ok = [], True
                    for z in self.heights:
                        s = (z - centre[2]) / direction[2] if abs(direction[2]) > 1e-12 else -1
                        if s <= 0:
                            ok = False
                            points.append((0.0, 0.0))
                            continue
                        p = centre + s * direction
                        x = (p[0] - area[0]) / (area[1] - area[0])
                        y = (p[1] - area[2]) / (area[3] - area[2])
                        ok &= -0.5 <= x <= 1.5 and -0.5 <= y <= 1.5
                        points.append((x, y))
                    if not ok:
                        points = [(0.0, 0.0)] * len(self.heights)
                    hits.append([c for p in points for c in p])
                    valid.append(ok)
        v = len(cameras)
        hits = torch.tensor(np.array(hits, dtype=np.float32)).view(v, fh * fw, -1)
        features = sine_encode(hits * TWO_PI, self.FEATURES).flatten(2)
        return features, torch.tensor(valid).view(v, fh * fw, 1)

    def forward(self, features, valid):
        return torch.where(valid, self.mlp(features), self.no_ground)

    def vertical_lines(self, points):
        repeated = points.repeat(1, len(self.heights))
        return self.mlp(sine_encode(repeated * TWO_PI, self.FEATURES).flatten(1))


class TinyGlobal(nn.Module):
    """configs/model/tiny-global.toml in PyTorch modules, with the Rust model's names."""

    def __init__(self):
        super().__init__()
        self.d, self.queries, self.heights = 32, 6, [0.0, 0.9, 1.8]
        self.backbone = nn.ModuleList([BackboneBase(8)])
        self.input_proj = nn.Conv2d(64, self.d, 1)
        self.transformer = Transformer(self.d, 4, 2, 2, 64, 0.1)
        self.camera_embed = nn.Embedding(4, self.d)
        self.ground_embed = GroundEmbed(self.heights, self.d)
        self.query_embed = nn.Embedding(self.queries, self.d)
        self.class_embed = nn.Linear(self.d, 2)
        self.bbox_embed = Mlp([self.d, self.d, self.d, 4])


def randomize_batch_norm(model):
    generator = torch.Generator().manual_seed(7)
    for module in model.modules():
        if isinstance(module, nn.BatchNorm2d):
            c = module.num_features
            module.running_mean.copy_(torch.randn(c, generator=generator) * 0.1)
            module.running_var.copy_(torch.rand(c, generator=generator) + 0.5)
            module.weight.data.copy_(torch.rand(c, generator=generator) + 0.5)
            module.bias.data.copy_(torch.randn(c, generator=generator) * 0.1)


def state_dict_without_counters(model):
    return {k: v.contiguous() for k, v in model.state_dict().items() if not k.endswith("num_batches_tracked")}


def global_fixture():
    torch.manual_seed(0)
    model = TinyGlobal().eval()
    with torch.no_grad():
        randomize_batch_norm(model)
    area = [-2.0, 6.0, -3.0, 5.0]
    cameras = [
        look_at_camera("C1", [-4.0, -5.0, 3.0], [2.0, 1.0, 0.0], 192, 128, 120.0, [0.0] * 5),
        look_at_camera("C2", [8.0, 7.0, 2.5], [2.0, 1.0, 0.5], 192, 128, 110.0, [0.0] * 5),
    ]
    # The model runs at 96 × 64: scale the intrinsics as Camera::scaled_to does.
    scaled = []
    for c in cameras:
        k = np.array(c["K"])
        k[0] *= 96 / c["width"]
        k[1] *= 64 / c["height"]
        scaled.append({**c, "K": k.tolist(), "width": 96, "height": 64})
    stride, fh, fw = 32, 2, 3
    images = torch.rand(2, 3, 64, 96)
    track_embeddings = torch.randn(2, model.d)
    track_cylinders = torch.tensor([[0.3, 0.6, 0.5, 0.4], [0.7, 0.2, 0.8, 0.3]])
    slots = torch.tensor([0, 1])
    with torch.no_grad():
        features = model.backbone[0].body(normalize_images(images))
        x = model.input_proj(features)  # [V, d, h, w]
        v = x.shape[0]
        src = x.flatten(2).transpose(1, 2)  # [V, hw, d], per camera
        ground_features, ground_valid = model.ground_embed.rays(scaled, area, fh, fw, stride)
        pos = detr_sine2d(fh, fw, model.d).flatten(1).T[None]
        pos = pos + model.camera_embed(slots)[:, None, :]
        pos = pos + model.ground_embed(ground_features, ground_valid)
        src = src.reshape(1, v * fh * fw, model.d)
        pos = pos.reshape(1, v * fh * fw, model.d)
        memory = model.transformer.encoder(src.transpose(0, 1), pos.transpose(0, 1))  # [S, 1, d]
        track_pos = model.ground_embed.vertical_lines(track_cylinders[:, :2])
        tgt = torch.cat([track_embeddings, torch.zeros(model.queries, model.d)])[:, None]
        query_pos = torch.cat([track_pos, model.query_embed.weight])[:, None]
        reference = torch.cat([inverse_sigmoid(track_cylinders), torch.zeros(model.queries, 4)])
        hs = model.transformer.decoder(tgt, memory, pos.transpose(0, 1), query_pos)[:, :, 0]  # [L, Q, d]
        logits = model.class_embed(hs)
        cylinders = (model.bbox_embed(hs) + reference).sigmoid()
    save_file(state_dict_without_counters(model), os.path.join(OUT, "global_weights.safetensors"))
    save_file(
        {
            "images": images,
            "track_embeddings": track_embeddings,
            "track_cylinders": track_cylinders,
            "src": src.contiguous(),
            "pos": pos.contiguous(),
            "memory": memory.transpose(0, 1).contiguous(),
            "tgt": tgt.transpose(0, 1).contiguous(),
            "query_pos": query_pos.transpose(0, 1).contiguous(),
            "hs": hs.contiguous(),
            "logits": logits.contiguous(),
            "cylinders": cylinders.contiguous(),
        },
        os.path.join(OUT, "global_io.safetensors"),
    )
    with open(os.path.join(OUT, "global_scene.json"), "w") as f:
        json.dump({"area": area, "cameras": cameras}, f, indent=1)


# ---------------------------------------------------------------- BEV lifting and decoder layer
def bev_lift(features, cameras, area, cell, heights, stride):
    """Projects every cell centre at every height with cv2.projectPoints, samples with
    grid_sample, and pools over the cameras where the point is in front and in the image: the
    mean (`view_pooling = "mean"`), and the mean, max and camera count (`"mean-max"`)."""
    v, c, fh, fw = features.shape
    columns = math.ceil((area[1] - area[0]) / cell - 1e-9)
    rows = math.ceil((area[3] - area[2]) / cell - 1e-9)
    xs = area[0] + (np.arange(columns) + 0.5) * cell
    ys = area[2] + (np.arange(rows) + 0.5) * cell
    grids, masks = [], []
    for camera in cameras:
        k, dist, rvec, tvec, rotation = camera_arrays(camera)
        grid_z, mask_z = [], []
        for z in heights:
            gx, gy = np.meshgrid(xs, ys)
            points = np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, z)], 1)
            pixels, _ = cv2.projectPoints(points, rvec, tvec, k, dist)
            pixels = pixels.reshape(-1, 2)
            depth = (points @ rotation.T + tvec)[:, 2]
            u = (2 * pixels[:, 0] / stride + 1) / fw - 1
            w = (2 * pixels[:, 1] / stride + 1) / fh - 1
            ok = (depth > 1e-6) & (np.abs(u) <= 1) & (np.abs(w) <= 1)
            g = np.where(ok[:, None], np.stack([u, w], 1), 0.0)
            grid_z.append(g.reshape(rows, columns, 2))
            mask_z.append(ok.reshape(rows, columns))
        grids.append(np.concatenate(grid_z, 0))
        masks.append(np.concatenate(mask_z, 0))
    grid = torch.tensor(np.stack(grids), dtype=torch.float32)  # [V, Z·rows, columns, 2]
    mask = torch.tensor(np.stack(masks), dtype=torch.float32)[:, None]
    sampled = F.grid_sample(features, grid, mode="bilinear", padding_mode="zeros", align_corners=False)
    count = mask.sum(0)  # [1, Z·rows, columns]
    mean = (sampled * mask).sum(0) / count.clamp(min=1)  # [C, Z·rows, columns]
    best = sampled.masked_fill(mask == 0, float("-inf")).amax(0)
    best = torch.where(count > 0, best, torch.zeros_like(best))
    z = len(heights)

    def by_height(pooled):
        p = pooled.shape[0]
        return pooled.view(p, z, rows, columns).transpose(0, 1).reshape(1, z * p, rows, columns)

    return by_height(mean), by_height(torch.cat([mean, best, count], 0)), mask


class BevDecoderLayer(nn.Module):
    def __init__(self, d, heads, ffn, dropout):
        super().__init__()
        self.sample_proj = nn.Linear(d, d)
        self.self_attn = nn.MultiheadAttention(d, heads, dropout=dropout)
        self.linear1 = nn.Linear(d, ffn)
        self.linear2 = nn.Linear(ffn, d)
        self.norm1 = nn.LayerNorm(d)
        self.norm2 = nn.LayerNorm(d)
        self.norm3 = nn.LayerNorm(d)

    def forward(self, tgt, memory, points, query_pos, grid_scale):
        grid = (points * grid_scale - 1).view(1, 1, -1, 2)
        sampled = F.grid_sample(memory, grid, mode="bilinear", padding_mode="zeros", align_corners=False)
        sampled = sampled[0, :, 0].T  # [Q, d]
        tgt = self.norm1(tgt + self.sample_proj(sampled))
        q = k = (tgt + query_pos)[:, None]
        tgt = self.norm2(tgt + self.self_attn(q, k, value=tgt[:, None])[0][:, 0])
        return self.norm3(tgt + self.linear2(F.relu(self.linear1(tgt))))


def bev_fixture():
    torch.manual_seed(1)
    area = [-2.0, 6.0, -3.0, 4.5]  # 8 m × 7.5 m: 16 × 15 cells of 0.5 m
    cell, heights, stride = 0.5, [0.2, 0.9, 1.6], 8
    cameras = [
        look_at_camera("C1", [-4.0, -5.0, 3.0], [2.0, 1.0, 0.0], 96, 64, 60.0, [-0.05, 0.01, 0.001, -0.001, 0.0]),
        look_at_camera("C2", [8.0, 6.0, 2.5], [2.0, 1.0, 0.5], 96, 64, 55.0, [0.02, 0.0, 0.0, 0.0, 0.0]),
        look_at_camera("C3", [2.0, 1.0, 1.2], [9.0, 1.0, 0.6], 96, 64, 40.0, [0.0] * 5),
    ]
    features = torch.randn(3, 5, 8, 12)
    lifted, lifted_mean_max, mask = bev_lift(features, cameras, area, cell, heights, stride)

    d, queries = 32, 7
    layer = BevDecoderLayer(d, 4, 64, 0.1).eval()
    rows, columns = lifted.shape[2], lifted.shape[3]
    memory = torch.randn(1, d, rows, columns)
    points = torch.rand(queries, 2)
    grid_scale = torch.tensor(
        [2 * (area[1] - area[0]) / (cell * columns), 2 * (area[3] - area[2]) / (cell * rows)]
    )
    tgt = torch.randn(queries, d)
    query_pos = torch.randn(queries, d)
    with torch.no_grad():
        out = layer(tgt, memory, points, query_pos, grid_scale)
    save_file({k: v.contiguous() for k, v in layer.state_dict().items()}, os.path.join(OUT, "bev_layer_weights.safetensors"))
    save_file(
        {
            "features": features,
            "lifted": lifted.contiguous(),
            "lifted_mean_max": lifted_mean_max.contiguous(),
            "mask": mask.contiguous(),
            "memory": memory,
            "points": points,
            "tgt": tgt,
            "query_pos": query_pos,
            "layer_out": out.contiguous(),
        },
        os.path.join(OUT, "bev_io.safetensors"),
    )
    with open(os.path.join(OUT, "bev_scene.json"), "w") as f:
        json.dump({"area": area, "cell_size": cell, "heights": heights, "stride": stride, "cameras": cameras}, f, indent=1)


# ---------------------------------------------------------------- DETR-R50's state_dict names
class FrozenBatchNorm2d(nn.Module):
    """DETR's FrozenBatchNorm2d: four buffers, no num_batches_tracked."""

    def __init__(self, n):
        super().__init__()
        for name in ("weight", "bias", "running_mean", "running_var"):
            self.register_buffer(name, torch.ones(n))


class Bottleneck(nn.Module):
    def __init__(self, c_in, width, stride):
        super().__init__()
        self.conv1 = nn.Conv2d(c_in, width, 1, bias=False)
        self.bn1 = FrozenBatchNorm2d(width)
        self.conv2 = nn.Conv2d(width, width, 3, stride, 1, bias=False)
        self.bn2 = FrozenBatchNorm2d(width)
        self.conv3 = nn.Conv2d(width, width * 4, 1, bias=False)
        self.bn3 = FrozenBatchNorm2d(width * 4)
        if stride != 1 or c_in != width * 4:
            self.downsample = nn.Sequential(nn.Conv2d(c_in, width * 4, 1, stride, bias=False), FrozenBatchNorm2d(width * 4))


class DetrR50(nn.Module):
    """The module tree of DETR-R50 (facebookresearch/detr, models/detr.py) for COCO."""

    def __init__(self):
        super().__init__()
        body = nn.Module()
        body.conv1 = nn.Conv2d(3, 64, 7, 2, 3, bias=False)
        body.bn1 = FrozenBatchNorm2d(64)
        c_in = 64
        for stage, blocks in enumerate([3, 4, 6, 3]):
            width = 64 << stage
            layers = [Bottleneck(c_in if b == 0 else width * 4, width, 2 if (stage > 0 and b == 0) else 1) for b in range(blocks)]
            setattr(body, f"layer{stage + 1}", nn.Sequential(*layers))
            c_in = width * 4
        joiner_first = nn.Module()
        joiner_first.body = body
        self.backbone = nn.ModuleList([joiner_first])
        self.transformer = Transformer(256, 8, 6, 6, 2048, 0.1)
        self.class_embed = nn.Linear(256, 92)
        self.bbox_embed = Mlp([256, 256, 256, 4])
        self.query_embed = nn.Embedding(100, 256)
        self.input_proj = nn.Conv2d(2048, 256, 1)


def detr_names():
    with torch.device("meta"):
        detr = DetrR50()
    shapes = {name: list(t.shape) for name, t in detr.state_dict().items()}
    with open(os.path.join(OUT, "detr_r50_state_dict_shapes.json"), "w") as f:
        json.dump(shapes, f, indent=0, sort_keys=True)


if __name__ == "__main__":
    os.makedirs(OUT, exist_ok=True)
    global_fixture()
    bev_fixture()
    detr_names()
    print("fixtures written to", os.path.normpath(OUT))
