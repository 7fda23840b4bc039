"""A blocking client of `mcmot serve` (api/openapi.yaml), one method per endpoint."""

from __future__ import annotations

import json
import time
from collections.abc import Generator, Iterator, Mapping, Sequence
from contextlib import contextmanager
from types import TracebackType
from typing import Any
from urllib.parse import quote

import httpx

from .errors import ApiError
from .models import (
    Area,
    FrameAnswer,
    Health,
    InlineCamera,
    JsonObject,
    Readiness,
    SceneInfo,
    SessionInfo,
    TimestepEvent,
    TrackState,
)

# The server answers 503 with Retry-After while its model queue is full or its decoders are
# busy; a timestep is posted again this often before the error is raised.
DEFAULT_BUSY_RETRIES = 100
# A model step on a CPU takes a fraction of a second, but a loaded server queues many.
DEFAULT_TIMEOUT_S = 120.0
# The server's name of its event stream's events.
TIMESTEP_EVENT = "timestep"


def _image_type(data: bytes) -> tuple[str, str]:
    """The file extension and media type of an encoded image, from its first bytes."""
    if data.startswith(b"\x89PNG\r\n\x1a\n"):
        return "png", "image/png"
    if data.startswith(b"\xff\xd8"):
        return "jpg", "image/jpeg"
    # The server names the camera whose part is neither JPEG nor PNG.
    return "bin", "application/octet-stream"


