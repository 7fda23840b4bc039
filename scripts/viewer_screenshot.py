"""Makes docs/viewer.png: the live viewer in headless Chromium, watching a 7-camera synthetic
sequence tracked by the bundled model.

A WILDTRACK-geometry sequence (40 timesteps, 14 people, seed 5) goes through `mcmot serve`
with a bearer token and viewer frames on. The page opens on the session after its first three
timesteps, is refused until the token is typed in, then watches the rest live; the screenshot
(1600 x 1000) is taken once it shows the last timestep. Chromium is driven over the DevTools
protocol on a pipe (`--remote-debugging-pipe`), so nothing beyond the standard library and the
Python client (clients/python, httpx) is needed. Run from anywhere, after `make build` and with
the venv `make test` sets up (its client requirements):

    .venv/bin/python scripts/viewer_screenshot.py [MCMOT_BINARY]

MCMOT_BINARY defaults to target/release/mcmot.
"""

from __future__ import annotations

import base64
import fcntl
import json
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "clients" / "python" / "src"))

from mcmot_client import Client, dataset_session, folder_timesteps  # noqa: E402 (after the path)

OUT = REPO / "docs" / "viewer.png"
CHROMIUM = "/usr/bin/chromium"
CAMERAS = "C1,C2,C3,C4,C5,C6,C7"
STEPS = 40
PEOPLE = 14
SEED = 5
# Timesteps answered before the page connects (its first event is their state).
BEFORE = 3
TOKEN = "viewer-token"
WIDTH, HEIGHT = 1600, 1000
LISTENING_PREFIX = "mcmot serve listening on "
WAIT_S = 60.0


def synth(mcmot: Path, data: Path) -> None:
    subprocess.run(
        [
            str(mcmot),
            "synth",
            "--scene",
            str(REPO / "configs/scenes/wildtrack.toml"),
            "--out",
            str(data),
            "--frames",
            str(STEPS),
            "--people",
            str(PEOPLE),
            "--seed",
            str(SEED),
            "--cameras",
            CAMERAS,
        ],
        env={**os.environ, "MCMOT_THREADS": "1"},
        check=True,
    )


def serve(mcmot: Path) -> tuple[subprocess.Popen[str], str]:
    """`mcmot serve` on the bundled model, port 0, auth and viewer frames on; its URL."""
    env = {
        **os.environ,
        "MCMOT_THREADS": "1",
        "RUST_LOG": "warn",
        "MCMOT_SERVE_AUTH_TOKENS": TOKEN,
        "MCMOT_SERVE_VIEWER_FRAMES": "true",
    }
    server = subprocess.Popen(
        [
            str(mcmot),
            "serve",
            "--config",
            str(REPO / "configs/serve.toml"),
            "--model",
            str(REPO / "models/default.safetensors"),
            "--listen",
            "127.0.0.1:0",
        ],
        cwd=REPO,
        env=env,
        stdout=subprocess.PIPE,
        text=True,
    )
    assert server.stdout is not None
    line = server.stdout.readline().strip()
    if not line.startswith(LISTENING_PREFIX):
        server.kill()
        raise SystemExit(f"mcmot serve did not start (said {line!r})")
    return server, line.removeprefix(LISTENING_PREFIX)


def _above_ten(fd: int) -> int:
    """`fd` as a close-on-exec descriptor numbered 10 or more (the original is closed)."""
    moved = fcntl.fcntl(fd, fcntl.F_DUPFD_CLOEXEC, 10)
    os.close(fd)
    return moved


