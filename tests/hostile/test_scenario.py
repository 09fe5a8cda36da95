"""Hostile scenario files: ``woz-app simulate`` stays bounded and answers in one clear line.

The scenario is read before the character, so every case here fails fast, without loading a
model; no case may leave a session folder behind.  The cases that cannot hang run in one
bounded child (:func:`tests.hostile.bounded.run_batch`); the FIFO and device cases run alone.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from tests.hostile.bounded import Outcome, assert_clean_error, run_batch, woz_app, woz_app_case


def _simulate_args(scenario: Path | str, out: Path, *extra: str) -> list[str]:
    return ["simulate", "--scenario", str(scenario), "--seconds", "1", "--out", str(out), *extra]


def _simulate(scenario: Path | str, out: Path, *extra: str, **env: str):
    return woz_app(*_simulate_args(scenario, out, *extra), env=env, timeout_s=60.0)


def _write(folder: Path, content: bytes | str) -> Path:
    path = folder / "scenario.json"
    if isinstance(content, str):
        content = content.encode()
    path.write_bytes(content)
    return path


CONTENT = {
    "deep": ("[" * 150_000 + "]" * 150_000, ("scenario.json", "max_json_depth", "WOZ_APP_LIMITS")),
    "brackets": ("[" * 300_000, ("scenario.json", "300000 entries", "max_scenario_entries=200000")),
    "binary": (
        b"\x80\x81\x82" + bytes(range(256)),
        ("scenario.json", "not UTF-8 text", "offset 0"),
    ),
    "nan": ('{"speaking": [[NaN, 1]]}', ("scenario.json", "not valid JSON", "NaN")),
    "overflow": ('{"speaking": [[0, 1e999]]}', ("speaking[0]", "t_end must be a finite number")),
    "long-int": ('{"speaking": [[0, 1' + "0" * 5000 + "]]}", ("scenario.json", "not valid JSON")),
    "long-id": (
        json.dumps({"utterances": [[0, "x" * 5_000_000]]}),
        ("utterances[0]", "there is no utterance"),
    ),
}


@pytest.fixture(scope="module")
def batch(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[Outcome, Path, Path]]:
    """Every case that cannot hang, run in one bounded child: name → (outcome, file, out)."""
    cases, places = {}, {}

    def add(name: str, content: bytes | str, *extra: str, **env: str) -> None:
        folder = tmp_path_factory.mktemp(name)
        path, out = _write(folder, content), folder / "sessions"
        cases[name] = woz_app_case(*_simulate_args(path, out, *extra), env=env)
        places[name] = (path, out)

    for name, (content, _) in CONTENT.items():
        add(name, content)
    points = [[k * 0.01, 0.0, 1.6, 1.0] for k in range(1001)]
    add("path-points", json.dumps({"participant": {"path": points}}),
        WOZ_APP_LIMITS="max_scenario_entries=1000")  # fmt: skip
    add("large", '{"description": "' + "x" * 40_000 + '"}', WOZ_APP_LIMITS="max_text_mb=0.01")
    add("folder", "{}")
    add("seconds", "{}")
    path, out = places["folder"]
    path.unlink()
    path.mkdir()
    path, out = places["seconds"]
    cases["seconds"] = woz_app_case(
        "simulate", "--scenario", str(path), "--seconds", "1e300", "--out", str(out)
    )
    outcomes = run_batch(cases, timeout_s=240.0)
    return {name: (outcomes[name], *places[name]) for name in cases}


@pytest.mark.parametrize("name", list(CONTENT))
def test_hostile_content(batch, name: str) -> None:
    outcome, _, out = batch[name]
    line = assert_clean_error(outcome, *CONTENT[name][1])
    assert len(line) < 400  # a hostile value is never echoed whole
    assert "\\x" not in line
    assert not out.exists()


def test_too_many_path_points(batch) -> None:
    outcome, _, _ = batch["path-points"]
    assert_clean_error(outcome, "more than 1000 entries", "max_scenario_entries=1000")


def test_a_file_larger_than_the_limit(batch) -> None:
    outcome, path, _ = batch["large"]
    line = assert_clean_error(outcome, "max_text_mb", "scenario file")
    assert str(path) in line


@pytest.mark.parametrize("kind", ["fifo", "dev-zero", "folder"])
def test_not_a_regular_file(tmp_path: Path, batch, kind: str) -> None:
    if kind == "folder":
        outcome = batch["folder"][0]
    else:  # each alone: a regression here could hang or read without end
        path = tmp_path / "scenario.json"
        if kind == "fifo":
            os.mkfifo(path)
        else:
            path.symlink_to("/dev/zero")
        outcome = _simulate(path, tmp_path / "sessions")
    assert_clean_error(outcome, "not a regular file")


def test_absurd_seconds(batch) -> None:
    outcome, _, _ = batch["seconds"]
    assert_clean_error(outcome, "--seconds", "max_duration_s")
