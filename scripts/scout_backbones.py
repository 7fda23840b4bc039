"""Backbone candidates for the cheaper-backbone issue, scouted for speed before any is built in
Rust: each maps 7 cameras of 480x270 to the neck's output (64 channels at stride 8, plus the
stride-16 map upsampled onto it), as today's `light` backbone does. Untrained shapes: this
times them and counts their multiply-adds; it says nothing of quality.

    .venv/bin/python scripts/scout_backbones.py [--threads 2] [--rounds 5]

PyTorch eager, fp32, channels-last, batch norms left out (the served step folds them into the
convolutions). Prints a markdown table: GMAC a camera, median ms for 7 cameras, and the ratio
to today's backbone, measured in alternating rounds (the host's speed drifts).
"""
import argparse
import time

import torch
import torch.nn as nn
import torch.nn.functional as F

CAMERAS, HEIGHT, WIDTH, NECK = 7, 270, 480, 64


def conv_relu(c_in, c_out, stride=1, groups=1, kernel=3):
    return nn.Sequential(
        nn.Conv2d(c_in, c_out, kernel, stride, kernel // 2, groups=groups, bias=False),
        nn.ReLU(inplace=True),
    )


def separable(c_in, c_out, stride=1):
    """A depthwise 3x3 and a pointwise 1x1 (MobileNetV1)."""
    return nn.Sequential(conv_relu(c_in, c_in, stride, groups=c_in), conv_relu(c_in, c_out, kernel=1))


class InvertedResidual(nn.Module):
    """MobileNetV2's block: 1x1 expansion, depthwise 3x3, linear 1x1 projection."""

    def __init__(self, c_in, c_out, stride, expansion=4):
        super().__init__()
        hidden = c_in * expansion
        self.body = nn.Sequential(
            conv_relu(c_in, hidden, kernel=1),
            conv_relu(hidden, hidden, stride, groups=hidden),
            nn.Conv2d(hidden, c_out, 1, bias=False),
        )
        self.residual = stride == 1 and c_in == c_out

    def forward(self, x):
        y = self.body(x)
        return x + y if self.residual else y


class WithNeck(nn.Module):
    """`to_stride8`, then `to_stride16`; the neck adds the upsampled stride-16 map."""

    def __init__(self, to_stride8, to_stride16, c8, c16):
        super().__init__()
        self.to_stride8, self.to_stride16 = to_stride8, to_stride16
        self.neck8, self.neck16 = nn.Conv2d(c8, NECK, 1), nn.Conv2d(c16, NECK, 1)

    def forward(self, images):
        s8 = self.to_stride8(images)
        s16 = self.to_stride16(s8)
        s8 = self.neck8(s8)
        return s8 + F.interpolate(self.neck16(s16), size=s8.shape[2:], mode="bilinear", align_corners=False)


def stem(width):
    """Nothing wide at 240x135: 3 -> 16 at stride 2, then to `width` at stride 4."""
    return [conv_relu(3, 16, 2), conv_relu(16, width, 2)]


def candidates():
    light = [(32, 2), (32, 1), (64, 2), (64, 1), (128, 2), (128, 1)]  # today's, to stride 8
    layers, c_in = [], 3
    for c_out, stride in light:
        layers.append(conv_relu(c_in, c_out, stride))
        c_in = c_out
    return {
        "today's `light` (7 plain 3x3 convs)": WithNeck(nn.Sequential(*layers), conv_relu(128, 128, 2), 128, 128),
        "early stem, plain 3x3 convs": WithNeck(
            nn.Sequential(*stem(32), conv_relu(32, 48), conv_relu(48, 96, 2), conv_relu(96, 96)),
            conv_relu(96, 128, 2), 96, 128,
        ),
        "early stem, MobileNetV2 inverted residuals": WithNeck(
            nn.Sequential(
                *stem(24), InvertedResidual(24, 24, 1), InvertedResidual(24, 48, 2),
                InvertedResidual(48, 48, 1), InvertedResidual(48, 48, 1),
            ),
            nn.Sequential(InvertedResidual(48, 96, 2), InvertedResidual(96, 96, 1)), 48, 96,
        ),
        "early stem, group convs (RegNetX-like)": WithNeck(
            nn.Sequential(
                *stem(32), conv_relu(32, 64, groups=4), conv_relu(64, 64, 2, groups=8),
                conv_relu(64, 128, groups=8), conv_relu(128, 128, groups=16),
            ),
            conv_relu(128, 128, 2, groups=16), 128, 128,
        ),
        "early stem, depthwise-separable": WithNeck(
            nn.Sequential(
                *stem(32), separable(32, 64), separable(64, 96, 2), separable(96, 128), separable(128, 128),
            ),
            separable(128, 128, 2), 128, 128,
        ),
    }


def gmac_per_camera(model, image):
    total = [0]

    def count(module, _inputs, output):
        k = module.kernel_size[0] * module.kernel_size[1]
        total[0] += output[0].numel() * module.in_channels // module.groups * k

    hooks = [m.register_forward_hook(count) for m in model.modules() if isinstance(m, nn.Conv2d)]
    with torch.no_grad():
        model(image)
    for hook in hooks:
        hook.remove()
    return total[0] / 1e9


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    images = torch.rand(CAMERAS, 3, HEIGHT, WIDTH).contiguous(memory_format=torch.channels_last)
    models = {name: m.eval().to(memory_format=torch.channels_last) for name, m in candidates().items()}
    times = {name: [] for name in models}
    with torch.no_grad():
        for model in models.values():
            model(images)
        for _ in range(args.rounds):
            for name, model in models.items():
                start = time.perf_counter()
                model(images)
                times[name].append(1e3 * (time.perf_counter() - start))
    median = {name: sorted(t)[len(t) // 2] for name, t in times.items()}
    baseline = next(iter(median.values()))
    print(f"| candidate | GMAC a camera | ms, {CAMERAS} cameras ({args.threads} threads) | ratio |")
    print("|---|---|---|---|")
    for name, model in models.items():
        print(f"| {name} | {gmac_per_camera(model, images[:1]):.3f} | {median[name]:.1f} | {median[name] / baseline:.2f} |")


if __name__ == "__main__":
    main()
