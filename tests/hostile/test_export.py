"""Hostile session folders given to ``woz-app export``, in one bounded child process.

Each case builds a session folder in a temporary folder whose stream files or log are
hostile (a device, a sparse file larger than the limit, a stream with a line of millions of
cells, a log full of deep nesting) and runs ``woz-app export`` on it under a memory cap and a
timeout: it must end with exit status 1 and one line naming the file and the limit or the
problem, never a traceback, a hang or an allocation failure, and leave no output behind.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.hostile.bounded import Outcome, assert_clean_error, run_batch, woz_app_case

GOOD = b'{"t": 0.0, "type": "session_start", "source": "system"}\n'


def _folder(root: Path, events: bytes = GOOD) -> Path:
    folder = root / "20260101-000000_P1"
    folder.mkdir()
    (folder / "session.json").write_bytes(b'{"participant": "P1"}')
    (folder / "events.jsonl").write_bytes(events)
    return folder


@pytest.fixture(scope="module")
def batch(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict[str, Outcome], list[Path]]:
    """Every case in one bounded child: case → outcome, and the output folders."""
    cases = {}
    outputs: list[Path] = []

    def case(name: str, folder: Path, target: str = "--bids") -> None:
        out = folder.parent / "out"
        outputs.append(out)
        cases[name] = woz_app_case("export", str(folder), target, str(out))

    folder = _folder(tmp_path_factory.mktemp("zero"))
    (folder / "tracker.tsv").symlink_to("/dev/zero")
    case("tracker:/dev/zero", folder)
    folder = _folder(tmp_path_factory.mktemp("sparse"))
    with (folder / "mic.tsv").open("wb") as fh:
        fh.truncate(3 * 1024**3)  # 3 GiB of holes: reading it would exceed the memory cap
    case("sparse-mic", folder, "--csv")
    folder = _folder(tmp_path_factory.mktemp("wide"))
    (folder / "tracker.tsv").write_bytes(b"t\tx\n" + b"0\t" * 5_000_000 + b"1\n")
    case("wide-line", folder)
    folder = _folder(tmp_path_factory.mktemp("binary"))
    (folder / "mic.tsv").write_bytes(b"t\tx\n" + bytes(range(256)) * 10 + b"\n")
    case("binary-stream", folder, "--csv")
    deep = b'{"t": 1, "type": "x", "source": "auto", "v": ' + b"[" * 200_000 + b"]" * 200_000
    case("deep-log", _folder(tmp_path_factory.mktemp("deep"), GOOD + deep + b"}\n" + GOOD))
    return run_batch(cases, timeout_s=240.0), outputs


CASES = [
    ("tracker:/dev/zero", ("tracker.tsv", "not a regular file")),
    ("sparse-mic", ("mic.tsv", "max_stream_mb")),
    ("wide-line", ("tracker.tsv:2", "cells where the header names 2")),
    ("binary-stream", ("mic.tsv", "not UTF-8")),
    ("deep-log", ("events.jsonl:2", "max_json_depth")),
]


@pytest.mark.parametrize(("name", "needles"), CASES, ids=[c[0] for c in CASES])
def test_hostile_session_folders_fail_cleanly(batch, name, needles):
    outcomes, _ = batch
    assert_clean_error(outcomes[name], "woz-app export:", *needles)


def test_no_output_is_left_behind(batch):
    _, outputs = batch
    assert outputs and not [p for p in outputs if p.exists()]
    assert not [p for out in outputs for p in out.parent.iterdir() if p.name.startswith(".out")]
