"""What the client does without a server: reading a folder of frames and its calibration, the
bearer header, waiting out a busy server, and reading error answers (httpx's mock transport
answers)."""

from __future__ import annotations

import tempfile
import unittest
from pathlib import Path

import httpx

from mcmot_client import (
    ApiError,
    Client,
    FolderError,
    FrameAnswer,
    dataset_session,
    folder_timesteps,
)

PNG = b"\x89PNG\r\n\x1a\n" + b"rest of the image"
JPEG = b"\xff\xd8\xff\xe0" + b"rest of the image"

FRAME_ANSWER = {
    "timestep": 3,
    "tracks": [
        {
            "track_id": 1,
            "status": "active",
            "score": 0.9,
            "cylinder": {"x": 1.0, "y": 2.0, "height": 1.7, "radius": 0.25},
            "boxes": [
                {"camera": "C1", "bbox": [1.0, 2.0, 3.0, 4.0], "visible": True},
                {"camera": "C2", "bbox": None, "visible": False},
            ],
        }
    ],
    "timings_ms": {"decode": 1.0, "model": 2.0, "track": 0.1},
}


def write_frames(root: Path, frames: dict[str, list[str]]) -> None:
    for camera, names in frames.items():
        camera_dir = root / "Image_subsets" / camera
        camera_dir.mkdir(parents=True)
        for name in names:
            (camera_dir / name).write_bytes(PNG)


class FolderTimestepsTest(unittest.TestCase):
    def setUp(self) -> None:
        self._dir = tempfile.TemporaryDirectory()
        self.root = Path(self._dir.name)

    def tearDown(self) -> None:
        self._dir.cleanup()

    def test_frames_in_order_with_one_image_per_camera_in_the_order_asked(self) -> None:
        write_frames(
            self.root,
            {
                "C1": ["00000010.png", "00000002.jpg", "notes.txt"],
                "C2": ["00000002.png", "00000010.jpeg"],
            },
        )
        steps = folder_timesteps(self.root, ["C2", "C1"])
        self.assertEqual([s.timestep for s in steps], [2, 10])
        self.assertEqual(list(steps[0].images), ["C2", "C1"])
        self.assertEqual(steps[0].images["C1"].name, "00000002.jpg")
        self.assertEqual(steps[1].read(), {"C2": PNG, "C1": PNG})
        # The directory of camera directories itself is read the same way.
        flat = folder_timesteps(self.root / "Image_subsets", ["C2", "C1"])
        self.assertEqual(flat, steps)

    def test_a_frame_missing_in_one_camera_names_the_camera_and_the_frame(self) -> None:
        write_frames(self.root, {"C1": ["00000000.png", "00000001.png"], "C2": ["00000000.png"]})
        with self.assertRaisesRegex(FolderError, r"C2: no image for frame 1 \(1 of 2"):
            folder_timesteps(self.root, ["C1", "C2"])

    def test_a_camera_without_a_directory_is_named(self) -> None:
        write_frames(self.root, {"C1": ["00000000.png"]})
        with self.assertRaisesRegex(FolderError, "no image directory for camera C9"):
            folder_timesteps(self.root, ["C1", "C9"])

    def test_two_files_of_one_frame_are_refused(self) -> None:
        write_frames(self.root, {"C1": ["00000004.png", "4.jpg"]})
        with self.assertRaisesRegex(FolderError, "are both frame 4"):
            folder_timesteps(self.root, ["C1"])

    def test_a_folder_without_frames_is_refused(self) -> None:
        write_frames(self.root, {"C1": ["readme.txt"]})
        with self.assertRaisesRegex(FolderError, "no images named by frame number"):
            folder_timesteps(self.root, ["C1"])
        with self.assertRaisesRegex(FolderError, "not a directory"):
            folder_timesteps(self.root / "absent", ["C1"])


SCENE = """
intrinsic_dir = "intrinsic_zero"
extrinsic_dir = "extrinsic"
metres_per_unit = 0.01
image_width = 96
image_height = 64
cameras = [{ id = "C1", file = "Cam1" }]
[area]
xmin = -1.0
xmax = 2.0
ymin = -3.0
ymax = 4.0
"""
INTRINSIC = """<?xml version="1.0"?><opencv_storage>
<camera_matrix type_id="opencv-matrix"><rows>3</rows><cols>3</cols><dt>d</dt>
<data>90 0 48 0 91 32 0 0 1</data></camera_matrix>
<distortion_coefficients type_id="opencv-matrix"><rows>1</rows><cols>4</cols><dt>d</dt>
<data>0.1 0.2 0.0 0.0</data></distortion_coefficients></opencv_storage>"""
EXTRINSIC = """<?xml version="1.0"?><opencv_storage>
<rvec>1.5 0.5 -0.25</rvec><tvec>-100 50 1000</tvec></opencv_storage>"""


