"""Streams a dataset folder through a running `mcmot serve` and writes every answer as one JSON
line, less the fields that differ between two runs of the same server (`timings_ms`,
`session_id`). scripts/same_outputs.sh diffs two such files.

    python scripts/dump_answers.py SERVER DATASET OUT.jsonl
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "clients/python/src"))

from mcmot_client.client import Client  # noqa: E402
from mcmot_client.dataset import dataset_session  # noqa: E402
from mcmot_client.folder import folder_timesteps  # noqa: E402

VARYING = {"timings_ms", "session_id"}


def stable(value: object) -> object:
    if isinstance(value, dict):
        return {k: stable(v) for k, v in value.items() if k not in VARYING}
    if isinstance(value, list):
        return [stable(v) for v in value]
    return value


def main(server: str, folder: Path, out: Path) -> None:
    own = dataset_session(folder)
    with Client(server) as client, out.open("w") as lines:
        session = client.create_session(
            None, cameras=own.cameras, area=own.area, left_handed_world=own.left_handed_world
        )
        for step in folder_timesteps(folder, session.camera_ids):
            files = {c: (f"{c}.png", image, "image/png") for c, image in step.read().items()}
            response = client._http.post(
                f"/v1/sessions/{session.session_id}/frames",
                data={"timestep": str(step.timestep)},
                files=files,
            )
            response.raise_for_status()
            lines.write(json.dumps(stable(response.json()), sort_keys=True) + "\n")
        client.delete_session(session.session_id)


if __name__ == "__main__":
    main(sys.argv[1], Path(sys.argv[2]), Path(sys.argv[3]))
