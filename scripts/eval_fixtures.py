#!/usr/bin/env python3
"""Expected values for mcmot's evaluation tests, computed by the reference tools themselves.

Writes into tests/fixtures/eval/:
  TUD-Campus/, TUD-Stadtmitte/   py-motmetrics' own test data (gt.txt, test.txt), copied.
  tud_expected.json              every metric on those files, per sequence and combined, in
                                 py-motmetrics 1.4.0 and in TrackEval.
  random_scenarios.json          generated tracking scenarios (boxes and BEV points: ids that
                                 appear, vanish and swap, empty frames, ties, pairs exactly at
                                 the threshold, tracked ratios of exactly 0.8) with both tools'
                                 results, per scenario and for groups of three combined.

py-motmetrics is run as its own test suite runs it: `mm.io.loadtxt` (format mot15-2D) and
`mm.utils.compare_to_groundtruth(gt, pred, 'iou', distth=1 - min_iou)` for boxes; BEV points go
through the accumulator with `compare_to_groundtruth`'s Euclidean distance
(`sqrt(norm2squared_matrix(..., max_d2=threshold**2))`), as the WILDTRACK papers do.

TrackEval's metric classes (CLEAR, Identity, HOTA) are called directly on data dicts built here,
bypassing its dataset classes: those only parse files and drop classes, distractors and
zero-marked rows (MOTChallenge-specific preprocessing mcmot does not do). The data dicts hold
every frame either file mentions, ids relabelled to 0..n in sorted order and rows in file order,
exactly what TrackEval's loaders produce. Similarities are TrackEval's own: `_calculate_box_ious`
(xywh) for boxes, `_calculate_euclidean_similarity(zero_distance=2*threshold)` for points.

Usage: python3 scripts/eval_fixtures.py  (from the repository root, in a venv made from
scripts/requirements-eval-fixtures.txt)
"""
import json
import math
import os
import random
import shutil
import tempfile

import motmetrics as mm
import numpy as np
import trackeval
from trackeval.datasets._base_dataset import _BaseDataset

OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "fixtures", "eval")
TUD = ["TUD-Campus", "TUD-Stadtmitte"]
MM_METRICS = [
    "idf1", "idp", "idr", "recall", "precision", "num_unique_objects", "mostly_tracked",
    "partially_tracked", "mostly_lost", "num_false_positives", "num_misses", "num_switches",
    "num_fragmentations", "mota", "motp", "num_objects", "num_predictions", "num_frames",
    "idtp", "idfp", "idfn",
]
MM_NAMES = {
    "recall": "recall", "precision": "precision", "num_unique_objects": "num_unique_objects",
    "mostly_tracked": "mt", "partially_tracked": "pt", "mostly_lost": "ml",
    "num_false_positives": "fp", "num_misses": "fn", "num_switches": "idsw",
    "num_fragmentations": "frag",
}
HOTA_FIELDS = ["HOTA", "DetA", "AssA", "LocA", "DetRe", "DetPr", "AssRe", "AssPr"]


def number(v):
    """JSON has no NaN or infinity: those become strings."""
    v = float(v)
    if math.isnan(v):
        return "nan"
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return v


# ---------------------------------------------------------------- py-motmetrics

def motmetrics_rows(accs, names):
    mh = mm.metrics.create()
    summary = mh.compute_many(accs, metrics=MM_METRICS, names=names, generate_overall=True)
    return {
        name: {MM_NAMES.get(k, k): number(summary.loc[name, k]) for k in MM_METRICS}
        for name in list(names) + ["OVERALL"]
    }


def motmetrics_box_acc(gt_path, pred_path, min_iou):
    gt = mm.io.loadtxt(gt_path, fmt="mot15-2D")
    pred = mm.io.loadtxt(pred_path, fmt="mot15-2D")
    return mm.utils.compare_to_groundtruth(gt, pred, "iou", distth=1 - min_iou)


def motmetrics_point_acc(frames, threshold):
    acc = mm.MOTAccumulator()
    for f in frames:
        oids = [d[0] for d in f["gt"]]
        hids = [d[0] for d in f["pred"]]
        dists = np.empty((0, 0))
        if oids and hids:
            g = np.array([d[1:3] for d in f["gt"]], dtype=float)
            p = np.array([d[1:3] for d in f["pred"]], dtype=float)
            dists = np.sqrt(mm.distances.norm2squared_matrix(g, p, max_d2=threshold**2))
        acc.update(oids, hids, dists, frameid=f["frame"])
    return acc


