"""Pairing the cameras' frames by presentation time (`pair_frames`), on plain frame times: a
late-starting camera, a camera that drops out for a while, a faster video taken down to the
target rate, the tolerance, skipped timesteps, and that it reads the frames lazily."""

from __future__ import annotations

import itertools
import unittest
from collections.abc import Iterable, Iterator

from mcmot_client import PairedTimestep, PairingError, TimedFrame, pair_frames

# A frame is labelled by its camera and its index in that camera's video.
Label = str


def video(camera: str, times: Iterable[float]) -> list[TimedFrame[Label]]:
    return [TimedFrame(t, f"{camera}#{i}") for i, t in enumerate(times)]


def at_rate(camera: str, count: int, rate: float, start: float = 0.0) -> list[TimedFrame[Label]]:
    return video(camera, (start + i / rate for i in range(count)))


def labels(steps: Iterable[PairedTimestep[Label]]) -> list[tuple[int, dict[str, Label]]]:
    """Each timestep's number and each camera's frame label."""
    return [(s.index, {c: f.frame for c, f in s.frames.items()}) for s in steps]


class PairFramesTest(unittest.TestCase):
    def test_videos_at_the_target_rate_pair_frame_by_frame(self) -> None:
        steps = list(
            pair_frames({"C1": at_rate("C1", 4, 2.0), "C2": at_rate("C2", 4, 2.0)}, 2.0)
        )
        self.assertEqual(
            labels(steps), [(k, {"C1": f"C1#{k}", "C2": f"C2#{k}"}) for k in range(4)]
        )
        self.assertEqual([s.time for s in steps], [0.0, 0.5, 1.0, 1.5])

    def test_a_camera_starting_0_2_s_late_pairs_its_frame_k_with_timestep_k(self) -> None:
        # Its frames come 0.2 s after the others' all along, within the 0.25 s tolerance.
        cameras = {
            "C1": at_rate("C1", 6, 2.0),
            "C2": at_rate("C2", 6, 2.0, start=0.2),
            "C3": at_rate("C3", 6, 2.0),
        }
        steps = list(pair_frames(cameras, 2.0))
        self.assertEqual(
            labels(steps),
            [(k, {"C1": f"C1#{k}", "C2": f"C2#{k}", "C3": f"C3#{k}"}) for k in range(6)],
        )
        # The clock starts at the earliest first frame: the other cameras' 0 s.
        self.assertEqual([s.time for s in steps], [k * 0.5 for k in range(6)])
        self.assertAlmostEqual(steps[3].frames["C2"].time, 1.7)

    def test_the_late_camera_is_left_out_when_its_delay_is_past_the_tolerance(self) -> None:
        cameras = {"C1": at_rate("C1", 3, 2.0), "C2": at_rate("C2", 3, 2.0, start=0.2)}
        steps = list(pair_frames(cameras, 2.0, tolerance=0.1))
        # C2's frames at 0.2, 0.7, 1.2 are 0.2 s and 0.3 s from 0.0, 0.5, 1.0 and 1.5.
        self.assertEqual(labels(steps), [(k, {"C1": f"C1#{k}"}) for k in range(3)])

    def test_a_camera_that_drops_out_is_left_out_until_it_is_back(self) -> None:
        # C2 has no frames from 1.5 s to 3.0 s (its stream stalled) and then goes on.
        c2_times = [0.0, 0.5, 1.0, 3.0, 3.5]
        cameras = {"C1": at_rate("C1", 8, 2.0), "C2": video("C2", c2_times)}
        steps = labels(pair_frames(cameras, 2.0))
        self.assertEqual([k for k, _ in steps], list(range(8)))
        both, alone = ["C1", "C2"], ["C1"]
        self.assertEqual(
            [sorted(f) for _, f in steps], [both, both, both, alone, alone, alone, both, both]
        )
        self.assertEqual(steps[6][1]["C2"], "C2#3")
        self.assertEqual(steps[7][1]["C2"], "C2#4")

    def test_a_timestep_no_camera_has_a_frame_for_is_left_out_keeping_the_clock(self) -> None:
        # Both cameras stall between 1.0 s and 4.0 s: timesteps 3 to 7 have no frame.
        times = [0.0, 0.5, 1.0, 4.0, 4.5]
        steps = list(pair_frames({"C1": video("C1", times), "C2": video("C2", times)}, 2.0))
        self.assertEqual([s.index for s in steps], [0, 1, 2, 8, 9])
        self.assertEqual([s.time for s in steps], [0.0, 0.5, 1.0, 4.0, 4.5])
        self.assertEqual(steps[3].frames["C1"].frame, "C1#3")

    def test_a_faster_video_gives_its_frame_nearest_to_each_timestep(self) -> None:
        # 12.5 fps (0.08 s apart) with a jitter, paired at 2 timesteps a second.
        times = [i * 0.08 + (0.01 if i % 2 else -0.01) for i in range(1, 40)]
        steps = list(pair_frames({"C1": video("C1", [0.0, *times])}, 2.0))
        chosen = [s.frames["C1"].time for s in steps]
        every = [0.0, *times]
        for step, time in zip(steps, chosen, strict=True):
            nearest = min(every, key=lambda t: abs(t - step.time))
            self.assertEqual(time, nearest, f"timestep {step.index} at {step.time}")
        self.assertEqual(len(steps), 7)  # 0 s to 3.0 s; the last frame is at 3.13 s

    def test_on_a_tie_the_earlier_frame_is_paired(self) -> None:
        # 0.75 s and 1.25 s are both 0.25 s from timestep 1's 1.0 s.
        steps = list(pair_frames({"C1": video("C1", [0.0, 0.75, 1.25])}, 1.0))
        self.assertEqual(labels(steps), [(0, {"C1": "C1#0"}), (1, {"C1": "C1#1"})])

    def test_a_given_start_sets_the_clock(self) -> None:
        steps = list(pair_frames({"C1": at_rate("C1", 5, 2.0)}, 2.0, start=1.0))
        self.assertEqual([(s.index, s.time) for s in steps], [(0, 1.0), (1, 1.5), (2, 2.0)])
        self.assertEqual(steps[0].frames["C1"].frame, "C1#2")

    def test_frames_are_read_only_as_far_as_the_timestep_needs(self) -> None:
        read: list[int] = []

        def endless() -> Iterator[TimedFrame[Label]]:
            for i in itertools.count():
                read.append(i)
                yield TimedFrame(i / 10.0, f"C1#{i}")

        steps = pair_frames({"C1": endless()}, 2.0)
        first = list(itertools.islice(steps, 3))
        self.assertEqual([s.frames["C1"].frame for s in first], ["C1#0", "C1#5", "C1#10"])
        # Up to 1.25 s, the edge of timestep 2's window, and the one frame past it.
        self.assertLessEqual(len(read), 14)

    def test_no_frames_no_timesteps(self) -> None:
        self.assertEqual(list(pair_frames({"C1": [], "C2": []}, 2.0)), [])
        self.assertEqual(list(pair_frames({}, 2.0)), [])

    def test_frames_going_back_in_time_or_a_bad_rate_are_refused_by_name(self) -> None:
        with self.assertRaisesRegex(PairingError, r"camera C2: a frame at 0\.400000 s after"):
            back = {"C1": at_rate("C1", 3, 2.0), "C2": video("C2", [0.0, 0.5, 0.4])}
            list(pair_frames(back, 2.0))
        with self.assertRaisesRegex(PairingError, "rate"):
            list(pair_frames({"C1": at_rate("C1", 3, 2.0)}, 0.0))
        with self.assertRaisesRegex(PairingError, "tolerance"):
            list(pair_frames({"C1": at_rate("C1", 3, 2.0)}, 2.0, tolerance=-1.0))
        with self.assertRaisesRegex(PairingError, "camera C1: a frame at time nan"):
            list(pair_frames({"C1": video("C1", [float("nan")])}, 2.0))


if __name__ == "__main__":
    unittest.main()
