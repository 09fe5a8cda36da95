"""Hostile BVH files: ``woz-app check`` (and the desk's clip loading) refuse each with one line
naming the file, the line and the limit, in bounded memory and time (child processes under
RLIMIT_AS and a timeout, see :mod:`tests.hostile.bounded`), never quoting the file.

The bombs share one child capped at 1 GiB and the two cases of a character listing a bomb one
capped at 2 GiB (:func:`tests.hostile.bounded.run_batch`); the run with a FIFO and the one
reading ``/proc/self/environ`` (the environment the child started with) run alone."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

from tests.hostile.bounded import (
    Outcome,
    assert_clean_error,
    python_case,
    run_batch,
    woz_app,
    woz_app_case,
)

REPO = Path(__file__).resolve().parents[2]
_NO_LIMITS = {"WOZ_APP_LIMITS": ""}

HEADER = (
    "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 0\n}\nMOTION\nFrames: {n}\nFrame Time: 0.033\n"
)
ONE_CHANNEL = (
    "HIERARCHY\nROOT Hips\n{{\n  OFFSET 0 0 0\n  CHANNELS 1 Yrotation\n}}\nMOTION\n"
    "Frames: {n}\nFrame Time: {dt}\n{data}"
)


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def _lines_by_file(outcome: Outcome, paths: list[Path]) -> dict[Path, str]:
    """Check a run over several files: status 1, no traceback, one stderr line per file."""
    assert "Traceback" not in outcome.stderr, outcome.stderr[-3000:]
    assert outcome.returncode == 1, outcome.stderr
    lines = outcome.stderr_lines
    assert len(lines) == len(paths), outcome.stderr
    by_file = {p: line for p in paths for line in lines if line.startswith(f"{p}:")}
    assert set(by_file) == set(paths), outcome.stderr
    return by_file


@pytest.fixture(scope="module")
def bombs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[Outcome, Path]]:
    """The bomb cases in one child capped at 1 GiB: case → (outcome, the file checked)."""
    folder = tmp_path_factory.mktemp("bombs")
    bomb = _write(folder / "bomb.bvh", HEADER.replace("{n}", "300000000"))
    behaviour = _write(
        folder / "b.xml",
        '<Behaviour version="1">\n<Loop name="main"><Keyframes src="bomb.bvh"/></Loop>\n'
        "</Behaviour>\n",
    )
    raised = {"WOZ_APP_LIMITS": "bvh_max_frames=400000000,max_duration_s=1e9,max_array_mb=1e6"}
    cases = {
        "bomb": woz_app_case("check", str(bomb), env=_NO_LIMITS),
        "raised": woz_app_case("check", str(bomb), env=raised),
        "behaviour": woz_app_case("check", str(behaviour), env=_NO_LIMITS),
    }
    outcomes = run_batch(cases, memory_mb=1024, timeout_s=180)
    files = {"bomb": bomb, "raised": bomb, "behaviour": behaviour}
    return {name: (outcomes[name], files[name]) for name in cases}


def test_a_94_byte_file_declaring_300_million_frames(bombs) -> None:
    outcome, path = bombs["bomb"]
    assert path.stat().st_size < 100
    assert_clean_error(
        outcome,
        f"{path}:8: 'Frames: 300000000'",
        "bvh_max_frames=1000000",
        "WOZ_APP_LIMITS=bvh_max_frames",
    )


def test_raised_limits_still_count_the_data_before_allocating(bombs) -> None:
    outcome, path = bombs["raised"]
    assert_clean_error(
        outcome,
        f"{path}:",
        "truncated",
        "'Frames: 300000000' but data for only 0 frames",
    )


def test_the_environment_through_a_bvh_symlink_is_never_printed(tmp_path: Path) -> None:
    link = tmp_path / "env.bvh"
    link.symlink_to("/proc/self/environ")
    canary = "canary-7f3a9c-do-not-print"
    line = assert_clean_error(
        woz_app("check", str(link), timeout_s=60, env={"WOZ_CANARY": canary, **_NO_LIMITS}),
        f"{link}:1:1: expected 'HIERARCHY'",
    )
    assert canary not in line
    assert "WOZ_CANARY" not in line


# (file name, text, needles after "<file>:")
BAD_FILES = [
    ("tera", HEADER.replace("{n}", "1000000000000"), ["8: ", "bvh_max_frames"]),
    ("truncated", ONE_CHANNEL.format(n=500_000, dt="0.1", data="1\n2\n"), ["11: ", "truncated"]),
    (
        "nan_value",
        ONE_CHANNEL.format(n=3, dt="0.1", data="1\nnan\n3\n"),
        ["11:1: ", "not a finite number"],
    ),
    (
        "overflow_value",
        ONE_CHANNEL.format(n=2, dt="0.1", data="1\n1e309\n"),
        ["11:1: ", "not a finite number"],
    ),
    ("nan_frame_time", ONE_CHANNEL.format(n=1, dt="nan", data="1\n"), ["9: ", "frame time"]),
    ("zero_frame_time", ONE_CHANNEL.format(n=1, dt="0", data="1\n"), ["9: ", "positive"]),
    (
        "a_month",
        ONE_CHANNEL.format(n=2, dt="2600000", data="1\n2\n"),
        ["9: ", "max_duration_s=86400"],
    ),
    (
        "secret_first_line",
        "PATH=/usr/bin:/secret HOME=/root TOKEN=hunter2\n",
        ["1:1: ", "expected 'HIERARCHY'"],
    ),
]


def test_bad_counts_values_and_times_each_give_one_line(tmp_path: Path) -> None:
    paths = [_write(tmp_path / f"{name}.bvh", text) for name, text, _ in BAD_FILES]
    fifo = tmp_path / "fifo.bvh"
    os.mkfifo(fifo)
    by_file = _lines_by_file(
        woz_app("check", *map(str, [*paths, fifo]), memory_mb=1024, timeout_s=60, env=_NO_LIMITS),
        [*paths, fifo],
    )
    for path, (_, _, needles) in zip(paths, BAD_FILES, strict=True):
        line = by_file[path]
        assert line.startswith(f"{path}:{needles[0]}"), line
        for needle in needles[1:]:
            assert needle in line, (needle, line)
    assert "hunter2" not in by_file[paths[-1]]
    assert "not a regular file" in by_file[fifo]


def _character_with_bomb(tmp_path: Path) -> Path:
    folder = tmp_path / "ada"
    shutil.copytree(REPO / "characters" / "ada", folder)
    _write(folder / "clips" / "bomb.bvh", HEADER.replace("{n}", "300000000"))
    toml = folder / "character.toml"
    toml.write_text(toml.read_text().replace("[clips]\n", '[clips]\nbomb = "clips/bomb.bvh"\n'))
    return folder


DESK_CLIPS = """
from woz_app.character.character_file import load_character
from woz_app.character.clip_files import character_clips_all
clips, problems = character_clips_all(load_character({folder!r}))
print(len(clips), "clips")
for p in problems:
    print(p)
