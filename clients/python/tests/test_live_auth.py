"""The client's bearer token against a running `mcmot serve` with `auth_tokens` (started by
tests/python_client.rs): no token or a wrong one is ApiError 401 naming `authorization`, the
right one streams, and a session is reachable only with the token that opened it.

Environment: MCMOT_AUTH_URL (the server), MCMOT_AUTH_TOKENS (its two tokens, comma-separated),
MCMOT_DATASET (a dataset made by `mcmot synth`).
"""

from __future__ import annotations

import os
import unittest
from pathlib import Path

from mcmot_client import ApiError, Client, dataset_session, stream_folder

ENV = ("MCMOT_AUTH_URL", "MCMOT_AUTH_TOKENS", "MCMOT_DATASET")


def setUpModule() -> None:
    missing = [name for name in ENV if name not in os.environ]
    if missing:
        raise RuntimeError(
            f"{', '.join(missing)} unset: these tests need a server with auth_tokens; "
            "`cargo test --test python_client` sets them up"
        )


class LiveAuthTest(unittest.TestCase):
    def setUp(self) -> None:
        self.url = os.environ["MCMOT_AUTH_URL"]
        self.mine, self.theirs = os.environ["MCMOT_AUTH_TOKENS"].split(",")
        self.dataset = Path(os.environ["MCMOT_DATASET"])

    def assert_unauthorized(self, client: Client) -> None:
        with self.assertRaises(ApiError) as raised:
            client.list_sessions()
        error = raised.exception
        self.assertEqual(
            (error.status, error.code, error.field), (401, "unauthorized", "authorization")
        )

    def test_without_the_token_or_with_a_wrong_one_the_api_refuses_health_answers(self) -> None:
        with Client(self.url) as anonymous:
            self.assert_unauthorized(anonymous)
            self.assertEqual(anonymous.health().status, "ok")
        with Client(self.url, token="not-" + self.mine) as wrong:
            self.assert_unauthorized(wrong)

    def test_the_token_streams_and_its_sessions_are_its_own(self) -> None:
        own = dataset_session(self.dataset)
        with (
            Client(self.url, token=self.mine) as mine,
            Client(self.url, token=self.theirs) as theirs,
        ):
            answers = list(stream_folder(mine, self.dataset))
            self.assertGreater(len(answers), 1)
            self.assertTrue(any(a.active_tracks for a in answers), "the bundled model tracks here")

            session = mine.create_session(cameras=own.cameras, area=own.area)
            try:
                self.assertEqual([s.session_id for s in mine.list_sessions()], [session.session_id])
                self.assertEqual(theirs.list_sessions(), [])
                with self.assertRaises(ApiError) as raised:
                    theirs.get_tracks(session.session_id)
                hidden = raised.exception
                self.assertEqual((hidden.status, hidden.field), (404, "session_id"))
                self.assertIsNone(mine.get_tracks(session.session_id).timestep)
            finally:
                mine.delete_session(session.session_id)


if __name__ == "__main__":
    unittest.main()
