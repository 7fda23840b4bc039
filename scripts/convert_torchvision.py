#!/usr/bin/env python3
"""Converts a torchvision ResNet state_dict (.pth) into the backbone tensors `mcmot train
--init-backbone` loads (safetensors).

torchvision's names (`conv1.weight`, `bn1.running_mean`, `layer2.0.downsample.0.weight`, ...)
are our ResNet body's, so each tensor moves under `backbone.0.body.` as float32. Dropped: the
classifier `fc.*` (our model has no ImageNet head) and batch norms' `num_batches_tracked`
(a step counter, not a weight). Any other name means the file is not a plain torchvision ResNet
state_dict, and the script stops naming it.

Usage: .venv/bin/python scripts/convert_torchvision.py IN.pth OUT.safetensors
(torch and safetensors: the venv make setup builds)
"""
import re
import sys

import torch
from safetensors.torch import save_file

BODY = "backbone.0.body."
RESNET_NAME = re.compile(r"^(conv1|bn1|layer[1-4]\.\d+\.(conv\d|bn\d|downsample\.[01]))\.")


def convert(state):
    tensors, dropped = {}, []
    for name, tensor in state.items():
        if name.startswith("fc.") or name.endswith(".num_batches_tracked"):
            dropped.append(name)
        elif RESNET_NAME.match(name):
            tensors[BODY + name] = tensor.detach().to(torch.float32).contiguous()
        else:
            raise SystemExit(f"`{name}` is not a torchvision ResNet tensor name; give a "
                             "torchvision ResNet state_dict (e.g. resnet18().state_dict())")
    return tensors, dropped


def main():
    if len(sys.argv) != 3:
        raise SystemExit(__doc__)
    source, target = sys.argv[1:]
    state = torch.load(source, map_location="cpu", weights_only=True)
    if not isinstance(state, dict) or not all(torch.is_tensor(t) for t in state.values()):
        raise SystemExit(f"{source}: not a state_dict (a dict of tensors)")
    tensors, dropped = convert(state)
    save_file(tensors, target, metadata={"source": "torchvision", "converted_from": source})
    print(f"{target}: {len(tensors)} tensors under {BODY}; dropped {len(dropped)} "
          f"(fc.*, num_batches_tracked)")


if __name__ == "__main__":
    main()
