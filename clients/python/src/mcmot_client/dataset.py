"""A dataset folder's own calibration as inline session cameras, as `mcmot replay` sends it.

The folder is one that `mcmot synth` writes (or WILDTRACK, MultiviewX with a `scene.toml`):
`scene.toml` names the cameras, their calibration files and the area, and
`calibrations/{intrinsic_dir}/intr_{file}.xml`, `calibrations/{extrinsic_dir}/extr_{file}.xml`
hold OpenCV-storage matrices (`camera_matrix`, `distortion_coefficients`, `rvec`, `tvec`).
"""

from __future__ import annotations

import math
import tomllib
import xml.etree.ElementTree as ElementTree
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .errors import FolderError
from .models import Area, InlineCamera

SCENE_FILE = "scene.toml"
CALIBRATION_DIR = "calibrations"
# OpenCV's distortion vector lengths; terms past k3 (rational, prism, tilt) must be zero.
DISTORTION_LENGTHS = (4, 5, 8, 12, 14)


@dataclass(frozen=True)
class DatasetSession:
    """What `Client.create_session` needs for a dataset's own cameras."""

    cameras: list[InlineCamera]
    area: Area
    left_handed_world: bool


def _numbers(file: Path, tag: str) -> list[float]:
    """The numbers of node `tag`, from its `<data>` child or its own text."""
    try:
        root = ElementTree.parse(file).getroot()
    except (OSError, ElementTree.ParseError) as error:
        raise FolderError(f"{file}: cannot read the calibration: {error}") from error
    node = root.find(f".//{tag}")
    if node is None:
        raise FolderError(f"{file}: no <{tag}>")
    data = node.find("data")
    text = " ".join((data if data is not None else node).itertext())
    try:
        values = [float(token) for token in text.split()]
    except ValueError as error:
        raise FolderError(f"{file}: <{tag}> holds something that is not a number") from error
    if not all(math.isfinite(v) for v in values):
        raise FolderError(f"{file}: <{tag}> holds a non-finite number")
    return values


def _exactly(file: Path, tag: str, count: int) -> list[float]:
    values = _numbers(file, tag)
    if len(values) != count:
        raise FolderError(f"{file}: <{tag}> has {len(values)} numbers, expected {count}")
    return values


def _distortion(file: Path) -> list[float]:
    values = _numbers(file, "distortion_coefficients")
    if len(values) not in DISTORTION_LENGTHS:
        raise FolderError(
            f"{file}: <distortion_coefficients> has {len(values)} numbers, "
            f"expected one of {DISTORTION_LENGTHS}"
        )
    if any(v != 0.0 for v in values[5:]):
        raise FolderError(f"{file}: only k1, k2, p1, p2, k3 are supported; the rest must be 0")
    return (values + [0.0] * 5)[:5]


def _scene(folder: Path) -> dict[str, Any]:
    file = folder / SCENE_FILE
    try:
        return tomllib.loads(file.read_text())
    except (OSError, tomllib.TOMLDecodeError) as error:
        raise FolderError(f"{file}: cannot read the dataset's scene: {error}") from error


def dataset_session(folder: Path) -> DatasetSession:
    """The cameras (translations in metres) and area of the dataset in `folder`."""
    scene = _scene(folder)
    file = folder / SCENE_FILE
    try:
        calibrations = folder / CALIBRATION_DIR
        intrinsic_dir = calibrations / str(scene["intrinsic_dir"])
        extrinsic_dir = calibrations / str(scene["extrinsic_dir"])
        metres_per_unit = float(scene["metres_per_unit"])
        width, height = int(scene["image_width"]), int(scene["image_height"])
        listed = [(str(c["id"]), str(c["file"])) for c in scene["cameras"]]
        area = Area.from_json(scene["area"])
        left_handed_world = bool(scene.get("left_handed_world", False))
    except (KeyError, TypeError, ValueError) as error:
        raise FolderError(f"{file}: not a scene config ({error!r} is wrong or missing)") from error
    cameras = []
    for camera_id, name in listed:
        intrinsic = intrinsic_dir / f"intr_{name}.xml"
        extrinsic = extrinsic_dir / f"extr_{name}.xml"
        k = _exactly(intrinsic, "camera_matrix", 9)
        cameras.append(
            InlineCamera(
                id=camera_id,
                width=width,
                height=height,
                K=[k[0:3], k[3:6], k[6:9]],
                distortion=_distortion(intrinsic),
                rvec=_exactly(extrinsic, "rvec", 3),
                tvec=[v * metres_per_unit for v in _exactly(extrinsic, "tvec", 3)],
                units="m",
            )
        )
    return DatasetSession(cameras=cameras, area=area, left_handed_world=left_handed_world)