# ---------------------------------------------------------------- TrackEval

def trackeval_data(frames, similarity):
    gt_all = sorted({d[0] for f in frames for d in f["gt"]})
    pr_all = sorted({d[0] for f in frames for d in f["pred"]})
    gmap = {v: i for i, v in enumerate(gt_all)}
    pmap = {v: i for i, v in enumerate(pr_all)}
    data = {"gt_ids": [], "tracker_ids": [], "similarity_scores": []}
    for f in frames:
        g = np.array([gmap[d[0]] for d in f["gt"]], dtype=int)
        p = np.array([pmap[d[0]] for d in f["pred"]], dtype=int)
        data["gt_ids"].append(g)
        data["tracker_ids"].append(p)
        if len(g) and len(p):
            s = similarity(np.array([d[1:] for d in f["gt"]], dtype=float),
                           np.array([d[1:] for d in f["pred"]], dtype=float))
        else:
            s = np.zeros((len(g), len(p)))
        data["similarity_scores"].append(s)
    data["num_gt_ids"] = len(gt_all)
    data["num_tracker_ids"] = len(pr_all)
    data["num_gt_dets"] = sum(len(f["gt"]) for f in frames)
    data["num_tracker_dets"] = sum(len(f["pred"]) for f in frames)
    data["num_timesteps"] = len(frames)
    return data


def box_similarity(g, p):
    return _BaseDataset._calculate_box_ious(g, p, box_format="xywh")


def point_similarity(threshold):
    return lambda g, p: _BaseDataset._calculate_euclidean_similarity(g, p, zero_distance=2 * threshold)


def trackeval_metrics(threshold):
    config = {"THRESHOLD": threshold, "PRINT_CONFIG": False}
    return (trackeval.metrics.CLEAR(config), trackeval.metrics.Identity(config),
            trackeval.metrics.HOTA())


def trackeval_sequence(data, threshold):
    clear, identity, hota = trackeval_metrics(threshold)
    return {"clear": clear.eval_sequence(data), "identity": identity.eval_sequence(data),
            "hota": hota.eval_sequence(data), "frames": data["num_timesteps"]}


def trackeval_combined(results, threshold):
    clear, identity, hota = trackeval_metrics(threshold)
    named = {str(i): r for i, r in enumerate(results)}
    return {"clear": clear.combine_sequences({k: r["clear"] for k, r in named.items()}),
            "identity": identity.combine_sequences({k: r["identity"] for k, r in named.items()}),
            "hota": hota.combine_sequences({k: r["hota"] for k, r in named.items()}),
            "frames": sum(r["frames"] for r in results)}


def trackeval_row(r):
    c, i, h = r["clear"], r["identity"], r["hota"]
    row = {
        "mota": c["MOTA"], "motp": c["MOTP"], "precision": c["CLR_Pr"], "recall": c["CLR_Re"],
        "mt": c["MT"], "pt": c["PT"], "ml": c["ML"], "fp": c["CLR_FP"], "fn": c["CLR_FN"],
        "idsw": c["IDSW"], "frag": c["Frag"], "num_objects": c["CLR_TP"] + c["CLR_FN"],
        "num_predictions": c["CLR_TP"] + c["CLR_FP"],
        "num_unique_objects": c["MT"] + c["PT"] + c["ML"], "num_frames": r["frames"],
        "idf1": i["IDF1"], "idp": i["IDP"], "idr": i["IDR"], "idtp": i["IDTP"],
        "idfp": i["IDFP"], "idfn": i["IDFN"],
    }
    row.update({f.lower(): float(np.mean(h[f])) for f in HOTA_FIELDS})
    return {k: number(v) for k, v in row.items()}


def hota_only(r):
    return {f.lower(): number(np.mean(r["hota"][f])) for f in HOTA_FIELDS}


# ---------------------------------------------------------------- MOTChallenge files

def read_mot(path):
    """Rows as mcmot reads them: frame, id and box; frames that either file mentions."""
    rows = np.loadtxt(path, delimiter=",", ndmin=2)
    return [(int(r[0]), int(r[1]), list(r[2:6])) for r in rows]


def frames_of(gt_rows, pred_rows):
    numbers = sorted({r[0] for r in gt_rows} | {r[0] for r in pred_rows})
    frames = {n: {"frame": n, "gt": [], "pred": []} for n in numbers}
    for side, rows in (("gt", gt_rows), ("pred", pred_rows)):
        for n, i, geometry in rows:
            frames[n][side].append([i] + geometry)
    return [frames[n] for n in numbers]


