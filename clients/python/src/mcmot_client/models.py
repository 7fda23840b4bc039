"""The service's answers and requests (api/openapi.yaml, `components.schemas`) as dataclasses.

Lengths are metres; boxes are `(x1, y1, x2, y2)` in pixels of the camera's calibrated image.
Each answer type reads itself from the decoded JSON with `from_json`.
"""

from __future__ import annotations

import base64
import math
from dataclasses import dataclass, field
from typing import Any, Literal

JsonObject = dict[str, Any]
TrackStatus = Literal["active", "inactive", "predicted"]
LengthUnit = Literal["m", "cm", "mm"]


def _length_unit(value: object) -> LengthUnit:
    if value == "m":
        return "m"
    if value == "cm":
        return "cm"
    if value == "mm":
        return "mm"
    raise ValueError(f"units {value!r} is not m, cm or mm")


def _track_status(value: object) -> TrackStatus:
    if value == "active":
        return "active"
    if value == "inactive":
        return "inactive"
    if value == "predicted":
        return "predicted"
    raise ValueError(f"track status {value!r} is not active, inactive or predicted")


def _real(value: float) -> float | str:
    """JSON has no NaN or infinity: the spec's spellings let the server name the bad field."""
    if math.isnan(value):
        return "NaN"
    if math.isinf(value):
        return "Infinity" if value > 0 else "-Infinity"
    return value


@dataclass(frozen=True)
class CameraInfo:
    id: str
    width: int
    height: int

    @classmethod
    def from_json(cls, obj: JsonObject) -> CameraInfo:
        return cls(id=str(obj["id"]), width=int(obj["width"]), height=int(obj["height"]))


@dataclass(frozen=True)
class Area:
    """The ground area people walk in, metres."""

    xmin: float
    xmax: float
    ymin: float
    ymax: float

    @classmethod
    def from_json(cls, obj: JsonObject) -> Area:
        return cls(
            xmin=float(obj["xmin"]),
            xmax=float(obj["xmax"]),
            ymin=float(obj["ymin"]),
            ymax=float(obj["ymax"]),
        )

    def to_json(self) -> JsonObject:
        return {"xmin": self.xmin, "xmax": self.xmax, "ymin": self.ymin, "ymax": self.ymax}


@dataclass(frozen=True)
class SceneInfo:
    name: str
    cameras: list[CameraInfo]
    area: Area

    @classmethod
    def from_json(cls, obj: JsonObject) -> SceneInfo:
        return cls(
            name=str(obj["name"]),
            cameras=[CameraInfo.from_json(c) for c in obj["cameras"]],
            area=Area.from_json(obj["area"]),
        )


@dataclass(frozen=True)
class InlineCamera:
    """A calibrated camera sent with `create_session` instead of a configured scene's name.

    `K` is the row-major 3x3 intrinsics for the `width` x `height` image, `distortion` is in
    OpenCV order (k1, k2, p1, p2, k3), `rvec` the Rodrigues vector of the world-to-camera
    rotation and `tvec` the world-to-camera translation in `units`.
    """

    id: str
    width: int
    height: int
    K: list[list[float]]
    distortion: list[float]
    rvec: list[float]
    tvec: list[float]
    units: LengthUnit = "m"

    @classmethod
    def from_json(cls, obj: JsonObject) -> InlineCamera:
        return cls(
            id=str(obj["id"]),
            width=int(obj["width"]),
            height=int(obj["height"]),
            K=[[float(v) for v in row] for row in obj["K"]],
            distortion=[float(v) for v in obj["distortion"]],
            rvec=[float(v) for v in obj["rvec"]],
            tvec=[float(v) for v in obj["tvec"]],
            units=_length_unit(obj.get("units", "m")),
        )

    def to_json(self) -> JsonObject:
        return {
            "id": self.id,
            "width": self.width,
            "height": self.height,
            "K": [[_real(v) for v in row] for row in self.K],
            "distortion": [_real(v) for v in self.distortion],
            "rvec": [_real(v) for v in self.rvec],
            "tvec": [_real(v) for v in self.tvec],
            "units": self.units,
        }


@dataclass(frozen=True)
class SessionInfo:
    session_id: str
    scene: str | None
    cameras: list[CameraInfo]
    created_at: str
    last_timestep: int | None
    frames_processed: int
    idle_timeout_s: int
    area: Area
    # Its events carry camera frames.
    viewer_frames: bool
    # Clients streaming its events now.
    viewers: int

    @classmethod
    def from_json(cls, obj: JsonObject) -> SessionInfo:
        last = obj["last_timestep"]
        scene = obj["scene"]
        return cls(
            session_id=str(obj["session_id"]),
            scene=None if scene is None else str(scene),
            cameras=[CameraInfo.from_json(c) for c in obj["cameras"]],
            created_at=str(obj["created_at"]),
            last_timestep=None if last is None else int(last),
            frames_processed=int(obj["frames_processed"]),
            idle_timeout_s=int(obj["idle_timeout_s"]),
            area=Area.from_json(obj["area"]),
            viewer_frames=bool(obj["viewer_frames"]),
            viewers=int(obj["viewers"]),
        )

    @property
    def camera_ids(self) -> list[str]:
        return [c.id for c in self.cameras]


