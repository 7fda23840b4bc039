"""A typed client of the mcmot tracking service (`mcmot serve`, api/openapi.yaml)."""

from .client import Client
from .dataset import DatasetSession, dataset_session
from .errors import ApiError, FolderError, VideoError
from .folder import FolderTimestep, folder_timesteps, stream_folder, stream_session
from .models import (
    Area,
    CameraBox,
    CameraFrame,
    CameraInfo,
    Cylinder,
    FrameAnswer,
    Health,
    InlineCamera,
    Readiness,
    SceneInfo,
    SessionInfo,
    TimestepEvent,
    Timings,
    Track,
    TrackState,
)
from .video import Progress, VideoSource, stream_video, stream_video_session
from .video_pairing import PairedTimestep, PairingError, TimedFrame, pair_frames

__all__ = [
    "ApiError",
    "Area",
    "CameraBox",
    "CameraFrame",
    "CameraInfo",
    "Client",
    "Cylinder",
    "DatasetSession",
    "FolderError",
    "FolderTimestep",
    "FrameAnswer",
    "Health",
    "InlineCamera",
    "PairedTimestep",
    "PairingError",
    "Progress",
    "Readiness",
    "SceneInfo",
    "SessionInfo",
    "TimedFrame",
    "TimestepEvent",
    "Timings",
    "Track",
    "TrackState",
    "VideoError",
    "VideoSource",
    "dataset_session",
    "folder_timesteps",
    "pair_frames",
    "stream_folder",
    "stream_session",
    "stream_video",
    "stream_video_session",
]
