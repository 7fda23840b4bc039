"""The client against a running `mcmot serve` (tests/python_client.rs starts one): streaming a
dataset gives the tracks `mcmot replay` wrote for it (also across a snapshot and restore), the
event stream follows the answers, every endpoint answers in its types, and a refused request
raises ApiError naming the field.

Environment: MCMOT_URL (the server), MCMOT_DATASET (a dataset made by `mcmot synth`),
MCMOT_SCENE (a configured scene with that dataset's calibration), MCMOT_REPLAY_CSV (the
`tracks_bev.csv` of `mcmot replay` on it), MCMOT_INLINE_SESSION (the session request
`mcmot replay` sent for it: the dataset's cameras and area).
"""

from __future__ import annotations

import csv
import json
import math
import os
import subprocess
import sys
import unittest
from dataclasses import replace
from pathlib import Path

from mcmot_client import (
    ApiError,
    Area,
    Client,
    FrameAnswer,
    InlineCamera,
    dataset_session,
    folder_timesteps,
    stream_folder,
    stream_session,
)

ENV = ("MCMOT_URL", "MCMOT_DATASET", "MCMOT_SCENE", "MCMOT_REPLAY_CSV", "MCMOT_INLINE_SESSION")
# frame, id, x, y, height, radius, score: the columns of tracks_bev.csv.
Row = tuple[int, int, float, float, float, float, float]


def setUpModule() -> None:
    missing = [name for name in ENV if name not in os.environ]
    if missing:
        raise RuntimeError(
            f"{', '.join(missing)} unset: these tests need a server and a dataset; "
            "`cargo test --test python_client` sets them up"
        )


def parse_rows(lines: list[str]) -> list[Row]:
    reader = csv.reader(lines)
    header = next(reader)
    assert header == ["frame", "id", "x", "y", "height", "radius", "score"], header
    return [
        (int(r[0]), int(r[1]), float(r[2]), float(r[3]), float(r[4]), float(r[5]), float(r[6]))
        for r in reader
    ]


def rows_of(answers: list[FrameAnswer]) -> list[Row]:
    """The reported tracks of each answer, as `mcmot replay` writes them."""
    rows = []
    for answer in answers:
        for t in answer.reported_tracks:
            c = t.cylinder
            rows.append((answer.timestep, t.track_id, c.x, c.y, c.height, c.radius, t.score))
    return rows


