"""`python -m mcmot_client stream URL FOLDER [--scene NAME]`: streams a folder of frames through
a server and prints the active tracks after each timestep, as CSV rows in the columns of
`tracks_bev.csv` (frame, id, x, y, height, radius, score) or as JSON lines of whole answers.

`python -m mcmot_client stream-video URL (--scene NAME | --data DATASET) --camera C1=a.mp4
--camera C2=rtsp://... [--fps F]`: the same for one video per camera, its frames paired by
presentation time (`frame` is the timestep posted)."""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import os
import sys
from collections.abc import Generator, Iterable, Sequence
from pathlib import Path

import httpx

from .client import Client
from .dataset import dataset_session
from .errors import ApiError, FolderError, VideoError
from .folder import stream_folder
from .models import FrameAnswer
from .video import DEFAULT_FPS, Progress, parse_camera_sources, stream_video

CSV_HEADER = "frame,id,x,y,height,radius,score"


def _url_argument(command: argparse.ArgumentParser) -> None:
    command.add_argument("url", help="the server, e.g. http://127.0.0.1:8080")


def _token_and_format(command: argparse.ArgumentParser) -> None:
    command.add_argument(
        "--token",
        default=os.environ.get("MCMOT_TOKEN"),
        help="bearer token (default: $MCMOT_TOKEN)",
    )
    command.add_argument("--format", choices=["csv", "jsonl"], default="csv")


def _seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError as error:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from error
    if not (value >= 0 and value != float("inf")):
        raise argparse.ArgumentTypeError(f"not a non-negative number of seconds: {text!r}")
    return value


def _positive_rate(text: str) -> float:
    value = _seconds(text)
    if value == 0:
        raise argparse.ArgumentTypeError("the rate must be above 0")
    return value


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m mcmot_client")
    commands = parser.add_subparsers(dest="command", required=True)
    stream = commands.add_parser("stream", help="stream a folder of frames, print the tracks")
    _url_argument(stream)
    stream.add_argument(
        "folder", type=Path, help="a dataset: Image_subsets/C1/00000000.png, ..."
    )
    stream.add_argument(
        "--scene",
        help="a configured scene's name (GET /v1/scenes); default: the folder's own "
        "scene.toml and calibrations/, sent inline",
    )
    _token_and_format(stream)

    video = commands.add_parser(
        "stream-video",
        help="stream one video per camera (files or RTSP URLs), print the tracks",
        description="Pairs the cameras' frames by presentation time at --fps timesteps a "
        "second (each camera's nearest frame within --tolerance of the timestep's time, a "
        "camera without one left out), posts them and prints the tracks; `frame` is the "
        "timestep posted.",
    )
    _url_argument(video)
    session = video.add_mutually_exclusive_group(required=True)
    session.add_argument("--scene", help="a configured scene's name (GET /v1/scenes)")
    session.add_argument(
        "--data",
        type=Path,
        help="a dataset whose scene.toml and calibrations/ are sent inline as the cameras",
    )
    video.add_argument(
        "--camera",
        action="append",
        default=[],
        metavar="ID=SOURCE",
        help="a camera id and its video: a file or a URL FFmpeg opens (rtsp://...); "
        "once per camera",
    )
    video.add_argument(
        "--fps",
        type=_positive_rate,
        default=DEFAULT_FPS,
        help=f"timesteps a second on the video clock (default {DEFAULT_FPS:g}, WILDTRACK's "
        "annotated rate, which the bundled model was tuned on)",
    )
    video.add_argument(
        "--tolerance",
        type=_seconds,
        help="how far, in seconds, a frame may be from a timestep's time to be paired with "
        "it (default half a period, 0.5 / fps)",
    )
    video.add_argument(
        "--no-progress", action="store_true", help="no progress bar on stderr's terminal"
    )
    _token_and_format(video)
    return parser


def _print(answers: Generator[FrameAnswer, None, None], output_format: str) -> None:
    # Closed here, while its client is open, also when printing fails: it closes its session.
    with contextlib.closing(answers):
        _print_rows(answers, output_format)


def _print_rows(answers: Iterable[FrameAnswer], output_format: str) -> None:
    for index, answer in enumerate(answers):
        if output_format == "csv" and index == 0:
            # Only once the session is open and answering, so a refusal prints no header.
            print(CSV_HEADER)
        if output_format == "jsonl":
            print(json.dumps(dataclasses.asdict(answer)), flush=True)
            continue
        for track in answer.reported_tracks:
            c = track.cylinder
            values = (answer.timestep, track.track_id, c.x, c.y, c.height, c.radius)
            print(",".join(map(str, (*values, track.score))))
        sys.stdout.flush()


def _stream(args: argparse.Namespace) -> None:
    with Client(args.url, token=args.token) as client:
        _print(stream_folder(client, args.folder, scene=args.scene), args.format)


def _stream_video(args: argparse.Namespace) -> None:
    sources = parse_camera_sources(args.camera)
    progress = Progress("stream-video", None, enabled=False if args.no_progress else None)
    with Client(args.url, token=args.token) as client:
        if args.data is not None:
            own = dataset_session(args.data)
            answers = stream_video(
                client,
                sources,
                fps=args.fps,
                tolerance=args.tolerance,
                cameras=own.cameras,
                area=own.area,
                left_handed_world=own.left_handed_world,
                progress=progress,
            )
        else:
            answers = stream_video(
                client,
                sources,
                fps=args.fps,
                tolerance=args.tolerance,
                scene=args.scene,
                progress=progress,
            )
        _print(answers, args.format)


def main(argv: Sequence[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        if args.command == "stream-video":
            _stream_video(args)
        else:
            _stream(args)
    except (ApiError, FolderError, VideoError) as error:
        print(f"mcmot_client: {error}", file=sys.stderr)
        return 1
    except httpx.TransportError as error:
        print(f"mcmot_client: {args.url}: {error}", file=sys.stderr)
        return 1
    except BrokenPipeError:
        # The reader stopped reading (`| head`); the session is closed. Python's own flush of
        # stdout at exit would fail again: it goes to /dev/null instead.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
