"""The one exception a request that the server refused raises, the one a folder of frames
that cannot be streamed raises, and the one a video that cannot be streamed raises."""

from __future__ import annotations

import json

import httpx


class ApiError(Exception):
    """A 4xx or 5xx answer, carrying the server's error body `{"error": {code, message, field}}`.

    `field` names the request field, multipart part, path or header at fault (a camera id,
    `timestep`, `cameras[0].K`, ...), or is None. An answer without that body (a proxy in
    between, say) keeps its status, with the code `http_<status>` and the body as message.
    """

    def __init__(self, status: int, code: str, message: str, field: str | None) -> None:
        self.status = status
        self.code = code
        self.message = message
        self.field = field
        where = f" (field {field})" if field is not None else ""
        super().__init__(f"{status} {code}{where}: {message}")

    @classmethod
    def from_response(cls, response: httpx.Response) -> ApiError:
        status = response.status_code
        try:
            error = json.loads(response.content)["error"]
            return cls(
                status=status,
                code=str(error["code"]),
                message=str(error["message"]),
                field=None if error["field"] is None else str(error["field"]),
            )
        except (ValueError, KeyError, TypeError):
            return cls(status=status, code=f"http_{status}", message=response.text, field=None)


class FolderError(ValueError):
    """A dataset folder that cannot be streamed: a camera without an image at some frame, a
    calibration file missing or malformed. The message names the file and what is wrong."""


class VideoError(ValueError):
    """A camera's video that cannot be streamed: a source FFmpeg cannot open or decode, one
    without a video stream or frames, a camera the session lacks, frames that cannot be
    paired. The message names the camera and the source."""