"""


@pytest.fixture(scope="module")
def character(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Outcome, Outcome]:
    """Ada listing the bomb in her clips, checked and loaded in one child capped at 2 GiB."""
    folder = _character_with_bomb(tmp_path_factory.mktemp("character"))
    cases = {
        "check": woz_app_case("check", str(folder), env=_NO_LIMITS),
        "desk": python_case(DESK_CLIPS.format(folder=str(folder)), env=_NO_LIMITS),
    }
    outcomes = run_batch(cases, memory_mb=2048, timeout_s=180)
    return folder, outcomes["check"], outcomes["desk"]


def test_a_character_listing_the_bvh_in_its_clips_fails_its_check(character) -> None:
    folder, outcome, _ = character
    assert_clean_error(
        outcome,
        f"{folder / 'character.toml'}: [clips] clip 'bomb': ",
        "bomb.bvh:8: 'Frames: 300000000'",
        "bvh_max_frames",
    )


def test_the_desk_s_clip_list_reports_the_bvh_instead_of_crashing(character) -> None:
    _, _, outcome = character
    assert outcome.returncode == 0, outcome.stderr[-3000:]
    lines = outcome.stdout.strip().splitlines()
    assert lines[0] == "21 clips"
    assert len(lines) == 2 and lines[1].startswith("clip 'bomb': ")
    assert "bvh_max_frames" in lines[1]


def test_a_behaviour_playing_the_bvh_fails_with_the_clip_s_line(bombs) -> None:
    outcome, path = bombs["behaviour"]
    assert_clean_error(
        outcome,
        f"{path}:2 <Keyframes> attribute 'src': cannot load the clip: ",
        "bomb.bvh:8:",
        "bvh_max_frames",
    )
