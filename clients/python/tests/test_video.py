"""Streaming videos without a server: H.264 MP4s written here with PyAV decode with their
presentation times (a late start kept), frames go out as JPEGs at the video's size, and a
session gets one post per paired timestep carrying only the cameras present, with the
timestep's number and time (httpx's mock transport answers)."""

from __future__ import annotations

import io
import re
import tempfile
import unittest
from collections.abc import Sequence
from fractions import Fraction
from pathlib import Path

import av
import httpx

from mcmot_client import Client, SessionInfo, VideoError, VideoSource, stream_video_session
from mcmot_client.video import JpegEncoder, Progress, parse_camera_sources, stream_video

WIDTH, HEIGHT = 64, 48
# Stream time base of the written videos: 0.1 s, so that 0.2 s offsets are exact.
TIME_BASE = Fraction(1, 10)

SESSION = {
    "session_id": "s1",
    "scene": "duo",
    "cameras": [
        {"id": "C1", "width": WIDTH, "height": HEIGHT},
        {"id": "C2", "width": WIDTH, "height": HEIGHT},
    ],
    "created_at": "2026-01-01T00:00:00Z",
    "last_timestep": None,
    "frames_processed": 0,
    "idle_timeout_s": 300,
    "area": {"xmin": 0.0, "xmax": 1.0, "ymin": 0.0, "ymax": 1.0},
    "viewer_frames": False,
    "viewers": 0,
}


def write_video(path: Path, times_s: Sequence[float]) -> None:
    """An H.264 MP4 of `WIDTH`×`HEIGHT` frames presented at `times_s` (multiples of 0.1 s);
    frame i is grey level 20 * i, so a decoded frame tells which one it is."""
    with av.open(str(path), "w") as container:
        stream = container.add_stream("libx264", rate=10)
        stream.width, stream.height, stream.pix_fmt = WIDTH, HEIGHT, "yuv420p"
        stream.time_base = TIME_BASE
        stream.codec_context.time_base = TIME_BASE
        for i, time_s in enumerate(times_s):
            frame = av.VideoFrame(WIDTH, HEIGHT, "gray")
            frame.planes[0].update(bytes([20 * i]) * frame.planes[0].buffer_size)
            frame = frame.reformat(format="yuv420p")
            frame.pts, frame.time_base = round(time_s / TIME_BASE), TIME_BASE
            for packet in stream.encode(frame):
                container.mux(packet)
        for packet in stream.encode():
            container.mux(packet)


def grey_level(frame: av.VideoFrame) -> int:
    plane = frame.reformat(format="gray").planes[0]
    data = bytes(plane)
    return round(sum(data) / len(data))


class VideoSourceTest(unittest.TestCase):
    def setUp(self) -> None:
        self._dir = tempfile.TemporaryDirectory()
        self.root = Path(self._dir.name)

    def tearDown(self) -> None:
        self._dir.cleanup()

    def test_an_h264_file_decodes_in_order_with_its_late_start_kept(self) -> None:
        path = self.root / "late.mp4"
        write_video(path, [0.2, 0.7, 1.2, 1.7])
        source = VideoSource("C2", str(path))
        try:
            frames = list(source.frames())
            end_time = source.end_time
        finally:
            source.close()
        self.assertEqual([round(f.time, 6) for f in frames], [0.2, 0.7, 1.2, 1.7])
        for i, frame in enumerate(frames):
            self.assertAlmostEqual(grey_level(frame.frame), 20 * i, delta=3)
        # The last frame lasts until the end, a frame period after it.
        assert end_time is not None
        self.assertGreater(end_time, 1.7)
        self.assertEqual({(f.frame.width, f.frame.height) for f in frames}, {(WIDTH, HEIGHT)})

    def test_a_source_that_cannot_be_opened_is_named_with_its_camera(self) -> None:
        missing = self.root / "missing.mp4"
        opening = f"camera C1: cannot open {re.escape(str(missing))}"
        with self.assertRaisesRegex(VideoError, opening):
            VideoSource("C1", str(missing))
        text = self.root / "notes.mp4"
        text.write_text("not a video")
        with self.assertRaisesRegex(VideoError, "camera C2: cannot open"):
            VideoSource("C2", str(text))

    def test_frames_are_encoded_as_jpegs_of_the_video_size(self) -> None:
        path = self.root / "c1.mp4"
        write_video(path, [0.0, 0.5, 1.0])
        source = VideoSource("C1", str(path))
        encoder = JpegEncoder()
        try:
            images = [encoder.encode(f.frame) for f in source.frames()]
        finally:
            source.close()
        self.assertEqual(len(images), 3)
        for i, image in enumerate(images):
            self.assertTrue(image.startswith(b"\xff\xd8"), "a JPEG")
            with av.open(io.BytesIO(image), "r", format="image2pipe") as decoded:
                frame = next(decoded.decode(video=0))
            self.assertEqual((frame.width, frame.height), (WIDTH, HEIGHT))
            self.assertAlmostEqual(grey_level(frame), 20 * i, delta=3)

    def test_camera_sources_are_parsed_and_bad_ones_refused(self) -> None:
        self.assertEqual(
            parse_camera_sources(["C1=a.mp4", "C2=rtsp://host:554/x?a=b"]),
            {"C1": "a.mp4", "C2": "rtsp://host:554/x?a=b"},
        )
        with self.assertRaisesRegex(VideoError, "expected CAMERA=FILE_OR_URL"):
            parse_camera_sources(["a.mp4"])
        with self.assertRaisesRegex(VideoError, "C1 is given twice"):
            parse_camera_sources(["C1=a.mp4", "C1=b.mp4"])
        with self.assertRaisesRegex(VideoError, "no --camera"):
            parse_camera_sources([])


