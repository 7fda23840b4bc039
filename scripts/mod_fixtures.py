#!/usr/bin/env python3
"""Expected MODA, MODP, precision and recall for tests/eval_clear_mod.rs, computed the way
MVDet's `CLEAR_MOD_HUN` computes them (hou-yz/MVDet, multiview_detector/evaluation/pyeval/), the
script MVDet, MVDeTr and EarlyBird report WILDTRACK with.

Its steps, reproduced here on generated scenes of ground-plane points: each frame on its own, the
distances `sqrt(dx**2 + dy**2)` between ground truth and detections; every distance above the
threshold `td` becomes 1e6; SciPy's `linear_sum_assignment` pairs them; a pair whose cost is below
`td` is a true positive; a frame's FP are its detections less its TP, its FN its ground truth less
its TP. Then MODA = 1 - (FN + FP) / GT, MODP = sum(1 - d / td) / TP, recall = TP / GT, precision
= TP / (TP + FP). MVDet prints these in percent and clips each at 0; the fixture keeps the raw
fractions, NaN where a value is undefined (no ground truth, no detection, no match; MVDet prints
0 there), which is what mcmot reports.

Writes tests/fixtures/eval/mod_scenarios.json. Usage, from the repository root:
  .venv-eval/bin/python scripts/mod_fixtures.py   (the venv make test builds from
  scripts/requirements-trackeval.txt: numpy and SciPy)
"""
import json
import math
import os
import random

import numpy as np
from scipy.optimize import linear_sum_assignment

OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "fixtures", "eval",
                   "mod_scenarios.json")
FAR = 1e6


def clear_mod(frames, td):
    tp = fp = fn = gt_total = 0
    overlap = 0.0
    for frame in frames:
        gt, det = frame["gt"], frame["pred"]
        gt_total += len(gt)
        matched = []
        if gt and det:
            cost = np.array([[math.sqrt(pow(g[0] - d[0], 2) + pow(g[1] - d[1], 2)) for d in det]
                             for g in gt])
            cost[cost > td] = FAR
            rows, cols = linear_sum_assignment(cost)
            matched = [cost[r, c] for r, c in zip(rows, cols) if cost[r, c] < td]
        tp += len(matched)
        fp += len(det) - len(matched)
        fn += len(gt) - len(matched)
        overlap += sum(1 - d / td for d in matched)

    def ratio(a, b):
        return a / b if b else "NaN"

    return {
        "num_objects": gt_total, "tp": tp, "fp": fp, "fn": fn,
        "moda": 1 - (fn + fp) / gt_total if gt_total else "NaN",
        "modp": ratio(overlap, tp), "precision": ratio(tp, tp + fp), "recall": ratio(tp, gt_total),
    }


def scenario(rng):
    """People on a 6 m square; detections near them (some within, some just past, some exactly at
    the threshold's distance on a grid of 0.1 m steps), crowds that force the assignment to trade
    a close pair for two pairs, empty frames and false alarms."""
    frames = []
    for _ in range(rng.randint(1, 8)):
        people = [(round(rng.uniform(0, 6), 1), round(rng.uniform(0, 6), 1))
                  for _ in range(rng.randint(0, 6))]
        det = []
        for x, y in people:
            if rng.random() < 0.8:
                # Steps of 0.1 m make distances of exactly 0.5 and 1.0 m (3-4-5 triangles) common.
                det.append((round(x + 0.1 * rng.randint(-6, 6), 1),
                            round(y + 0.1 * rng.randint(-6, 6), 1)))
        det += [(round(rng.uniform(0, 6), 1), round(rng.uniform(0, 6), 1))
                for _ in range(rng.randint(0, 2))]
        rng.shuffle(det)
        frames.append({"gt": people, "pred": det})
    return frames


def main():
    rng = random.Random(22)
    scenarios = []
    for _ in range(60):
        frames = scenario(rng)
        scenarios.append({
            "frames": frames,
            "expected": {str(td): clear_mod(frames, td) for td in (0.5, 1.0)},
        })
    with open(OUT, "w") as f:
        json.dump({"scenarios": scenarios}, f)
        f.write("\n")


if __name__ == "__main__":
    main()
