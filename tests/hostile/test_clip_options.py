"""Hostile ``[clips]`` options: ``woz-app check`` answers each with one line, no traceback.

Each case is Ada's folder (copied) whose ``character.toml`` lists a clip with a bad option or a
clip that cannot play on her: a misspelt option, values TOML allows but a clip cannot use
(``nan``, ``inf``, a huge factor), a ``trim`` outside the clip, and a BVH whose skeleton has
no humanoid bones to match.  All cases run in one bounded child
(:func:`tests.hostile.bounded.run_batch`).
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from tests.hostile.bounded import Outcome, assert_clean_error, run_batch, woz_app_case

REPO = Path(__file__).resolve().parents[2]
WALK = REPO / "tests" / "data" / "bvh" / "cmu_12_01_walk.bvh"
_SNAKE = (
    "HIERARCHY\nROOT Base\n{\n OFFSET 0 0 0\n"
    " CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
    " JOINT Seg1\n {\n  OFFSET 0 10 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n"
    "  End Site\n  {\n   OFFSET 0 10 0\n  }\n }\n}\n"
    "MOTION\nFrames: 2\nFrame Time: 0.1\n0 0 0 0 0 0 0 0 0\n0 0 0 5 0 0 5 0 0\n"
)


def _ada_with(tmp_path: Path, entry: str) -> Path:
    folder = tmp_path / "ada"
    shutil.copytree(REPO / "characters" / "ada", folder)
    shutil.copy(WALK, folder / "clips" / "walk.bvh")
    (folder / "clips" / "snake.bvh").write_text(_SNAKE, encoding="utf-8")
    toml = folder / "character.toml"
    toml.write_text(toml.read_text().replace("[clips]\n", f"[clips]\nx = {entry}\n"))
    return folder


CASES = [
    ('{ file = "clips/walk.bvh", heding = 90 }',
     ["clips.x.heding", "did you mean 'heading'?"]),
    ('{ file = "clips/walk.bvh", scale = nan }', ["clips.x.scale", "positive finite"]),
    ('{ file = "clips/walk.bvh", heading = -inf }', ["clips.x.heading", "finite"]),
    ('{ file = "clips/walk.bvh", scale = 1e308 }', ["clips.x.scale", "at most 100"]),
    ('{ file = "clips/walk.bvh", trim = [1e308, 2e308] }', ["clips.x.trim", "finite"]),
    ('{ file = "clips/walk.bvh", trim = [100, 1e300] }',
     ["[clips] clip 'x'", "walk.bvh", "lies outside the clip"]),
    ('"clips/snake.bvh"',
     ["[clips] clip 'x'", "snake.bvh", "matches only 1 of", "missing: spine, head"]),
    ('{ file = "clips/walk.bvh", root = { deep = { deeper = 1 } } }',
     ["clips.x.root", "must be one of keep, in_place, horizontal"]),
]  # fmt: skip


@pytest.fixture(scope="module")
def batch(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Outcome]:
    """``woz-app check`` of each case's folder, all in one bounded child: entry → outcome."""
    cases = {
        entry: woz_app_case("check", str(_ada_with(tmp_path_factory.mktemp("case"), entry)))
        for entry, _ in CASES
    }
    return run_batch(cases, timeout_s=90.0 * len(cases))


@pytest.mark.parametrize(("entry", "needles"), CASES)
def test_bad_clip_options_give_one_line(batch, entry: str, needles: list[str]) -> None:
    assert_clean_error(batch[entry], *needles)