class MockServer:
    """Answers session requests as the server would, recording each frames post."""

    def __init__(self) -> None:
        self.posts: list[httpx.Request] = []
        self.deleted = False

    def __call__(self, request: httpx.Request) -> httpx.Response:
        if request.method == "POST" and request.url.path == "/v1/sessions":
            return httpx.Response(201, json=SESSION)
        if request.method == "DELETE":
            self.deleted = True
            return httpx.Response(204)
        self.posts.append(request)
        timestep = int(field(request, "timestep"))
        timestamp = float(field(request, "timestamp"))
        timings = {"decode": 1.0, "model": 2.0, "track": 0.1}
        answer = {"timestep": timestep, "tracks": [], "timings_ms": timings, "timestamp": timestamp}
        return httpx.Response(200, json=answer)


def field(request: httpx.Request, name: str) -> str:
    match = re.search(rf'name="{name}"\r\n\r\n([^\r]*)\r\n'.encode(), request.content)
    assert match is not None, f"no {name} field"
    return match.group(1).decode()


def image_parts(request: httpx.Request) -> list[str]:
    """The cameras whose JPEG parts the request carries, in order."""
    part = rb'name="(\w+)"; filename="\w+\.jpg"\r\nContent-Type: image/jpeg'
    found = re.findall(part, request.content)
    return [c.decode() for c in found]


class StreamVideoTest(unittest.TestCase):
    def setUp(self) -> None:
        self._dir = tempfile.TemporaryDirectory()
        self.root = Path(self._dir.name)

    def tearDown(self) -> None:
        self._dir.cleanup()

    def test_each_timestep_posts_the_cameras_present_with_its_number_and_time(self) -> None:
        # C1 from 0 s, C2 0.2 s late and missing 1.5 s to 2.0 s, at 2 frames a second.
        write_video(self.root / "c1.mp4", [0.0, 0.5, 1.0, 1.5, 2.0, 2.5])
        write_video(self.root / "c2.mp4", [0.2, 0.7, 1.2, 2.7])
        server = MockServer()
        progress = Progress("test", None, stream=io.StringIO(), enabled=False)
        with Client("http://server", transport=httpx.MockTransport(server)) as client:
            # Given C2 first: the parts still go in the session's camera order.
            sources = {"C2": str(self.root / "c2.mp4"), "C1": str(self.root / "c1.mp4")}
            streamed = stream_video(client, sources, fps=2.0, scene="duo", progress=progress)
            answers = list(streamed)
        self.assertEqual([a.timestep for a in answers], [0, 1, 2, 3, 4, 5])
        self.assertEqual([a.timestamp for a in answers], [0.0, 0.5, 1.0, 1.5, 2.0, 2.5])
        posted = [(int(field(r, "timestep")), image_parts(r)) for r in server.posts]
        both, alone = ["C1", "C2"], ["C1"]
        self.assertEqual(
            posted, [(0, both), (1, both), (2, both), (3, alone), (4, alone), (5, both)]
        )
        self.assertEqual(progress.total, 6)
        self.assertEqual(progress.done, 6)
        self.assertTrue(server.deleted, "the session is closed at the end")

    def test_a_camera_the_session_lacks_is_refused_before_any_post(self) -> None:
        write_video(self.root / "c1.mp4", [0.0, 0.5])
        server = MockServer()
        session = SessionInfo.from_json(SESSION)
        with Client("http://server", transport=httpx.MockTransport(server)) as client:
            sources = {"C1": str(self.root / "c1.mp4"), "C9": str(self.root / "c1.mp4")}
            with self.assertRaisesRegex(VideoError, r"camera C9 is not a camera of the session"):
                list(stream_video_session(client, session, sources))
        self.assertEqual(server.posts, [])


class ProgressTest(unittest.TestCase):
    def test_the_bar_shows_the_count_of_the_total_on_its_stream(self) -> None:
        out = io.StringIO()
        progress = Progress("stream-video", 4, stream=out, enabled=True)
        progress.advance()
        progress.advance()
        progress.close()
        self.assertIn("2/4", out.getvalue())
        self.assertIn("50%", out.getvalue())
        self.assertTrue(out.getvalue().endswith("\n"))
        unknown = Progress("stream-video", None, stream=io.StringIO(), enabled=True)
        unknown.advance()
        self.assertTrue(unknown.line().startswith("stream-video 1 "))


if __name__ == "__main__":
    unittest.main()
