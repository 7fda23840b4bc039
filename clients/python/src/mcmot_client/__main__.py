"""`python -m mcmot_client stream URL FOLDER [--scene NAME]`: streams a folder of frames through
a server and prints the active tracks after each timestep, as CSV rows in the columns of
`tracks_bev.csv` (frame, id, x, y, height, radius, score) or as JSON lines of whole answers."""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
from collections.abc import Sequence
from pathlib import Path

import httpx

from .client import Client
from .errors import ApiError, FolderError
from .folder import stream_folder

CSV_HEADER = "frame,id,x,y,height,radius,score"


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m mcmot_client")
    commands = parser.add_subparsers(dest="command", required=True)
    stream = commands.add_parser("stream", help="stream a folder of frames, print the tracks")
    stream.add_argument("url", help="the server, e.g. http://127.0.0.1:8080")
    stream.add_argument(
        "folder", type=Path, help="a dataset: Image_subsets/C1/00000000.png, ..."
    )
    stream.add_argument(
        "--scene",
        help="a configured scene's name (GET /v1/scenes); default: the folder's own "
        "scene.toml and calibrations/, sent inline",
    )
    stream.add_argument(
        "--token",
        default=os.environ.get("MCMOT_TOKEN"),
        help="bearer token (default: $MCMOT_TOKEN)",
    )
    stream.add_argument("--format", choices=["csv", "jsonl"], default="csv")
    return parser


def _stream(args: argparse.Namespace) -> None:
    with Client(args.url, token=args.token) as client:
        answers = stream_folder(client, args.folder, scene=args.scene)
        for index, answer in enumerate(answers):
            if args.format == "csv" and index == 0:
                # Only once the session is open and answering, so a refusal prints no header.
                print(CSV_HEADER)
            if args.format == "jsonl":
                print(json.dumps(dataclasses.asdict(answer)), flush=True)
                continue
            for track in answer.reported_tracks:
                c = track.cylinder
                values = (answer.timestep, track.track_id, c.x, c.y, c.height, c.radius)
                print(",".join(map(str, (*values, track.score))))
            sys.stdout.flush()


def main(argv: Sequence[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        _stream(args)
    except (ApiError, FolderError) as error:
        print(f"mcmot_client: {error}", file=sys.stderr)
        return 1
    except httpx.TransportError as error:
        print(f"mcmot_client: {args.url}: {error}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
