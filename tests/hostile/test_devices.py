"""Hostile calibration files and tracker.tsv streams, read in bounded child processes.

The cases are built in a temporary folder and read by :meth:`woz_app.devices.Calibration.
from_file` or :class:`woz_app.devices.ReplayTracker` in a child whose memory and time are
capped (:mod:`tests.hostile.bounded`).  To keep the corpus quick, one child reads a whole
table of cases and prints one JSON line per case: the value read, or the
:class:`~woz_app.errors.WozError`'s message.  Any other exception is a traceback that fails
the child, and so every case; running out of memory or time fails them too.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from pathlib import Path

import pytest

from tests.hostile.bounded import run_python

CALIBRATION_CHILD = """
import json, sys
from woz_app.devices import Calibration
from woz_app.errors import WozError
from woz_app.limits import Limits, use_limits
for case in json.loads({cases!r}):
    try:
        with use_limits(Limits.from_text(case["limits"])):
            value = Calibration.from_file(case["path"], folder=case["folder"]).scale
        print(json.dumps({{"id": case["id"], "value": value}}), flush=True)
    except WozError as exc:
        print(json.dumps({{"id": case["id"], "error": str(exc)}}), flush=True)
"""

REPLAY_CHILD = """
import json, sys, time
from woz_app.devices import ReplayTracker
from woz_app.errors import WozError
from woz_app.limits import Limits, use_limits
for case in json.loads({cases!r}):
    try:
        with use_limits(Limits.from_text(case["limits"])):
            source = ReplayTracker(time.monotonic, case["folder"], start_t=-1e9)
    except WozError as exc:
        print(json.dumps({{"id": case["id"], "error": str(exc)}}), flush=True)
        continue
    source.start()
    deadline = time.monotonic() + 60
    while not source.finished and time.monotonic() < deadline:
        time.sleep(0.01)
    source.stop()
    drained = len(source.drain())
    health = source.health()
    print(json.dumps({{"id": case["id"], "value": {{
        "rows": source.rows_total, "accepted": health.accepted, "dropped": health.dropped,
        "drained": drained, "finished": source.finished}}}}), flush=True)
