"""Streaming a folder of frames through a session, timestep by timestep.

The folder has the WILDTRACK layout that `mcmot synth` writes: one directory of images per
camera id, each image named by its frame number (`Image_subsets/C1/00000000.png`, ...). The
frame number is the timestep posted.
"""

from __future__ import annotations

from collections.abc import Generator, Sequence
from dataclasses import dataclass
from pathlib import Path

from .client import Client
from .dataset import dataset_session
from .errors import FolderError
from .models import Area, FrameAnswer, InlineCamera, SessionInfo

IMAGE_DIR = "Image_subsets"
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg")


@dataclass(frozen=True)
class FolderTimestep:
    timestep: int
    # The image file of each camera id, in the order of the cameras asked for.
    images: dict[str, Path]

    def read(self) -> dict[str, bytes]:
        return {camera: path.read_bytes() for camera, path in self.images.items()}


def image_root(folder: Path) -> Path:
    """The directory of per-camera directories: `folder/Image_subsets`, or `folder` itself."""
    nested = folder / IMAGE_DIR
    return nested if nested.is_dir() else folder


def _frames_of(camera_dir: Path) -> dict[int, Path]:
    frames: dict[int, Path] = {}
    for path in sorted(camera_dir.iterdir()):
        if path.suffix.lower() not in IMAGE_SUFFIXES or not path.stem.isdigit():
            continue
        frame = int(path.stem)
        if frame in frames:
            raise FolderError(f"{frames[frame]} and {path} are both frame {frame}")
        frames[frame] = path
    return frames


def folder_timesteps(folder: Path, cameras: Sequence[str]) -> list[FolderTimestep]:
    """Every frame of the folder, in order, with one image file for each of `cameras`."""
    root = image_root(folder)
    if not root.is_dir():
        raise FolderError(f"{folder}: not a directory")
    if not cameras:
        raise FolderError(f"{folder}: no cameras to read")
    by_camera: dict[str, dict[int, Path]] = {}
    for camera in cameras:
        camera_dir = root / camera
        if not camera_dir.is_dir():
            raise FolderError(f"{camera_dir}: no image directory for camera {camera}")
        by_camera[camera] = _frames_of(camera_dir)
    all_frames = sorted(set().union(*(frames.keys() for frames in by_camera.values())))
    if not all_frames:
        raise FolderError(f"{root}: no images named by frame number ({', '.join(cameras)})")
    for camera, frames in by_camera.items():
        missing = [f for f in all_frames if f not in frames]
        if missing:
            raise FolderError(
                f"{root / camera}: no image for frame {missing[0]} "
                f"({len(missing)} of {len(all_frames)} frames missing); "
                "every camera needs one image per frame"
            )
    return [
        FolderTimestep(frame, {camera: by_camera[camera][frame] for camera in cameras})
        for frame in all_frames
    ]


def stream_session(
    client: Client, session: SessionInfo, folder: Path
) -> Generator[FrameAnswer, None, None]:
    """Posts the folder's frames to an open session, one timestep at a time, yielding each
    answer. The folder is checked whole before the first post; the session stays open."""
    for step in folder_timesteps(folder, session.camera_ids):
        yield client.post_frames(session.session_id, step.timestep, step.read())


def stream_folder(
    client: Client,
    folder: Path,
    *,
    scene: str | None = None,
    cameras: Sequence[InlineCamera] | None = None,
    area: Area | None = None,
    left_handed_world: bool = False,
) -> Generator[FrameAnswer, None, None]:
    """Opens a session, streams the folder through it yielding the tracks after each timestep,
    and closes it at the end, also when the caller stops early or a request fails.

    The session is for a configured `scene` by name, or for inline `cameras` and `area`; with
    neither, for the folder's own calibration (`scene.toml` and `calibrations/`), as
    `mcmot replay` opens one.
    """
    if scene is None and cameras is None:
        own = dataset_session(folder)
        cameras, area, left_handed_world = own.cameras, own.area, own.left_handed_world
    with client.open_session(
        scene, cameras=cameras, area=area, left_handed_world=left_handed_world
    ) as session:
        yield from stream_session(client, session, folder)