class Browser:
    """Headless Chromium with one page, driven over the DevTools pipe (fd 3 in, fd 4 out,
    messages ended by NUL)."""

    def __init__(self, profile: Path) -> None:
        # Chromium's ends of the pipes, moved above fd 10 so that they can become fd 3 and 4.
        commands_read, self._commands = os.pipe()
        self._replies, replies_write = os.pipe()
        commands_read = _above_ten(commands_read)
        replies_write = _above_ten(replies_write)

        # Runs in the child before exec: safe here, as this script starts no threads.
        def to_fds_3_and_4() -> None:
            os.dup2(commands_read, 3)
            os.dup2(replies_write, 4)

        self._child = subprocess.Popen(
            [
                CHROMIUM,
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--no-first-run",
                "--hide-scrollbars",
                "--remote-debugging-pipe",
                f"--window-size={WIDTH},{HEIGHT}",
                f"--user-data-dir={profile}",
                "about:blank",
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            preexec_fn=to_fds_3_and_4,
            close_fds=False,
        )
        os.close(commands_read)
        os.close(replies_write)
        self._buffer = b""
        self._next_id = 0
        self._session: str | None = None
        targets = self.call("Target.getTargets")["targetInfos"]
        page = next(t for t in targets if t["type"] == "page")
        attached = self.call(
            "Target.attachToTarget", {"targetId": page["targetId"], "flatten": True}
        )
        self._session = attached["sessionId"]

    def call(self, method: str, params: dict[str, Any] | None = None) -> Any:
        """One DevTools command (to the page once attached) and its result."""
        self._next_id += 1
        command: dict[str, Any] = {"id": self._next_id, "method": method, "params": params or {}}
        if self._session is not None:
            command["sessionId"] = self._session
        os.write(self._commands, json.dumps(command).encode() + b"\0")
        while True:
            reply = self._read()
            if reply.get("id") == self._next_id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply["result"]

    def _read(self) -> dict[str, Any]:
        while b"\0" not in self._buffer:
            chunk = os.read(self._replies, 1 << 16)
            if not chunk:
                raise RuntimeError("chromium closed its DevTools pipe")
            self._buffer += chunk
        message, self._buffer = self._buffer.split(b"\0", 1)
        parsed: dict[str, Any] = json.loads(message)
        return parsed

    def evaluate(self, expression: str) -> Any:
        result = self.call(
            "Runtime.evaluate",
            {"expression": expression, "returnByValue": True, "awaitPromise": True},
        )
        if "exceptionDetails" in result:
            raise RuntimeError(f"{expression}: {result}")
        return result["result"].get("value")

    def wait_until(self, what: str, done: Callable[[dict[str, str]], bool]) -> None:
        """Waits (bounded) until the page's `<body data-*>` satisfy `done`."""
        start = time.monotonic()
        while True:
            shown = self.evaluate("document.body ? { ...document.body.dataset } : {}")
            if done(shown):
                return
            if time.monotonic() - start > WAIT_S:
                raise SystemExit(f"the page never {what}: it shows {shown}")
            time.sleep(0.05)

    def screenshot(self, png: Path) -> None:
        shot = self.call("Page.captureScreenshot", {"format": "png"})
        png.write_bytes(base64.b64decode(shot["data"]))

    def close(self) -> None:
        self._child.kill()
        self._child.wait()
        os.close(self._commands)
        os.close(self._replies)


def record(url: str, data: Path, profile: Path) -> None:
    """Streams the sequence through a session while the page watches; the screenshot."""
    with Client(url, token=TOKEN) as client:
        own = dataset_session(data)
        session = client.create_session(
            cameras=own.cameras,
            area=own.area,
            left_handed_world=own.left_handed_world,
            viewer_frames=True,
        )
        steps = folder_timesteps(data, session.camera_ids)[:STEPS]

        def post(step: int) -> None:
            # Timesteps are the sequence's indices, as tests/viewer_browser.rs posts them.
            client.post_frames(session.session_id, step, steps[step].read())

        for step in range(BEFORE):
            post(step)
        browser = Browser(profile)
        try:
            browser.call("Page.enable")
            browser.call(
                "Emulation.setDeviceMetricsOverride",
                {"width": WIDTH, "height": HEIGHT, "deviceScaleFactor": 1, "mobile": False},
            )
            browser.call("Page.navigate", {"url": f"{url}/viewer#session={session.session_id}"})
            browser.wait_until("said it needs the token", lambda s: s.get("state") == "error")
            browser.evaluate(
                f"const token = document.getElementById('token'); token.value = '{TOKEN}'; "
                "token.dispatchEvent(new Event('change'))"
            )
            browser.wait_until("went live", lambda s: s.get("state") == "live")
            for step in range(BEFORE, STEPS):
                post(step)
            last = str(STEPS - 1)
            browser.wait_until("showed the last timestep", lambda s: s.get("timestep") == last)
            browser.screenshot(OUT)
        finally:
            browser.close()


def main() -> None:
    mcmot = Path(sys.argv[1] if len(sys.argv) > 1 else REPO / "target/release/mcmot").resolve()
    with tempfile.TemporaryDirectory() as scratch:
        data = Path(scratch) / "data"
        synth(mcmot, data)
        server, url = serve(mcmot)
        try:
            record(url, data, Path(scratch) / "profile")
        finally:
            server.kill()
            server.wait()
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