class LiveServerTest(unittest.TestCase):
    client: Client
    dataset: Path
    scene: str
    replayed: list[Row]
    cameras: list[InlineCamera]
    area: Area

    @classmethod
    def setUpClass(cls) -> None:
        cls.client = Client(os.environ["MCMOT_URL"])
        cls.dataset = Path(os.environ["MCMOT_DATASET"])
        cls.scene = os.environ["MCMOT_SCENE"]
        cls.replayed = parse_rows(Path(os.environ["MCMOT_REPLAY_CSV"]).read_text().splitlines())
        own = dataset_session(cls.dataset)
        cls.cameras, cls.area = own.cameras, own.area

    def test_the_dataset_calibration_is_read_as_mcmot_replay_reads_it(self) -> None:
        sent = json.loads(Path(os.environ["MCMOT_INLINE_SESSION"]).read_text())
        self.assertEqual(self.cameras, [InlineCamera.from_json(c) for c in sent["cameras"]])
        self.assertEqual(self.area, Area.from_json(sent["area"]))
        self.assertFalse(dataset_session(self.dataset).left_handed_world)

    @classmethod
    def tearDownClass(cls) -> None:
        cls.client.close()

    def test_health_readiness_and_the_configured_scene(self) -> None:
        self.assertEqual(self.client.health().status, "ok")
        ready = self.client.readiness()
        self.assertEqual(ready.status, "ready")
        self.assertTrue(ready.worker_alive)
        scenes = {s.name: s for s in self.client.list_scenes()}
        scene = scenes[self.scene]
        self.assertEqual([c.id for c in scene.cameras], [c.id for c in self.cameras])
        self.assertEqual(scene.area, self.area)

    def test_streaming_the_folder_by_scene_gives_the_replayed_tracks_and_closes(self) -> None:
        self.assertGreater(len(self.replayed), 10, "a comparison worth making needs tracks")
        before = {s.session_id for s in self.client.list_sessions()}
        answers = list(stream_folder(self.client, self.dataset, scene=self.scene))
        frames = [s.timestep for s in folder_timesteps(self.dataset, [c.id for c in self.cameras])]
        self.assertEqual([a.timestep for a in answers], frames)
        self.assertEqual(rows_of(answers), self.replayed)
        for answer in answers:
            for track in answer.tracks:
                self.assertEqual([b.camera for b in track.boxes], [c.id for c in self.cameras])
        after = {s.session_id for s in self.client.list_sessions()}
        self.assertEqual(after, before, "stream_folder closed its session")

    def test_an_inline_session_answers_as_its_tracks_endpoint_and_its_info_say(self) -> None:
        session = self.client.create_session(cameras=self.cameras, area=self.area)
        self.assertIsNone(session.scene)
        self.assertIsNone(session.last_timestep)
        self.assertIn(session.session_id, {s.session_id for s in self.client.list_sessions()})
        answers = []
        for answer in stream_session(self.client, session, self.dataset):
            state = self.client.get_tracks(session.session_id)
            self.assertEqual(state.session_id, session.session_id)
            self.assertEqual(state.timestep, answer.timestep)
            self.assertEqual(state.tracks, answer.tracks)
            answers.append(answer)
        self.assertEqual(rows_of(answers), self.replayed)
        info = self.client.get_session(session.session_id)
        self.assertEqual(info.frames_processed, len(answers))
        self.assertEqual(info.last_timestep, answers[-1].timestep)
        self.client.delete_session(session.session_id)
        with self.assertRaises(ApiError) as raised:
            self.client.get_session(session.session_id)
        gone = raised.exception
        self.assertEqual(
            (gone.status, gone.code, gone.field), (404, "session_not_found", "session_id")
        )

    def test_a_snapshot_restored_midway_goes_on_with_the_replayed_tracks(self) -> None:
        session = self.client.create_session(self.scene)
        steps = folder_timesteps(self.dataset, session.camera_ids)
        half = len(steps) // 2
        post = self.client.post_frames
        answers = [post(session.session_id, s.timestep, s.read()) for s in steps[:half]]
        snapshot = self.client.get_snapshot(session.session_id)
        self.client.delete_session(session.session_id)
        restored = self.client.restore_session(snapshot)
        try:
            self.assertEqual(restored.session_id, session.session_id)
            self.assertEqual(restored.last_timestep, steps[half - 1].timestep)
            with self.assertRaises(ApiError) as raised:
                self.client.restore_session(snapshot)
            open_already = raised.exception
            self.assertEqual((open_already.status, open_already.code), (409, "session_exists"))
            for step in steps[half:]:
                answers.append(post(session.session_id, step.timestep, step.read()))
            self.assertEqual(rows_of(answers), self.replayed)
        finally:
            self.client.delete_session(session.session_id)
        with self.assertRaises(ApiError) as raised:
            self.client.restore_session(snapshot[: len(snapshot) // 2])
        self.assertEqual((raised.exception.status, raised.exception.field), (422, "body"))

    def test_a_chosen_id_names_the_session_and_is_taken_until_it_closes(self) -> None:
        with self.client.open_session(self.scene, session_id="rig-7") as session:
            self.assertEqual(session.session_id, "rig-7")
            with self.assertRaises(ApiError) as raised:
                self.client.create_session(self.scene, session_id="rig-7")
            self.assertEqual((raised.exception.status, raised.exception.code), (409, "session_exists"))
        with self.assertRaises(ApiError) as raised:
            self.client.create_session(self.scene, session_id="not.plain")
        refused = raised.exception
        self.assertEqual((refused.status, refused.code), (422, "invalid_session_id"))
        self.client.delete_session(self.client.create_session(self.scene, session_id="rig-7").session_id)

    def test_the_event_stream_says_each_answered_timestep(self) -> None:
        session = self.client.create_session(self.scene)
        try:
            self.assertEqual((session.viewer_frames, session.viewers), (False, 0))
            events = self.client.events(session.session_id)
            first = next(events)
            self.assertEqual(first.session_id, session.session_id)
            self.assertEqual((first.timestep, first.tracks), (None, []))
            self.assertEqual(self.client.get_session(session.session_id).viewers, 1)
            for step in folder_timesteps(self.dataset, session.camera_ids)[:3]:
                answer = self.client.post_frames(session.session_id, step.timestep, step.read())
                event = next(events)
                self.assertEqual(event.timestep, step.timestep)
                self.assertEqual((event.tracks, event.frames), (answer.tracks, []))
            events.close()
        finally:
            self.client.delete_session(session.session_id)
        with self.assertRaises(ApiError) as raised:
            next(self.client.events(session.session_id))
        closed = raised.exception
        self.assertEqual((closed.status, closed.code), (404, "session_not_found"))

    def test_refused_requests_raise_api_error_naming_the_field(self) -> None:
        with self.assertRaises(ApiError) as raised:
            self.client.create_session("no-such-scene")
        self.assertEqual((raised.exception.status, raised.exception.field), (422, "scene"))
        self.assertIn("no-such-scene", raised.exception.message)

        bad_k = [row[:] for row in self.cameras[0].K]
        bad_k[0][0] = math.nan
        cameras = [replace(self.cameras[0], K=bad_k), *self.cameras[1:]]
        with self.assertRaises(ApiError) as raised:
            self.client.create_session(cameras=cameras, area=self.area)
        self.assertEqual(raised.exception.status, 422)
        self.assertTrue(str(raised.exception.field).startswith("cameras[0].K"), raised.exception)

        session = self.client.create_session(self.scene)
        try:
            first = folder_timesteps(self.dataset, session.camera_ids)[0]
            images = first.read()
            last_camera = session.camera_ids[-1]
            del images[last_camera]
            partial = self.client.post_frames(session.session_id, first.timestep, images)
            self.assertEqual(partial.cameras_used, session.camera_ids[:-1])

            with self.assertRaises(ApiError) as raised:
                self.client.post_frames(session.session_id, first.timestep, first.read())
            repeated = raised.exception
            self.assertEqual(
                (repeated.status, repeated.code, repeated.field),
                (409, "timestep_not_increasing", "timestep"),
            )
            self.assertEqual(self.client.get_session(session.session_id).frames_processed, 1)
        finally:
            self.client.delete_session(session.session_id)

    def test_the_command_line_prints_the_replayed_rows_and_names_a_bad_scene(self) -> None:
        command = [sys.executable, "-m", "mcmot_client", "stream", os.environ["MCMOT_URL"]]
        command.append(str(self.dataset))
        # The folder's own calibration, as `mcmot replay` sends it, and the configured scene.
        for scene in ([], ["--scene", self.scene]):
            done = subprocess.run([*command, *scene], capture_output=True, text=True, timeout=300)
            self.assertEqual(done.returncode, 0, done.stderr)
            self.assertEqual(parse_rows(done.stdout.splitlines()), self.replayed)

        refused = subprocess.run(
            [*command, "--scene", "no-such-scene"], capture_output=True, text=True, timeout=60
        )
        self.assertEqual(refused.returncode, 1)
        self.assertEqual(refused.stdout, "", "no CSV header for a refused session")
        self.assertRegex(refused.stderr, r"^mcmot_client: 422 unknown_scene \(field scene\): ")
        self.assertEqual(len(refused.stderr.splitlines()), 1, refused.stderr)

if __name__ == "__main__":
    unittest.main()
