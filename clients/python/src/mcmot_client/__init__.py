"""A typed client of the mcmot tracking service (`mcmot serve`, api/openapi.yaml)."""

from .client import Client
from .dataset import DatasetSession, dataset_session
from .errors import ApiError, FolderError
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
    "Readiness",
    "SceneInfo",
    "SessionInfo",
    "TimestepEvent",
    "Timings",
    "Track",
    "TrackState",
    "dataset_session",
    "folder_timesteps",
    "stream_folder",
    "stream_session",
]