class DatasetSessionTest(unittest.TestCase):
    def setUp(self) -> None:
        self._dir = tempfile.TemporaryDirectory()
        self.root = Path(self._dir.name)
        (self.root / "scene.toml").write_text(SCENE)
        for kind, name, text in [
            ("intrinsic_zero", "intr_Cam1.xml", INTRINSIC),
            ("extrinsic", "extr_Cam1.xml", EXTRINSIC),
        ]:
            (self.root / "calibrations" / kind).mkdir(parents=True)
            (self.root / "calibrations" / kind / name).write_text(text)

    def tearDown(self) -> None:
        self._dir.cleanup()

    def test_the_calibration_in_metres_with_distortion_padded_to_five_terms(self) -> None:
        session = dataset_session(self.root)
        camera = session.cameras[0]
        self.assertEqual((camera.id, camera.width, camera.height), ("C1", 96, 64))
        self.assertEqual(camera.K, [[90.0, 0.0, 48.0], [0.0, 91.0, 32.0], [0.0, 0.0, 1.0]])
        self.assertEqual(camera.distortion, [0.1, 0.2, 0.0, 0.0, 0.0])
        self.assertEqual(camera.rvec, [1.5, 0.5, -0.25])
        self.assertEqual(camera.tvec, [-1.0, 0.5, 10.0])
        self.assertEqual(camera.units, "m")
        self.assertEqual((session.area.xmin, session.area.ymax), (-1.0, 4.0))
        self.assertFalse(session.left_handed_world)

    def test_a_missing_or_short_calibration_names_its_file_and_node(self) -> None:
        extrinsic = self.root / "calibrations" / "extrinsic" / "extr_Cam1.xml"
        extrinsic.write_text(EXTRINSIC.replace("-100 50 1000", "-100 50"))
        with self.assertRaisesRegex(FolderError, r"extr_Cam1.xml: <tvec> has 2 numbers, expected"):
            dataset_session(self.root)
        extrinsic.unlink()
        with self.assertRaisesRegex(FolderError, "extr_Cam1.xml: cannot read the calibration"):
            dataset_session(self.root)

    def test_a_scene_without_its_keys_is_refused(self) -> None:
        (self.root / "scene.toml").write_text(SCENE.replace("image_width = 96", ""))
        with self.assertRaisesRegex(FolderError, "scene.toml: not a scene config.*image_width"):
            dataset_session(self.root)


class ClientWithoutServerTest(unittest.TestCase):
    def test_the_token_goes_in_a_bearer_header_and_parts_carry_their_image_type(self) -> None:
        seen: list[httpx.Request] = []

        def answer(request: httpx.Request) -> httpx.Response:
            seen.append(request)
            return httpx.Response(200, json=FRAME_ANSWER)

        with Client("http://server", token="s3cret", transport=httpx.MockTransport(answer)) as c:
            result = c.post_frames("abc", 3, {"C1": PNG, "C2": JPEG}, timestamp=1.5)
        self.assertEqual(seen[0].headers["Authorization"], "Bearer s3cret")
        self.assertEqual(seen[0].url.path, "/v1/sessions/abc/frames")
        body = seen[0].content
        for expected in (
            b'name="timestep"\r\n\r\n3\r\n',
            b'name="timestamp"\r\n\r\n1.5\r\n',
            b'name="C1"; filename="C1.png"\r\nContent-Type: image/png',
            b'name="C2"; filename="C2.jpg"\r\nContent-Type: image/jpeg',
        ):
            self.assertIn(expected, body)
        self.assertEqual(result.timestep, 3)
        track = result.tracks[0]
        self.assertEqual(track.cylinder.height, 1.7)
        box = track.box_in("C1")
        assert box is not None
        self.assertEqual(box.bbox, (1.0, 2.0, 3.0, 4.0))
        self.assertIsNone(track.boxes[1].bbox)

    def test_reported_tracks_are_the_active_and_predicted_ones_as_track_files_hold(self) -> None:
        cylinder = {"x": 1.0, "y": 2.0, "height": 1.7, "radius": 0.25}
        tracks = [
            {"track_id": i, "status": s, "score": 0.9, "cylinder": cylinder, "boxes": []}
            for i, s in enumerate(["active", "predicted", "inactive"], start=1)
        ]
        answer = FrameAnswer.from_json({**FRAME_ANSWER, "tracks": tracks})
        self.assertEqual([t.track_id for t in answer.active_tracks], [1])
        self.assertEqual([t.track_id for t in answer.reported_tracks], [1, 2])

    def test_a_busy_server_is_asked_again_after_retry_after(self) -> None:
        answers = [
            httpx.Response(503, headers={"Retry-After": "0"}, json=error_body("queue_full")),
            httpx.Response(200, json=FRAME_ANSWER),
        ]
        with Client("http://server", transport=httpx.MockTransport(lambda _: answers.pop(0))) as c:
            self.assertEqual(c.post_frames("abc", 3, {"C1": PNG}).timestep, 3)
        self.assertEqual(answers, [])

    def test_a_server_busy_past_the_retries_raises_its_error(self) -> None:
        def busy(_: httpx.Request) -> httpx.Response:
            return httpx.Response(503, headers={"Retry-After": "0"}, json=error_body("queue_full"))

        with Client("http://server", busy_retries=2, transport=httpx.MockTransport(busy)) as c:
            with self.assertRaises(ApiError) as raised:
                c.post_frames("abc", 3, {"C1": PNG})
        self.assertEqual((raised.exception.status, raised.exception.code), (503, "queue_full"))

    def test_an_answer_without_the_error_shape_keeps_its_status(self) -> None:
        def proxy(_: httpx.Request) -> httpx.Response:
            return httpx.Response(502, text="Bad Gateway")

        with Client("http://server", transport=httpx.MockTransport(proxy)) as c:
            with self.assertRaises(ApiError) as raised:
                c.list_scenes()
        error = raised.exception
        self.assertEqual((error.status, error.code), (502, "http_502"))
        self.assertEqual(error.message, "Bad Gateway")
        self.assertIsNone(error.field)


def error_body(code: str) -> dict[str, object]:
    return {"error": {"code": code, "message": "busy", "field": None}}


if __name__ == "__main__":
    unittest.main()