"""

Maker = Callable[[Path], Path]


def _write(name: str, content: str | bytes) -> Maker:
    def make(folder: Path) -> Path:
        path = folder / name
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content)
        return path

    return make


def _sparse(name: str, size: int) -> Maker:
    def make(folder: Path) -> Path:
        path = folder / name
        with path.open("wb") as fh:
            fh.truncate(size)
        return path

    return make


def _link(name: str, target: str) -> Maker:
    def make(folder: Path) -> Path:
        path = folder / name
        path.symlink_to(target)
        return path

    return make


def _fifo(name: str) -> Maker:
    def make(folder: Path) -> Path:
        path = folder / name
        os.mkfifo(path)
        return path

    return make


def _outside(name: str, content: str) -> Maker:
    def make(folder: Path) -> Path:
        elsewhere = folder.parent / f"{folder.name}-elsewhere"
        elsewhere.write_text(content)
        path = folder / name
        path.symlink_to(elsewhere)
        return path

    return make


def _run_cases(child: str, root: Path, cases: dict[str, tuple[Maker, str, object]]) -> dict:
    """Build each case in its own folder under ``root``, read them all in one bounded child."""
    table = []
    for index, (case_id, (make, limits, _)) in enumerate(cases.items()):
        folder = root / f"case{index:02d}"
        folder.mkdir()
        path = make(folder)
        table.append({"id": case_id, "path": str(path), "folder": str(folder), "limits": limits})
    outcome = run_python(child.format(cases=json.dumps(table)), timeout_s=240.0)
    assert outcome.returncode == 0 and "Traceback" not in outcome.stderr, outcome.stderr[-3000:]
    results = {}
    for line in outcome.stdout.splitlines():
        result = json.loads(line)
        results[result["id"]] = result
    assert set(results) == set(cases), outcome.stdout[-3000:]
    return results


def _check(result: dict, expected: object, path_hint: str) -> None:
    if isinstance(expected, tuple):  # needles of an error
        assert "error" in result, result
        message = result["error"]
        assert "\n" not in message and len(message) < 600, message[:1000]
        assert path_hint in message, message
        for needle in expected:
            assert needle.lower() in message.lower(), (needle, message)
    else:
        assert result.get("value") == expected, result


# ---------------------------------------------------------------------- calibration files
GIB = 1024**3
C = "calibration.toml"
POINTS = [[i % 97, (i * 7) % 89, (i * 13) % 83] for i in range(100_000)]

CALIBRATION_CASES: dict[str, tuple[Maker, str, object]] = {
    # id: (make the file, WOZ_APP_LIMITS text, expected: the scale read or error needles)
    "3 GiB sparse": (_sparse(C, 3 * GIB), "", ("max_text_mb",)),
    "deep arrays": (_write(C, "x = " + "[" * 100_000 + "]" * 100_000), "", ("max_toml_depth",)),
    "deep tables": (_write(C, "a" + ".a" * 5000 + " = 1\n"), "", ("max_toml_depth",)),
    "six million brackets": (
        _write(C, "x = " + "[" * 6_000_000 + "\n"),
        "",
        ("max_json_containers",),
    ),
    "nan scale": (_write(C, "scale = nan\n"), "", ("scale must be finite",)),
    "inf translation": (_write(C, "translation = [inf, 0, 0]\n"), "", ("must be finite",)),
    "a tiny quaternion": (_write(C, "rotation = [1e-300, 0, 0, 0]\n"), "", ("zero",)),
    "a megabyte axis name": (
        _write(C, 'axes = ["' + "x" * 1_000_000 + '", "y", "z"]\n'),
        "",
        ("not x, y or z",),
    ),
    "a megabyte key": (_write(C, "k" * 1_000_000 + " = 1\n"), "", ("unknown key",)),
    "points that coincide": (
        _write(C, f"tracker_points = {[[1, 1, 1]] * 1000}\nscene_points = {POINTS[:1000]}\n"),
        "",
        ("one line",),
    ),
    "not UTF-8": (_write(C, b"scale = 1\n\xff\xfe\x00garbage"), "", ("not utf-8",)),
    "/dev/zero": (_link(C, "/dev/zero"), "allow_outside_files=1", ("not a regular file",)),
    "/dev/urandom": (_link(C, "/dev/urandom"), "allow_outside_files=1", ("not a regular file",)),
    "a FIFO": (_fifo(C), "", ("not a regular file",)),
    "outside its folder": (_outside(C, "scale = 2\n"), "", ("outside its folder",)),
    "outside, allowed": (_outside(C, "scale = 2\n"), "allow_outside_files=1", 2.0),
    "100 000 points are fitted": (
        _write(C, f"tracker_points = {POINTS}\nscene_points = {POINTS}\n"),
        "",
        pytest.approx(1.0),
    ),
}


@pytest.fixture(scope="module")
def calibration_results(tmp_path_factory) -> dict:
    return _run_cases(CALIBRATION_CHILD, tmp_path_factory.mktemp("cal"), CALIBRATION_CASES)


@pytest.mark.parametrize("case_id", CALIBRATION_CASES)
def test_hostile_calibration_files(calibration_results, case_id) -> None:
    _check(calibration_results[case_id], CALIBRATION_CASES[case_id][2], C)


# ---------------------------------------------------------------------- tracker.tsv
T = "tracker.tsv"
HEADER = "t\tx\ty\tz\tqx\tqy\tqz\tqw\n"
BAD_ROWS = [
    "nan\tnan\tnan\tnan\t\t\t\t",  # nan time: counted when read
    "0.1\tinf\t-inf\tnan\t\t\t\t",  # the gate: nan
    "0.2\t1e308\t0\t0\t\t\t\t",  # the gate: out_of_range
    "0.3\t0\t0\t0\tnan\tnan\tnan\tnan",  # the gate: nan
    "0.4\t" + "\t".join(["1"] * 100_000),  # malformed
    "1e400\t0\t0\t0\t\t\t\t",  # an infinite time: nan
    "0.5\t0x10\t0\t0\t\t\t\t",  # malformed
    "0.6\t0\t1.6\t1.2\t\t\t\t",  # good (and its copies duplicates)
]

TSV_CASES: dict[str, tuple[Maker, str, object]] = {
    "3 GiB sparse": (_sparse(T, 3 * GIB), "", ("max_stream_mb",)),
    "/dev/zero": (_link(T, "/dev/zero"), "allow_outside_files=1", ("not a regular file",)),
    "a FIFO": (_fifo(T), "", ("not a regular file",)),
    "outside the session": (_outside(T, "t\tx\ty\tz\n0\t1\t2\t3\n"), "", ("outside its folder",)),
    "a million columns in the header": (
        _write(T, "\t".join(f"c{i}" for i in range(1_000_000)) + "\n"),
        "",
        ("no column t",),
    ),
    "a million copies of one column": (
        _write(T, "\t".join(["t"] * 1_000_000) + "\n"),
        "",
        ("no column x",),
    ),
    "a 100 MB header without tabs": (
        _write(T, "h" * (100 * 1024 * 1024) + "\n"),
        "",
        ("no column t",),
    ),
    "UTF-16 without a BOM": (_write(T, HEADER.encode("utf-16-le")), "", ("no column",)),
    "binary": (_write(T, b"\x00\xff" * 1000), "", ("not utf-8",)),
    "bad rows are counted, not delivered": (
        _write(T, HEADER + "\n".join(BAD_ROWS * 1000) + "\n"),
        "",
        {
            "rows": 8000,
            "accepted": 1,
            "drained": 1,
            "finished": True,
            "dropped": {"nan": 4000, "out_of_range": 1000, "malformed": 2000, "duplicate": 999},
        },
    ),
}


@pytest.fixture(scope="module")
def replay_results(tmp_path_factory) -> dict:
    return _run_cases(REPLAY_CHILD, tmp_path_factory.mktemp("tsv"), TSV_CASES)


@pytest.mark.parametrize("case_id", TSV_CASES)
def test_hostile_tracker_streams(replay_results, case_id) -> None:
    _check(replay_results[case_id], TSV_CASES[case_id][2], T)


@pytest.mark.slow
def test_a_million_rows_replay_within_the_caps(tmp_path) -> None:
    lines = (f"{i / 100}\t{(i % 100) / 100}\t1.6\t1.2\t\t\t\t" for i in range(1_000_000))
    cases = {"a million rows": (_write(T, HEADER + "\n".join(lines) + "\n"), "", None)}
    (result,) = _run_cases(REPLAY_CHILD, tmp_path, cases).values()
    value = result["value"]
    assert value["rows"] == value["accepted"] == 1_000_000
    assert value["drained"] == 1024 and value["dropped"] == {"overflow": 1_000_000 - 1024}
