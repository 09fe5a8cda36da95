"""``woz-app render`` without ``--clip`` draws a character as its behaviour poses it."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pyrender")

from woz_app.commands.render import _pose
from woz_app.render.character_mesh import CharacterMesh, bundled_character_path


@pytest.fixture(scope="module")
def ada() -> CharacterMesh:
    path = bundled_character_path()
    if path is None:
        pytest.fail("no bundled character")
    from woz_app.character.character_file import load_character

    return CharacterMesh(load_character(path))


def _angle_deg(q: np.ndarray) -> float:
    return float(np.degrees(2 * np.arccos(min(1.0, abs(float(q[3]))))))


def test_without_clip_the_behaviour_lowers_the_arms_from_the_t_pose(ada: CharacterMesh) -> None:
    pose = _pose(ada, None, None, 0.0)
    # the rest pose is a T-pose; the idle behaviour brings the upper arms down by ~70°
    assert _angle_deg(pose.rotation("leftUpperArm")) > 45.0
    assert _angle_deg(pose.rotation("rightUpperArm")) > 45.0


def test_a_clip_wins_over_the_behaviour(ada: CharacterMesh) -> None:
    wave = _pose(ada, None, "wave", 1.0)
    idle = _pose(ada, None, None, 1.0)
    assert not np.allclose(wave.rotation("rightUpperArm"), idle.rotation("rightUpperArm"))