def write_mot(path, frames, side):
    with open(path, "w") as out:
        for f in frames:
            for d in f[side]:
                out.write("%d,%d,%r,%r,%r,%r,1,-1,-1,-1\n" % (f["frame"], d[0], *d[1:5]))


# ---------------------------------------------------------------- TUD

def tud():
    data_dir = os.path.join(os.path.dirname(mm.__file__), "data")
    accs, results = [], []
    for name in TUD:
        os.makedirs(os.path.join(OUT, name), exist_ok=True)
        for f in ("gt.txt", "test.txt"):
            shutil.copyfile(os.path.join(data_dir, name, f), os.path.join(OUT, name, f))
        gt, pred = (os.path.join(OUT, name, f) for f in ("gt.txt", "test.txt"))
        accs.append(motmetrics_box_acc(gt, pred, 0.5))
        frames = frames_of(read_mot(gt), read_mot(pred))
        results.append(trackeval_sequence(trackeval_data(frames, box_similarity), 0.5))
    mm_rows = motmetrics_rows(accs, TUD)
    te_rows = {name: trackeval_row(r) for name, r in zip(TUD, results)}
    te_rows["OVERALL"] = trackeval_row(trackeval_combined(results, 0.5))
    for name, r in zip(TUD, results):
        mm_rows[name].update(hota_only(r))
    mm_rows["OVERALL"].update(hota_only(trackeval_combined(results, 0.5)))
    with open(os.path.join(OUT, "tud_expected.json"), "w") as out:
        json.dump({"motmetrics": mm_rows, "trackeval": te_rows}, out, indent=1, sort_keys=True)


# ---------------------------------------------------------------- random scenarios

def scenario(rng, kind):
    """One random sequence: people walking, a tracker that drops, swaps, duplicates and
    hallucinates, with some geometry placed exactly at the match threshold."""
    num_frames = rng.randint(1, 14)
    num_people = rng.randint(0, 6)
    people = []
    for pid in range(num_people):
        start = rng.randint(0, num_frames - 1)
        end = rng.randint(start, num_frames - 1)
        people.append((pid + 1 + rng.choice([0, 0, 10]), start, end,
                       rng.uniform(0, 40), rng.uniform(0, 40), rng.uniform(-3, 3), rng.uniform(-3, 3)))
    threshold = rng.choice([0.5, 0.5, 0.3, 0.7]) if kind == "boxes" else rng.choice([1.0, 1.0, 0.5])
    drop, swap_p, fp_p = rng.uniform(0, 0.4), rng.uniform(0, 0.3), rng.uniform(0, 0.5)
    track_of = {p[0]: 100 + p[0] for p in people}
    next_track = 200
    frames = []
    empty_frames = {rng.randrange(num_frames) for _ in range(rng.randint(0, 2))}
    for t in range(num_frames):
        frame = {"frame": t + 1 + rng.choice([0, 0, 0, 5 * t]), "gt": [], "pred": []}
        if frames and frame["frame"] <= frames[-1]["frame"]:
            frame["frame"] = frames[-1]["frame"] + 1
        if t in empty_frames:
            frames.append(frame)
            continue
        present = [p for p in people if p[1] <= t <= p[2]]
        if len(present) >= 2 and rng.random() < swap_p:
            a, b = rng.sample(present, 2)
            track_of[a[0]], track_of[b[0]] = track_of[b[0]], track_of[a[0]]
        if present and rng.random() < 0.1:
            victim = rng.choice(present)
            track_of[victim[0]] = next_track
            next_track += 1
        for p in present:
            x, y = p[3] + p[5] * t, p[4] + p[6] * t
            if kind == "boxes":
                g = [round(x * 10, 2), round(y * 5, 2), rng.choice([30.0, 45.0, 60.0]), 90.0]
            else:
                g = [round(x * 0.2, 3), round(y * 0.2, 3)]
            frame["gt"].append([p[0]] + g)
            if rng.random() < drop:
                continue
            frame["pred"].append([track_of[p[0]]] + perturb(rng, kind, g, threshold))
            if rng.random() < 0.08:  # a duplicate: an exact tie between two predictions
                frame["pred"].append([next_track] + list(frame["pred"][-1][1:]))
                next_track += 1
        while rng.random() < fp_p:
            g = ([rng.uniform(0, 400), rng.uniform(0, 200), 40.0, 90.0] if kind == "boxes"
                 else [rng.uniform(0, 8), rng.uniform(0, 8)])
            frame["pred"].append([rng.choice([next_track, 150, 151])] + g)
            next_track += 1
        rng.shuffle(frame["gt"])
        rng.shuffle(frame["pred"])
        frame["pred"] = unique_ids(frame["pred"])
        frames.append(frame)
    return {"kind": kind, "threshold": threshold, "frames": frames}


