"""Hostile scenario files: ``woz-app simulate`` stays bounded and answers in one clear line.

The scenario is read before the character, so every case here fails fast, without loading a
model; no case may leave a session folder behind.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from tests.hostile.bounded import assert_clean_error, woz_app


def _simulate(scenario: Path | str, out: Path, *extra: str, **env: str):
    args = ["simulate", "--scenario", str(scenario), "--seconds", "1", "--out", str(out), *extra]
    return woz_app(*args, env=env, timeout_s=60.0)


def _write(tmp_path: Path, content: bytes | str) -> Path:
    path = tmp_path / "scenario.json"
    if isinstance(content, str):
        content = content.encode()
    path.write_bytes(content)
    return path


@pytest.mark.parametrize(
    ("content", "needles"),
    [
        ("[" * 150_000 + "]" * 150_000, ("scenario.json", "max_json_depth", "WOZ_APP_LIMITS")),
        ("[" * 300_000, ("scenario.json", "300000 entries", "max_scenario_entries=200000")),
        (b"\x80\x81\x82" + bytes(range(256)), ("scenario.json", "not UTF-8 text", "offset 0")),
        ('{"speaking": [[NaN, 1]]}', ("scenario.json", "not valid JSON", "NaN")),
        ('{"speaking": [[0, 1e999]]}', ("speaking[0]", "t_end must be a finite number")),
        ('{"speaking": [[0, 1' + "0" * 5000 + "]]}", ("scenario.json", "not valid JSON")),
        (
            json.dumps({"utterances": [[0, "x" * 5_000_000]]}),
            ("utterances[0]", "there is no utterance"),
        ),
    ],
    ids=["deep", "brackets", "binary", "nan", "overflow", "long-int", "long-id"],
)
def test_hostile_content(tmp_path: Path, content, needles) -> None:
    out = tmp_path / "sessions"
    line = assert_clean_error(_simulate(_write(tmp_path, content), out), *needles)
    assert len(line) < 400  # a hostile value is never echoed whole
    assert "\\x" not in line
    assert not out.exists()


def test_too_many_path_points(tmp_path: Path) -> None:
    points = [[k * 0.01, 0.0, 1.6, 1.0] for k in range(1001)]
    path = _write(tmp_path, json.dumps({"participant": {"path": points}}))
    outcome = _simulate(path, tmp_path / "sessions", WOZ_APP_LIMITS="max_scenario_entries=1000")
    assert_clean_error(outcome, "more than 1000 entries", "max_scenario_entries=1000")


def test_a_file_larger_than_the_limit(tmp_path: Path) -> None:
    path = _write(tmp_path, '{"description": "' + "x" * 40_000 + '"}')
    outcome = _simulate(path, tmp_path / "sessions", WOZ_APP_LIMITS="max_text_mb=0.01")
    line = assert_clean_error(outcome, "max_text_mb", "scenario file")
    assert str(path) in line


@pytest.mark.parametrize("kind", ["fifo", "dev-zero", "folder"])
def test_not_a_regular_file(tmp_path: Path, kind: str) -> None:
    path = tmp_path / "scenario.json"
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "dev-zero":
        path.symlink_to("/dev/zero")
    else:
        path.mkdir()
    assert_clean_error(_simulate(path, tmp_path / "sessions"), "not a regular file")


def test_absurd_seconds(tmp_path: Path) -> None:
    path = _write(tmp_path, "{}")
    outcome = woz_app(
        "simulate",
        "--scenario",
        str(path),
        "--seconds",
        "1e300",
        "--out",
        str(tmp_path / "s"),
        timeout_s=60.0,
    )
    assert_clean_error(outcome, "--seconds", "max_duration_s")
