"""Writes scipy.optimize.linear_sum_assignment results on random rectangular cost matrices,
for the matcher test. Run: pip install scipy numpy; python3 scripts/matcher_fixtures.py"""
import json
import pathlib

import numpy as np
from scipy.optimize import linear_sum_assignment

OUT = pathlib.Path(__file__).resolve().parent.parent / "tests" / "fixtures" / "train" / "scipy_lsa.json"
rng = np.random.default_rng(5)
cases = []
for i in range(150):
    rows, cols = int(rng.integers(1, 30)), int(rng.integers(1, 30))
    cost = rng.normal(size=(rows, cols)) * rng.uniform(0.1, 10)
    if i % 5 == 0:  # integer costs with many ties
        cost = np.round(cost)
    r, c = linear_sum_assignment(cost)
    cases.append({"rows": rows, "cols": cols, "cost": cost.ravel().tolist(),
                  "row_ind": r.tolist(), "col_ind": c.tolist(), "total": float(cost[r, c].sum())})
OUT.parent.mkdir(parents=True, exist_ok=True)
OUT.write_text(json.dumps(cases))
print(f"wrote {len(cases)} cases to {OUT}")
