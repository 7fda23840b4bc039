#!/usr/bin/env python3
"""Scores a folder written by `mcmot export-trackeval` with TrackEval itself (MotChallenge2DBox,
HOTA, CLEAR, Identity) and writes the results as JSON: per sequence (camera) and TrackEval's
COMBINED_SEQ, each with HOTA (the mean over its alphas), DetA, AssA, MOTA, MOTP, IDF1 and the
CLEAR counts. tests/export_trackeval.rs compares them with `mcmot eval --mode trackeval`.

Usage: .venv-eval/bin/python scripts/trackeval_score.py DIR BENCHMARK SPLIT TRACKER OUT.json
(.venv-eval is what make test builds from scripts/requirements-trackeval.txt)
"""
import json
import sys

import trackeval


def main(folder, benchmark, split, tracker, out):
    eval_config = trackeval.Evaluator.get_default_eval_config()
    eval_config.update({
        "USE_PARALLEL": False, "PRINT_RESULTS": False, "PRINT_CONFIG": False,
        "TIME_PROGRESS": False, "OUTPUT_SUMMARY": False, "OUTPUT_DETAILED": False,
        "PLOT_CURVES": False, "OUTPUT_EMPTY_CLASSES": False,
    })
    dataset_config = trackeval.datasets.MotChallenge2DBox.get_default_dataset_config()
    dataset_config.update({
        "GT_FOLDER": f"{folder}/gt", "TRACKERS_FOLDER": f"{folder}/trackers",
        "BENCHMARK": benchmark, "SPLIT_TO_EVAL": split, "TRACKERS_TO_EVAL": [tracker],
        "DO_PREPROC": False, "PRINT_CONFIG": False,
    })
    metrics = [trackeval.metrics.HOTA({"PRINT_CONFIG": False}),
               trackeval.metrics.CLEAR({"PRINT_CONFIG": False}),
               trackeval.metrics.Identity({"PRINT_CONFIG": False})]
    evaluator = trackeval.Evaluator(eval_config)
    results, _ = evaluator.evaluate([trackeval.datasets.MotChallenge2DBox(dataset_config)],
                                    metrics)
    scores = {}
    for sequence, by_class in results["MotChallenge2DBox"][tracker].items():
        r = by_class["pedestrian"]
        scores[sequence] = {
            "hota": float(r["HOTA"]["HOTA"].mean()), "deta": float(r["HOTA"]["DetA"].mean()),
            "assa": float(r["HOTA"]["AssA"].mean()), "mota": float(r["CLEAR"]["MOTA"]),
            "motp": float(r["CLEAR"]["MOTP"]), "idf1": float(r["Identity"]["IDF1"]),
            "tp": int(r["CLEAR"]["CLR_TP"]), "fp": int(r["CLEAR"]["CLR_FP"]),
            "fn": int(r["CLEAR"]["CLR_FN"]), "idsw": int(r["CLEAR"]["IDSW"]),
        }
    with open(out, "w") as f:
        json.dump(scores, f, indent=1)


if __name__ == "__main__":
    main(*sys.argv[1:])
