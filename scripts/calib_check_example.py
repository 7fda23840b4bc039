"""Makes the example sheets of docs/real-cameras.md: `mcmot calib-check` on a synthetic
dataset's true calibration, and on a copy whose extrinsics put the world 1 m off along x.

    python3 scripts/calib_check_example.py [BIN] [OUT]

The shift rewrites each `extr_*.xml` (WILDTRACK's bare-text rvec and tvec, metres): with
R (X + d) + t = R X + (t + R d), the ground point X is projected where X + d really is.
"""
import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

BIN = sys.argv[1] if len(sys.argv) > 1 else "target/release/mcmot"
OUT = Path(sys.argv[2] if len(sys.argv) > 2 else "out/calib-check-example")
SHIFT = (1.0, 0.0, 0.0)


def rodrigues(rvec):
    """The rotation matrix of a Rodrigues vector (OpenCV's convention), as rows."""
    theta = math.sqrt(sum(v * v for v in rvec))
    if theta == 0.0:
        return [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    kx, ky, kz = (v / theta for v in rvec)
    c, s = math.cos(theta), math.sin(theta)
    v = 1.0 - c
    return [
        [c + kx * kx * v, kx * ky * v - kz * s, kx * kz * v + ky * s],
        [ky * kx * v + kz * s, c + ky * ky * v, ky * kz * v - kx * s],
        [kz * kx * v - ky * s, kz * ky * v + kx * s, c + kz * kz * v],
    ]


def field(text, name):
    return [float(x) for x in text.split(f"<{name}>")[1].split(f"</{name}>")[0].split()]


def shift_world(root):
    for path in sorted((root / "calibrations" / "extrinsic").glob("extr_*.xml")):
        text = path.read_text()
        rvec, tvec = field(text, "rvec"), field(text, "tvec")
        rotation = rodrigues(rvec)
        moved = [t + sum(r * d for r, d in zip(row, SHIFT)) for row, t in zip(rotation, tvec)]
        old = text.split("<tvec>")[1].split("</tvec>")[0]
        path.write_text(text.replace(old, " ".join(repr(v) for v in moved)))


def calib_check(data, sheet):
    done = subprocess.run(
        [BIN, "calib-check", "--data", str(data), "--out", str(sheet), "--tile-width", "480",
         "--json"],
        check=True, capture_output=True, text=True,
    )
    return json.loads(done.stdout)


def main():
    shutil.rmtree(OUT, ignore_errors=True)
    data, shifted = OUT / "data", OUT / "shifted"
    subprocess.run(
        [BIN, "synth", "--out", str(data), "--frames", "4", "--seed", "11", "--people", "10",
         "--cameras", "C1,C4,C5"],
        check=True, capture_output=True,
    )
    shutil.copytree(data, shifted)
    shift_world(shifted)
    for name, root in [("true", data), ("shifted", shifted)]:
        report = calib_check(root, OUT / f"calib-check-{name}.png")
        cameras = ", ".join(
            f"{c} {v['reprojection_px']:.1f}" for c, v in sorted(report["cameras"].items())
        )
        print(f"{name}: {report['reprojection_px']:.1f} px ({cameras}) -> {report['sheet']}")


if __name__ == "__main__":
    main()