class Client:
    """Talks to one server. `token` is sent as `Authorization: Bearer <token>`.

    Every refused request raises `ApiError`; a server that cannot be reached raises httpx's
    own `httpx.TransportError`. Use it as a context manager, or call `close()`.
    """

    def __init__(
        self,
        base_url: str,
        *,
        token: str | None = None,
        timeout_s: float = DEFAULT_TIMEOUT_S,
        busy_retries: int = DEFAULT_BUSY_RETRIES,
        transport: httpx.BaseTransport | None = None,
    ) -> None:
        headers = {"Authorization": f"Bearer {token}"} if token is not None else {}
        self._http = httpx.Client(
            base_url=base_url.rstrip("/"),
            headers=headers,
            timeout=timeout_s,
            transport=transport,
        )
        self._busy_retries = busy_retries

    def __enter__(self) -> Client:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.close()

    def close(self) -> None:
        self._http.close()

    @property
    def base_url(self) -> str:
        return str(self._http.base_url).rstrip("/")

    def health(self) -> Health:
        """`GET /healthz`: the process is up and its model worker runs (ApiError 503 if not)."""
        return Health.from_json(self._json("GET", "/healthz"))

    def readiness(self) -> Readiness:
        """`GET /readyz`: the model is loaded and the server is not draining (ApiError 503)."""
        return Readiness.from_json(self._json("GET", "/readyz"))

    def list_scenes(self) -> list[SceneInfo]:
        return [SceneInfo.from_json(s) for s in self._json("GET", "/v1/scenes")["scenes"]]

    def create_session(
        self,
        scene: str | None = None,
        *,
        cameras: Sequence[InlineCamera] | None = None,
        area: Area | None = None,
        left_handed_world: bool = False,
        viewer_frames: bool = False,
        session_id: str | None = None,
    ) -> SessionInfo:
        """Opens a session for a configured scene by name, or for inline `cameras` and `area`.

        `viewer_frames` asks for each timestep's camera frames, downscaled, in its events
        (422 `viewer_frames_disabled` unless the server allows it). `session_id` chooses the
        session's id (1 to 64 of `[A-Za-z0-9_-]`, unique within the token; 409 if open);
        without it the server makes one.
        """
        body: JsonObject = {"left_handed_world": left_handed_world, "viewer_frames": viewer_frames}
        if session_id is not None:
            body["session_id"] = session_id
        if scene is not None:
            body["scene"] = scene
        if cameras is not None:
            body["cameras"] = [c.to_json() for c in cameras]
        if area is not None:
            body["area"] = area.to_json()
        return SessionInfo.from_json(self._json("POST", "/v1/sessions", json=body))

    @contextmanager
    def open_session(
        self,
        scene: str | None = None,
        *,
        cameras: Sequence[InlineCamera] | None = None,
        area: Area | None = None,
        left_handed_world: bool = False,
        session_id: str | None = None,
    ) -> Iterator[SessionInfo]:
        """`create_session`, closed again when the block ends, also when it stops early or a
        request fails; a session the server already closed (404) is no error."""
        session = self.create_session(
            scene,
            cameras=cameras,
            area=area,
            left_handed_world=left_handed_world,
            session_id=session_id,
        )
        try:
            yield session
        finally:
            try:
                self.delete_session(session.session_id)
            except ApiError as error:
                # The server closes a session itself when its worker fails on it.
                if error.status != 404:
                    raise

    def list_sessions(self) -> list[SessionInfo]:
        sessions = self._json("GET", "/v1/sessions")["sessions"]
        return [SessionInfo.from_json(s) for s in sessions]

    def get_session(self, session_id: str) -> SessionInfo:
        return SessionInfo.from_json(self._json("GET", _session_path(session_id)))

    def delete_session(self, session_id: str) -> None:
        self._send("DELETE", _session_path(session_id))

    def get_tracks(self, session_id: str) -> TrackState:
        """The live tracks (active, predicted and inactive) as of the session's last timestep."""
        return TrackState.from_json(self._json("GET", _session_path(session_id) + "/tracks"))

    def get_snapshot(self, session_id: str) -> bytes:
        """The session's whole state, opaque, for `restore_session` on a server of this model."""
        return self._send("GET", _session_path(session_id) + "/snapshot").content

    def restore_session(self, snapshot: bytes) -> SessionInfo:
        """Recreates a session from its snapshot, under its own id (409 if open here)."""
        headers = {"Content-Type": "application/octet-stream"}
        answer = self._json("POST", "/v1/sessions/restore", content=snapshot, headers=headers)
        return SessionInfo.from_json(answer)

    def events(self, session_id: str) -> Generator[TimestepEvent, None, None]:
        """The session live (`GET .../events`, Server-Sent Events): first its state now, then
        one event per answered timestep, until the session closes or the caller stops.

        A refusal raises `ApiError` at the first `next()`; between events the read waits as
        long as the stream stays open (the server sends keep-alives).
        """
        path = _session_path(session_id) + "/events"
        timeout = httpx.Timeout(self._http.timeout.connect, read=None)
        with self._http.stream("GET", path, timeout=timeout) as response:
            if response.is_error:
                response.read()
                raise ApiError.from_response(response)
            name, data = "", []
            for line in response.iter_lines():
                if line.startswith(":"):
                    continue
                if line:
                    key, _, value = line.partition(":")
                    value = value.removeprefix(" ")
                    if key == "event":
                        name = value
                    elif key == "data":
                        data.append(value)
                    continue
                if name == TIMESTEP_EVENT and data:
                    yield TimestepEvent.from_json(json.loads("\n".join(data)))
                name, data = "", []

    def post_frames(
        self,
        session_id: str,
        timestep: int,
        images: Mapping[str, bytes],
        *,
        timestamp: float | None = None,
    ) -> FrameAnswer:
        """Posts one timestep: an encoded JPEG or PNG per camera id of the session.

        `timestep` must be greater than the session's last one (ApiError 409 otherwise).
        While the server is busy (503 with Retry-After) it waits and posts again.
        """
        data = {"timestep": str(timestep)}
        if timestamp is not None:
            data["timestamp"] = repr(timestamp)
        files = {}
        for camera, image in images.items():
            extension, media_type = _image_type(image)
            files[camera] = (f"{camera}.{extension}", image, media_type)
        path = _session_path(session_id) + "/frames"
        retries_left = self._busy_retries
        while True:
            response = self._http.request("POST", path, data=data, files=files)
            retry_after = response.headers.get("Retry-After")
            if response.status_code != 503 or retry_after is None or retries_left == 0:
                return FrameAnswer.from_json(_checked(response).json())
            retries_left -= 1
            time.sleep(float(retry_after))

    def _send(self, method: str, path: str, **kwargs: Any) -> httpx.Response:
        return _checked(self._http.request(method, path, **kwargs))

    def _json(self, method: str, path: str, **kwargs: Any) -> JsonObject:
        response = self._send(method, path, **kwargs)
        body = response.json()
        if not isinstance(body, dict):
            raise ApiError(response.status_code, "unexpected_answer", response.text, None)
        return body


def _session_path(session_id: str) -> str:
    return "/v1/sessions/" + quote(session_id, safe="")


def _checked(response: httpx.Response) -> httpx.Response:
    if response.is_error:
        raise ApiError.from_response(response)
    return response
