"""Drives `mcmot serve` through the client openapi-python-client generated from
api/openapi.yaml (tests/openapi_client.rs generates it, starts the server and runs this).

Opens a session for a configured scene, posts one timestep with each camera's image as a file
part, and reads the tracks back. Prints `{"session_id", "answer", "tracks"}` as JSON, the
answers as the generated models write them back (`to_dict()`); any refusal fails.
"""

from __future__ import annotations

import argparse
import importlib
import io
import json
import sys
from pathlib import Path
from typing import Any, TypeVar

T = TypeVar("T")


def expect(kind: type[T], parsed: Any) -> T:
    """The parsed answer, which must be `kind`: the generated client parses refusals as
    `Error`."""
    if not isinstance(parsed, kind):
        raise SystemExit(f"expected a {kind.__name__}, got {parsed!r}")
    return parsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--client-dir", type=Path, required=True, help="holds the package")
    parser.add_argument("--package", required=True, help="the generated package's name")
    parser.add_argument("--url", required=True)
    parser.add_argument("--token", required=True)
    parser.add_argument("--scene", required=True)
    parser.add_argument("--timestep", type=int, required=True)
    parser.add_argument("--image", action="append", required=True, metavar="CAMERA=PNG")
    args = parser.parse_args()
    sys.path.insert(0, str(args.client_dir))

    def module(name: str) -> Any:
        return importlib.import_module(f"{args.package}{name}")

    package, models, types = module(""), module(".models"), module(".types")
    create_session = module(".api.default.create_session")
    post_frames = module(".api.default.post_frames")
    get_tracks = module(".api.default.get_tracks")

    with package.AuthenticatedClient(
        base_url=args.url, token=args.token, raise_on_unexpected_status=True
    ) as client:
        session = expect(
            models.SessionInfo,
            create_session.sync(client=client, body={"scene": args.scene}),
        )
        body = models.PostFramesBody(timestep=args.timestep)
        for image in args.image:
            camera, path = image.split("=", 1)
            body[camera] = types.File(
                payload=io.BytesIO(Path(path).read_bytes()),
                file_name=Path(path).name,
                mime_type="image/png",
            )
        answer = expect(
            models.FrameAnswer,
            post_frames.sync(session.session_id, client=client, body=body),
        )
        tracks = expect(models.TrackState, get_tracks.sync(session.session_id, client=client))
    json.dump(
        {
            "session_id": session.session_id,
            "answer": answer.to_dict(),
            "tracks": tracks.to_dict(),
        },
        sys.stdout,
    )


if __name__ == "__main__":
    main()
