"""Hostile session folders for ``woz-app replay --check``, in one bounded child process.

Each case is a hand-made simulated session folder in ``tmp_path`` whose ``session.json``
points the replay at something it must refuse before running anything: a device or a FIFO
where a recorded file should be, a duration past ``max_duration_s``, a ``files`` list of a
hundred thousand entries.  The replay must exit 1 with one line and no traceback, and never
read a device or block on a FIFO.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from tests.hostile.bounded import Outcome, assert_clean_error, run_batch, woz_app_case

pytestmark = pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs")

SHA = "0" * 64
START = b'{"t": 0.0, "type": "session_start", "source": "system"}\n'


def _folder(root: Path, name: str, **meta: object) -> Path:
    folder = root / name
    folder.mkdir()
    scenario = root / f"{name}.scenario.json"
    if not scenario.exists():
        scenario.write_text("{}")
    data: dict[str, object] = {
        "participant": "P1",
        "seed": 7,
        "scenario": {"path": str(scenario), "sha256": SHA},
        "simulate": {"seconds": 2.0, "rate_hz": 90.0},
        "files": [],
    }
    data.update(meta)
    (folder / "session.json").write_text(json.dumps(data))
    (folder / "events.jsonl").write_bytes(START)
    return folder


@pytest.fixture(scope="module")
def batch(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Outcome]:
    root = tmp_path_factory.mktemp("replay")
    fifo = root / "fifo"
    os.mkfifo(fifo)
    folders = {
        "dev-zero": _folder(
            root, "a", files=[{"path": "/dev/zero", "sha256": SHA, "role": "clip"}]
        ),
        "fifo-file": _folder(
            root, "b", files=[{"path": str(fifo), "sha256": SHA, "role": "model"}]
        ),
        "fifo-scenario": _folder(root, "c", scenario={"path": str(fifo), "sha256": SHA}),
        "seconds": _folder(root, "d", simulate={"seconds": 1e308, "rate_hz": 90.0}),
        "many-files": _folder(
            root,
            "e",
            files=[
                {"path": f"/nonexistent/{i}", "sha256": SHA, "role": "clip"} for i in range(100_000)
            ],
        ),
        "changed": _folder(root, "f"),  # its scenario exists, with another hash
    }
    cases = {name: woz_app_case("replay", str(path), "--check") for name, path in folders.items()}
    return run_batch(cases, timeout_s=120.0)


@pytest.mark.parametrize(
    ("case", "needles"),
    [
        ("dev-zero", ("/dev/zero: clip file is missing or not a regular file",)),
        ("fifo-file", ("fifo: model file is missing or not a regular file",)),
        ("fifo-scenario", ("fifo: scenario file is missing or not a regular file",)),
        ("seconds", ("simulate.seconds is 1e+308", "max_duration_s", "WOZ_APP_LIMITS")),
        ("many-files", ("/nonexistent/0: clip file is missing",)),
        ("changed", ("f.scenario.json: scenario file: hash no longer matches",)),
    ],
)
def test_hostile_replay_inputs_fail_cleanly(batch, case: str, needles: tuple[str, ...]) -> None:
    line = assert_clean_error(batch[case], "woz-app replay: ", *needles)
    assert "Traceback" not in line
