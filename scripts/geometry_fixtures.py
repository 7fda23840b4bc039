"""Writes OpenCV reference projections for the Rust geometry tests.

Random cameras (intrinsics, OpenCV k1,k2,p1,p2,k3 distortion, Rodrigues pose) and random world
points in front of them, projected with cv2.projectPoints; also cv2.undistortPoints of the
projected pixels (normalized coordinates). Run:

    python3 -m venv /tmp/cvenv && /tmp/cvenv/bin/pip install -r scripts/requirements-fixtures.txt
    /tmp/cvenv/bin/python scripts/geometry_fixtures.py
"""
import json
import pathlib

import cv2
import numpy as np

OUT = pathlib.Path(__file__).resolve().parent.parent / "tests" / "fixtures" / "geometry" / "opencv_projections.json"
rng = np.random.default_rng(20261214)

cameras = []
for index in range(40):
    width, height = int(rng.integers(320, 2000)), int(rng.integers(240, 1200))
    f = rng.uniform(0.6, 1.5) * width
    k = np.array([[f * rng.uniform(0.95, 1.05), 0.0, width / 2 + rng.uniform(-30, 30)],
                  [0.0, f, height / 2 + rng.uniform(-30, 30)],
                  [0.0, 0.0, 1.0]])
    # Moderate lens distortion, as real calibrations have; the first cameras have none.
    dist = np.zeros(5) if index < 5 else np.array([
        rng.uniform(-0.3, 0.1), rng.uniform(-0.1, 0.1), rng.uniform(-0.002, 0.002),
        rng.uniform(-0.002, 0.002), rng.uniform(-0.02, 0.02)])
    rvec = rng.normal(size=3) * rng.uniform(0.2, 2.5)
    tvec = rng.uniform(-10, 10, size=3)
    rot, _ = cv2.Rodrigues(rvec)
    # Points in front of the camera inside a widened view frustum, mapped back to world.
    n = 50
    depth = rng.uniform(1.0, 40.0, size=n)
    xn = rng.uniform(-0.6, 0.6, size=n) * width / f
    yn = rng.uniform(-0.6, 0.6, size=n) * height / f
    cam_points = np.stack([xn * depth, yn * depth, depth], axis=1)
    world = (rot.T @ (cam_points - tvec).T).T
    pixels, _ = cv2.projectPoints(world, rvec, tvec, k, dist)
    pixels = pixels.reshape(-1, 2)
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-12)
    undist = cv2.undistortPoints(pixels.reshape(-1, 1, 2), k, dist, criteria=criteria).reshape(-1, 2)
    cameras.append({
        "width": width, "height": height, "k": k.tolist(), "distortion": dist.tolist(),
        "rvec": rvec.tolist(), "tvec": tvec.tolist(), "center": (-rot.T @ tvec).tolist(),
        "world": world.tolist(), "pixels": pixels.tolist(), "undistorted": undist.tolist(),
    })

OUT.parent.mkdir(parents=True, exist_ok=True)
OUT.write_text(json.dumps({"opencv": cv2.__version__, "cameras": cameras}))
print(f"wrote {len(cameras)} cameras x 50 points to {OUT}")
