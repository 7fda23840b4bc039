"""Streaming one video per camera (files or RTSP URLs) through a session.

Each source is opened with PyAV (`av.open`, the same call for a file and an `rtsp://` URL) and
its first video stream decoded lazily. The frames are paired across cameras by presentation
time (`video_pairing.pair_frames`: timesteps at `t0 + k / fps`, each camera's nearest frame
within the tolerance, a camera without one left out), JPEG-encoded at the video's resolution
and posted as timestep `k` with `timestamp` the timestep's time in seconds on the video clock.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Generator, Iterator, Mapping, Sequence
from fractions import Fraction
from typing import TextIO

import av
import av.container
from av.video.codeccontext import VideoCodecContext

from .client import Client
from .errors import VideoError
from .models import Area, FrameAnswer, InlineCamera, SessionInfo
from .video_pairing import PairedTimestep, PairingError, TimedFrame, pair_frames

# The bundled model's tracker was tuned on WILDTRACK's annotated rate: a timestep every 0.5 s.
DEFAULT_FPS = 2.0
# ffmpeg's `-q:v` for the JPEG of each frame: 2 (of 2 to 31, lower is better) is near lossless.
JPEG_QSCALE = 2
JPEG_PIXEL_FORMAT = "yuvj420p"
JPEG_TIME_BASE = Fraction(1, 25)
# How long a source may send nothing (a network stream) before it is an error, seconds.
OPEN_TIMEOUT_S = 30.0


class VideoSource:
    """One camera's video: a file path or a URL that FFmpeg opens (rtsp://, http://, ...).

    A source that sends nothing for `timeout_s` (opening it, or between frames) is an error.
    """

    def __init__(self, camera: str, source: str, *, timeout_s: float = OPEN_TIMEOUT_S) -> None:
        self.camera = camera
        self.source = source
        try:
            self._container: av.container.InputContainer = av.open(source, timeout=timeout_s)
        except av.FFmpegError as error:
            raise VideoError(f"camera {camera}: cannot open {source}: {error}") from error
        if not self._container.streams.video:
            self._container.close()
            raise VideoError(f"camera {camera}: {source} has no video stream")
        self._stream = self._container.streams.video[0]
        self._stream.thread_type = "AUTO"

    @property
    def end_time(self) -> float | None:
        """The presentation time the video ends at, seconds; None when unknown (a live
        stream)."""
        stream = self._stream
        if stream.duration is not None and stream.time_base is not None:
            begin = stream.start_time or 0
            return float((begin + stream.duration) * stream.time_base)
        if self._container.duration is not None:
            begin = self._container.start_time or 0
            return (begin + self._container.duration) / av.time_base
        return None

    def frames(self) -> Iterator[TimedFrame[av.VideoFrame]]:
        """The decoded frames in presentation order with their times in seconds."""
        try:
            for frame in self._container.decode(self._stream):
                if frame.time is None:
                    raise VideoError(
                        f"camera {self.camera}: {self.source}: a frame without a presentation "
                        "time"
                    )
                yield TimedFrame(frame.time, frame)
        except av.FFmpegError as error:
            raise VideoError(f"camera {self.camera}: {self.source}: {error}") from error

    def close(self) -> None:
        self._container.close()


class JpegEncoder:
    """JPEG-encodes decoded frames at their own size (FFmpeg's mjpeg encoder)."""

    def __init__(self, qscale: int = JPEG_QSCALE) -> None:
        self._qscale = qscale
        self._context: VideoCodecContext | None = None
        # The encoder wants increasing pts in its own time base: they count its frames.
        self._count = 0

    def _open(self, width: int, height: int) -> VideoCodecContext:
        context = self._context
        if context is None or (context.width, context.height) != (width, height):
            context = VideoCodecContext.create("mjpeg", "w")
            context.width, context.height = width, height
            context.pix_fmt = JPEG_PIXEL_FORMAT
            context.time_base = JPEG_TIME_BASE
            # A fixed quantizer: no rate control between the frames.
            context.qmin = context.qmax = self._qscale
            self._context = context
        return context

    def encode(self, frame: av.VideoFrame) -> bytes:
        context = self._open(frame.width, frame.height)
        picture = frame.reformat(format=JPEG_PIXEL_FORMAT)
        picture.pts, picture.time_base = self._count, JPEG_TIME_BASE
        self._count += 1
        return b"".join(bytes(packet) for packet in context.encode(picture))


class Progress:
    """A one-line progress bar on a terminal (stderr by default); silent elsewhere."""

    WIDTH = 30
    EVERY_S = 0.2

    def __init__(
        self,
        label: str,
        total: int | None,
        *,
        stream: TextIO | None = None,
        enabled: bool | None = None,
    ) -> None:
        self._label = label
        self.total = total
        self._stream = sys.stderr if stream is None else stream
        self._enabled = self._stream.isatty() if enabled is None else enabled
        self._started = time.monotonic()
        self._shown = -math.inf
        self.done = 0

    def line(self) -> str:
        elapsed = max(time.monotonic() - self._started, 1e-9)
        rate = f"{self.done / elapsed:.1f} timesteps/s"
        if not self.total:
            return f"{self._label} {self.done} {rate}"
        fraction = min(self.done / self.total, 1.0)
        filled = round(fraction * self.WIDTH)
        bar = "#" * filled + "-" * (self.WIDTH - filled)
        return f"{self._label} [{bar}] {self.done}/{self.total} {fraction:4.0%} {rate}"

    def advance(self, steps: int = 1) -> None:
        self.done += steps
        now = time.monotonic()
        if self._enabled and now - self._shown >= self.EVERY_S:
            self._shown = now
            self._stream.write("\r" + self.line())
            self._stream.flush()

    def close(self) -> None:
        if self._enabled:
            self._stream.write("\r" + self.line() + "\n")
            self._stream.flush()


def parse_camera_sources(specs: Sequence[str]) -> dict[str, str]:
    """`["C1=a.mp4", "C2=rtsp://host/x"]` as `{"C1": "a.mp4", "C2": "rtsp://host/x"}`."""
    sources: dict[str, str] = {}
    for spec in specs:
        camera, sep, source = spec.partition("=")
        if not sep or not camera or not source:
            raise VideoError(f"--camera {spec!r}: expected CAMERA=FILE_OR_URL, e.g. C1=c1.mp4")
        if camera in sources:
            raise VideoError(f"--camera {camera} is given twice")
        sources[camera] = source
    if not sources:
        raise VideoError("no --camera CAMERA=FILE_OR_URL given")
    return sources


def estimated_timesteps(
    sources: Sequence[VideoSource], starts: Sequence[float], fps: float
) -> int | None:
    """How many timesteps the videos span, from their first frames to their ends; None for
    a live stream."""
    ends = [source.end_time for source in sources]
    if not starts or any(end is None for end in ends):
        return None
    last = max(end for end in ends if end is not None)
    return max(1, math.ceil((last - min(starts)) * fps - 1e-6))


def stream_video_session(
    client: Client,
    session: SessionInfo,
    sources: Mapping[str, str],
    *,
    fps: float = DEFAULT_FPS,
    tolerance: float | None = None,
    progress: Progress | None = None,
) -> Generator[FrameAnswer, None, None]:
    """Posts the videos' paired timesteps to an open session (see the module's description),
    yielding each answer; the session stays open. `sources` maps camera ids of the session to
    files or URLs; a session camera without one is left out of every timestep."""
    unknown = [camera for camera in sources if camera not in session.camera_ids]
    if unknown:
        raise VideoError(
            f"camera {unknown[0]} is not a camera of the session "
            f"({', '.join(session.camera_ids)})"
        )
    opened: list[VideoSource] = []
    try:
        # In the session's camera order, which the posted parts follow.
        for camera in session.camera_ids:
            if camera in sources:
                opened.append(VideoSource(camera, sources[camera]))
        streams = {source.camera: source.frames() for source in opened}
        first: dict[str, TimedFrame[av.VideoFrame]] = {}
        for camera, frames in streams.items():
            head = next(frames, None)
            if head is None:
                raise VideoError(f"camera {camera}: {sources[camera]} has no frames")
            first[camera] = head
        if progress is not None:
            starts = [frame.time for frame in first.values()]
            progress.total = estimated_timesteps(opened, starts, fps)
        encoders = {camera: JpegEncoder() for camera in streams}
        paired = pair_frames(
            {camera: _chain(first[camera], frames) for camera, frames in streams.items()},
            fps,
            tolerance=tolerance,
        )
        try:
            for step in paired:
                yield _post(client, session, step, encoders)
                if progress is not None:
                    # Timesteps without any camera are skipped, but count as done.
                    progress.advance(step.index + 1 - progress.done)
        except PairingError as error:
            raise VideoError(str(error)) from error
    finally:
        for source in opened:
            source.close()
        if progress is not None:
            progress.close()


def _chain(
    head: TimedFrame[av.VideoFrame], rest: Iterator[TimedFrame[av.VideoFrame]]
) -> Iterator[TimedFrame[av.VideoFrame]]:
    yield head
    yield from rest


def _post(
    client: Client,
    session: SessionInfo,
    step: PairedTimestep[av.VideoFrame],
    encoders: Mapping[str, JpegEncoder],
) -> FrameAnswer:
    images = {camera: encoders[camera].encode(timed.frame) for camera, timed in step.frames.items()}
    return client.post_frames(session.session_id, step.index, images, timestamp=step.time)


def stream_video(
    client: Client,
    sources: Mapping[str, str],
    *,
    fps: float = DEFAULT_FPS,
    tolerance: float | None = None,
    scene: str | None = None,
    cameras: Sequence[InlineCamera] | None = None,
    area: Area | None = None,
    left_handed_world: bool = False,
    progress: Progress | None = None,
) -> Generator[FrameAnswer, None, None]:
    """Opens a session (a configured `scene` by name, or inline `cameras` and `area`), streams
    the videos through it yielding the tracks after each timestep, and closes it at the end,
    also when the caller stops early or a request fails."""
    if (scene is None) == (cameras is None):
        raise VideoError("a session needs a scene name or inline cameras, not both")
    with client.open_session(
        scene, cameras=cameras, area=area, left_handed_world=left_handed_world
    ) as session:
        yield from stream_video_session(
            client, session, sources, fps=fps, tolerance=tolerance, progress=progress
        )