@dataclass(frozen=True)
class Cylinder:
    """A person standing on the ground, metres; `(x, y)` is the foot centre."""

    x: float
    y: float
    height: float
    radius: float

    @classmethod
    def from_json(cls, obj: JsonObject) -> Cylinder:
        return cls(
            x=float(obj["x"]),
            y=float(obj["y"]),
            height=float(obj["height"]),
            radius=float(obj["radius"]),
        )


@dataclass(frozen=True)
class CameraBox:
    camera: str
    # Clipped to the image; None when the cylinder is behind the camera.
    bbox: tuple[float, float, float, float] | None
    # In front of the camera with at least 25% of the box inside the image.
    visible: bool

    @classmethod
    def from_json(cls, obj: JsonObject) -> CameraBox:
        raw = obj["bbox"]
        bbox = None
        if raw is not None:
            x1, y1, x2, y2 = (float(v) for v in raw)
            bbox = (x1, y1, x2, y2)
        return cls(camera=str(obj["camera"]), bbox=bbox, visible=bool(obj["visible"]))


@dataclass(frozen=True)
class Track:
    track_id: int
    status: TrackStatus
    score: float
    cylinder: Cylinder
    # One per camera of the session, in session order.
    boxes: list[CameraBox]

    @classmethod
    def from_json(cls, obj: JsonObject) -> Track:
        return cls(
            track_id=int(obj["track_id"]),
            status=_track_status(obj["status"]),
            score=float(obj["score"]),
            cylinder=Cylinder.from_json(obj["cylinder"]),
            boxes=[CameraBox.from_json(b) for b in obj["boxes"]],
        )

    def box_in(self, camera: str) -> CameraBox | None:
        return next((b for b in self.boxes if b.camera == camera), None)


@dataclass(frozen=True)
class Timings:
    """Milliseconds spent decoding images, in the model step, and building tracks."""

    decode: float
    model: float
    track: float

    @classmethod
    def from_json(cls, obj: JsonObject) -> Timings:
        return cls(
            decode=float(obj["decode"]), model=float(obj["model"]), track=float(obj["track"])
        )


@dataclass(frozen=True)
class FrameAnswer:
    """The tracks after one posted timestep."""

    timestep: int
    tracks: list[Track]
    timings_ms: Timings
    timestamp: float | None = None
    #: The cameras whose images the timestep had (a timestep may leave some out).
    cameras_used: list[str] = field(default_factory=list)

    @classmethod
    def from_json(cls, obj: JsonObject) -> FrameAnswer:
        timestamp = obj.get("timestamp")
        return cls(
            timestep=int(obj["timestep"]),
            tracks=[Track.from_json(t) for t in obj["tracks"]],
            timings_ms=Timings.from_json(obj["timings_ms"]),
            timestamp=None if timestamp is None else float(timestamp),
            cameras_used=[str(c) for c in obj.get("cameras_used", [])],
        )

    @property
    def active_tracks(self) -> list[Track]:
        return [t for t in self.tracks if t.status == "active"]

    @property
    def reported_tracks(self) -> list[Track]:
        """The tracks mcmot's track files hold: active, and SORT's `predicted` (a confirmed
        track missed this step, at its prediction)."""
        return [t for t in self.tracks if t.status in ("active", "predicted")]


@dataclass(frozen=True)
class TrackState:
    """A session's live tracks (active and inactive) as of its last timestep."""

    session_id: str
    timestep: int | None
    tracks: list[Track]

    @classmethod
    def from_json(cls, obj: JsonObject) -> TrackState:
        timestep = obj["timestep"]
        return cls(
            session_id=str(obj["session_id"]),
            timestep=None if timestep is None else int(timestep),
            tracks=[Track.from_json(t) for t in obj["tracks"]],
        )


@dataclass(frozen=True)
class CameraFrame:
    """A camera's image of the timestep, downscaled; boxes stay in calibration pixels."""

    camera: str
    width: int
    height: int
    jpeg: bytes

    @classmethod
    def from_json(cls, obj: JsonObject) -> CameraFrame:
        return cls(
            camera=str(obj["camera"]),
            width=int(obj["width"]),
            height=int(obj["height"]),
            jpeg=base64.b64decode(str(obj["jpeg_base64"]), validate=True),
        )


@dataclass(frozen=True)
class TimestepEvent:
    """One event of a session's live stream: its tracks after a timestep (`timestep` None only
    in the first event of a session that has answered none), and the camera frames of
    sessions opened with `viewer_frames`."""

    session_id: str
    timestep: int | None
    tracks: list[Track]
    frames: list[CameraFrame]
    timestamp: float | None = None

    @classmethod
    def from_json(cls, obj: JsonObject) -> TimestepEvent:
        timestep = obj["timestep"]
        timestamp = obj.get("timestamp")
        return cls(
            session_id=str(obj["session_id"]),
            timestep=None if timestep is None else int(timestep),
            tracks=[Track.from_json(t) for t in obj["tracks"]],
            frames=[CameraFrame.from_json(f) for f in obj["frames"]],
            timestamp=None if timestamp is None else float(timestamp),
        )


@dataclass(frozen=True)
class Health:
    status: str

    @classmethod
    def from_json(cls, obj: JsonObject) -> Health:
        return cls(status=str(obj["status"]))


@dataclass(frozen=True)
class Readiness:
    status: str
    model: str
    worker_alive: bool

    @classmethod
    def from_json(cls, obj: JsonObject) -> Readiness:
        return cls(
            status=str(obj["status"]),
            model=str(obj["model"]),
            worker_alive=bool(obj["worker_alive"]),
        )