def perturb(rng, kind, g, threshold):
    mode = rng.random()
    if kind == "boxes":
        x, y, w, h = g
        if mode < 0.15 and threshold == 0.5:  # IoU exactly 0.5: shifted by a third of the width
            return [x + w / 3, y, w, h]
        if mode < 0.25:
            return [x, y, w, h]
        if mode < 0.35:  # far off: no overlap allowed
            return [x + 2 * w, y, w, h]
        return [round(x + rng.gauss(0, 6), 2), round(y + rng.gauss(0, 6), 2),
                round(w * rng.uniform(0.8, 1.2), 2), h]
    x, y = g
    if mode < 0.15:  # exactly at the threshold
        return [x + threshold, y]
    if mode < 0.25:
        return [x, y]
    return [round(x + rng.gauss(0, threshold * 0.6), 3), round(y + rng.gauss(0, threshold * 0.6), 3)]


def unique_ids(detections):
    seen, kept = set(), []
    for d in detections:
        if d[0] not in seen:
            seen.add(d[0])
            kept.append(d)
    return kept


def evaluate_scenarios(scenarios, tmp):
    accs, results = [], []
    for k, s in enumerate(scenarios):
        if s["kind"] == "boxes":
            gt, pred = os.path.join(tmp, "%d_gt.txt" % k), os.path.join(tmp, "%d_pred.txt" % k)
            write_mot(gt, s["frames"], "gt")
            write_mot(pred, s["frames"], "pred")
            accs.append(motmetrics_box_acc(gt, pred, s["threshold"]))
            similarity, te_threshold = box_similarity, s["threshold"]
        else:
            accs.append(motmetrics_point_acc(s["frames"], s["threshold"]))
            similarity, te_threshold = point_similarity(s["threshold"]), 0.5
        # Box scenarios go through MOTChallenge files, so only frames that some row mentions
        # exist; point scenarios keep their empty frames. TrackEval gets the same frames.
        frames = [f for f in s["frames"] if s["kind"] == "points" or f["gt"] or f["pred"]]
        results.append(trackeval_sequence(trackeval_data(frames, similarity), te_threshold))
    return accs, results, te_threshold


def evaluate_group(scenarios, members, tmp):
    """Both tools on each member, and on the members combined (their "OVERALL" rows)."""
    accs, results, te_threshold = evaluate_scenarios([scenarios[m] for m in members], tmp)
    rows = motmetrics_rows(accs, [str(m) for m in members])
    for m, r in zip(members, results):
        rows[str(m)].update(hota_only(r))
        scenarios[m]["expected"] = {"motmetrics": rows[str(m)], "trackeval": trackeval_row(r)}
    combined = trackeval_combined(results, te_threshold)
    rows["OVERALL"].update(hota_only(combined))
    return {"members": members, "expected": {
        "motmetrics": rows["OVERALL"], "trackeval": trackeval_row(combined)}}


def random_scenarios(count_boxes=150, count_points=60, group=3):
    rng = random.Random(20261214)
    scenarios = [scenario(rng, "boxes") for _ in range(count_boxes)]
    scenarios += [scenario(rng, "points") for _ in range(count_points)]
    # Edge cases by construction: no predictions at all, no ground truth at all.
    for kind in ("boxes", "points"):
        s = scenario(rng, kind)
        for f in s["frames"]:
            f["pred"] = []
        scenarios.append(s)
        s = scenario(rng, kind)
        for f in s["frames"]:
            f["gt"] = []
        scenarios.append(s)
    groups = []
    buckets = {}
    for m, s in enumerate(scenarios):
        buckets.setdefault((s["kind"], s["threshold"]), []).append(m)
    with tempfile.TemporaryDirectory() as tmp:
        for bucket in buckets.values():
            for start in range(0, len(bucket), group):
                members = bucket[start:start + group]
                groups.append(evaluate_group(scenarios, members, tmp))
    out_scenarios = scenarios
    with open(os.path.join(OUT, "random_scenarios.json"), "w") as out:
        json.dump({"scenarios": out_scenarios, "groups": groups}, out, separators=(",", ":"))
    return len(out_scenarios)


if __name__ == "__main__":
    os.makedirs(OUT, exist_ok=True)
    tud()
    print("scenarios:", random_scenarios())
