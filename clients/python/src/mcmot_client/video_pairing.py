"""Pairing the frames of several cameras' videos by presentation time, at a target rate.

Every camera's frames come with their presentation times in seconds on one clock shared by
all cameras (each stream's pts times its time_base, as given: a camera that starts later has
later times). The timesteps are the times `t0 + k / fps` for k = 0, 1, 2, …, where `t0` is
the earliest first frame time of any camera (or a start given by the caller). At each
timestep every camera contributes its frame nearest to that time (the earlier one on a tie)
if that frame is within the tolerance of it (default: half a period, `0.5 / fps`); a camera
with no frame that close is left out of the timestep, and a timestep that no camera has a
frame for is skipped (its k is never yielded). The last timestep is the last one any camera
has a frame for.

The pairing streams: it reads each camera's frames lazily and holds only the frames within
the tolerance of the current timestep, plus one, per camera. It is pure (no decoding, no
I/O), so the frames can be anything: decoded video frames or, in tests, plain labels.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from typing import Generic, TypeVar

Frame = TypeVar("Frame")

# Presentation times are binary fractions of a rational time base; comparisons against the
# tolerance allow for their rounding.
TIME_EPSILON_S = 1e-9


class PairingError(ValueError):
    """Frames that cannot be paired: a rate or tolerance that is not a positive number, or a
    camera whose frame times are not finite or go back in time. The message names it."""


@dataclass(frozen=True)
class TimedFrame(Generic[Frame]):
    """One decoded frame and its presentation time in seconds."""

    time: float
    frame: Frame


@dataclass(frozen=True)
class PairedTimestep(Generic[Frame]):
    """One timestep: its number k, its target time `t0 + k / fps` and, for each camera that
    has a frame within the tolerance of that time, that frame (cameras in the order given)."""

    index: int
    time: float
    frames: dict[str, TimedFrame[Frame]]


class _Camera(Generic[Frame]):
    """One camera's frames, read ahead no further than needed."""

    def __init__(self, camera: str, frames: Iterable[TimedFrame[Frame]]) -> None:
        self.camera = camera
        self._frames = iter(frames)
        self.buffer: deque[TimedFrame[Frame]] = deque()
        self.exhausted = False
        self._last_time = -math.inf

    def _pull(self) -> bool:
        """Reads one more frame into the buffer; False at the end of the camera's frames."""
        if self.exhausted:
            return False
        try:
            frame = next(self._frames)
        except StopIteration:
            self.exhausted = True
            return False
        if not math.isfinite(frame.time):
            raise PairingError(f"camera {self.camera}: a frame at time {frame.time}")
        if frame.time < self._last_time:
            raise PairingError(
                f"camera {self.camera}: a frame at {frame.time:.6f} s after one at "
                f"{self._last_time:.6f} s; frame times must not go back"
            )
        self._last_time = frame.time
        self.buffer.append(frame)
        return True

    def first_time(self) -> float | None:
        """The time of the next frame not yet paired past, reading it if need be."""
        if not self.buffer:
            self._pull()
        return self.buffer[0].time if self.buffer else None

    def nearest(self, time: float, tolerance: float) -> TimedFrame[Frame] | None:
        """The frame nearest to `time` within `tolerance`, dropping the frames too early for
        this timestep and any later one."""
        while not self.buffer or self.buffer[-1].time <= time + tolerance + TIME_EPSILON_S:
            if not self._pull():
                break
        while self.buffer and self.buffer[0].time < time - tolerance - TIME_EPSILON_S:
            self.buffer.popleft()
        best: TimedFrame[Frame] | None = None
        for frame in self.buffer:
            if frame.time > time + tolerance + TIME_EPSILON_S:
                break
            if best is None or abs(frame.time - time) < abs(best.time - time):
                best = frame
        return best


def default_tolerance(fps: float) -> float:
    """Half a period of the target rate, in seconds."""
    return 0.5 / fps


def pair_frames(
    cameras: Mapping[str, Iterable[TimedFrame[Frame]]],
    fps: float,
    *,
    tolerance: float | None = None,
    start: float | None = None,
) -> Iterator[PairedTimestep[Frame]]:
    """The timesteps of `cameras`' frames at `fps` timesteps a second, in order (see the
    module's description). Each camera's frames must come in presentation order.

    `tolerance` (seconds, default half a period) is how far from a timestep's time a frame
    may be to be paired with it; `start` is t0 (default: the earliest first frame time).
    """
    if not (math.isfinite(fps) and fps > 0):
        raise PairingError(f"the rate must be a positive number of timesteps a second: {fps}")
    tolerance = default_tolerance(fps) if tolerance is None else tolerance
    if not (math.isfinite(tolerance) and tolerance >= 0):
        raise PairingError(f"the tolerance must be a non-negative number of seconds: {tolerance}")
    streams = [_Camera(camera, frames) for camera, frames in cameras.items()]
    if start is None:
        firsts = [t for t in (s.first_time() for s in streams) if t is not None]
        if not firsts:
            return
        start = min(firsts)
    elif not math.isfinite(start):
        raise PairingError(f"the start must be a finite time in seconds: {start}")
    index = 0
    while True:
        time = start + index / fps
        frames = {}
        for stream in streams:
            frame = stream.nearest(time, tolerance)
            if frame is not None:
                frames[stream.camera] = frame
        if frames:
            yield PairedTimestep(index=index, time=time, frames=frames)
            index += 1
            continue
        # No camera has a frame near this time: go on at the first timestep whose window
        # holds the earliest frame still to come, or stop when there is none.
        pending = [t for t in (s.first_time() for s in streams) if t is not None]
        if not pending:
            return
        index = max(index + 1, math.ceil((min(pending) - tolerance - start) * fps - 1e-6))
