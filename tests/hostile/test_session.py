"""Hostile session folders, read in a child process under a memory cap and a timeout.

Each case builds a session folder in ``tmp_path`` and loads it with
:func:`woz_app.session.load_session` in a bounded child, which prints one line and exits 1 on
a session error; any other exception (a traceback), running out of memory or hanging fails.
The cases share one bounded child (:func:`tests.hostile.bounded.run_batch`, built by the
``batch`` fixture), except the FIFO, which runs alone.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from tests.hostile.bounded import Outcome, assert_clean_error, python_case, run_batch, run_python

LOAD = """
import sys
from woz_app.session import SessionError, load_session
try:
    loaded = load_session({folder!r})
except SessionError as exc:
    print(f"woz-app load: {{exc}}", file=sys.stderr)
    sys.exit(1)
print(len(loaded.events), loaded.log.truncated)
"""

GOOD = b'{"t": 0.0, "type": "session_start", "source": "system"}\n'


def _folder(tmp_path: Path, events: bytes | None = None, meta: bytes = b"{}") -> Path:
    folder = tmp_path / "20260101-000000_P1"
    folder.mkdir()
    (folder / "session.json").write_bytes(meta)
    if events is not None:
        (folder / "events.jsonl").write_bytes(events)
    return folder


def _load(folder: Path, **kwargs: object):
    return run_python(LOAD.format(folder=str(folder)), timeout_s=60.0, **kwargs)


DEVICES = [
    ("events.jsonl", "/dev/zero"),
    ("events.jsonl", "/dev/urandom"),
    ("session.json", "/dev/zero"),
]


@pytest.fixture(scope="module")
def batch(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Outcome]:
    """Every case but the FIFO loaded in one bounded child: case → outcome."""
    folders: dict[str, Path] = {}

    def folder(case: str, events: bytes | None = None, meta: bytes = b"{}") -> Path:
        folders[case] = _folder(tmp_path_factory.mktemp("case"), events, meta)
        return folders[case]

    with (folder("sparse") / "events.jsonl").open("wb") as fh:
        fh.truncate(3 * 1024**3)  # 3 GiB of holes: reading it would exceed the memory cap
    folder("50mb-line", GOOD + b"[" * (50 * 1024 * 1024) + b"\n" + GOOD)
    line = b'{"t": 1, "type": "x", "source": "auto", "v": ' + b"[" * 500_000 + b"]" * 500_000
    folder("deep", GOOD + line + b"}\n" + GOOD)
    folder("blank", GOOD * 1000 + b"\n" * 5_000_000 + b'{"t": 9, "ty' + b"\n" * 1000)
    for name, target in DEVICES:
        path = folder(f"{name}:{target}", GOOD if name != "events.jsonl" else None) / name
        if name == "session.json":
            path.unlink()
        path.symlink_to(target)
    folder("binary", GOOD, meta=bytes(range(256)) * 100)
    cases = {case: python_case(LOAD.format(folder=str(path))) for case, path in folders.items()}
    return run_batch(cases, timeout_s=240.0)


def test_a_huge_sparse_log_is_refused_by_size_before_reading(batch):
    assert_clean_error(batch["sparse"], "events.jsonl", "max_log_mb")


def test_a_50_mb_line_is_refused_without_parsing(batch):
    assert_clean_error(batch["50mb-line"], "events.jsonl:2", "max_event_line_kb")


def test_deep_nesting_just_under_the_line_limit_is_a_depth_error(batch):
    assert_clean_error(batch["deep"], "events.jsonl:2", "max_json_depth")


def test_many_blank_lines_and_a_cut_last_line_load(batch):
    outcome = batch["blank"]
    assert outcome.returncode == 0, outcome.stderr
    assert outcome.stdout.split() == ["1000", "True"]


@pytest.mark.parametrize(("name", "target"), DEVICES)
def test_device_files_are_refused_not_read(batch, name, target):
    assert_clean_error(batch[f"{name}:{target}"], name, "not a regular file")


def test_a_fifo_log_does_not_hang(tmp_path):
    folder = _folder(tmp_path)
    os.mkfifo(folder / "events.jsonl")
    assert_clean_error(_load(folder), "events.jsonl", "not a regular file")


def test_a_binary_session_json_is_a_one_line_error(batch):
    line = assert_clean_error(batch["binary"], "session.json")
    assert len(line) < 400
