"""No T-pose on the desk or in ``woz-app render``: the relaxed stance is under every pose.

A bare model has no behaviour file, so the desk runs the built-in idle motion, which leaves
the arms to the character's relaxed stance.  The drawn pose's upper arms point 70–85° below
horizontal (the T-pose rest is 0°, RiggedFigure's A-pose rest 27°); with ``stance = "rest"``
the rest pose shows again.
"""

from __future__ import annotations

import math
import shutil

import numpy as np
import pytest

from woz_app.motion import Pose

MODELS = ["vrm/vrm1/basic_armature_vrm1.vrm", "vrm/vrm0/simple_morph.vrm", "gltf/RiggedFigure.glb"]


def arm_drop_deg(character, pose: Pose, side: str = "left") -> float:
    """Degrees below horizontal of the upper arm (shoulder joint → elbow) in ``pose``."""
    skeleton = character.skeleton
    globals_ = skeleton.pose_globals(pose)
    upper = globals_[int(skeleton.humanoid[f"{side}UpperArm"]), :3, 3]
    lower = globals_[int(skeleton.humanoid[f"{side}LowerArm"]), :3, 3]
    d = lower - upper
    return math.degrees(math.asin(-d[1] / float(np.linalg.norm(d))))


@pytest.mark.parametrize("rel", MODELS)
def test_the_desk_draws_a_bare_model_with_its_arms_down(make_desk, qtbot, testdata, rel):
    from woz_app.character.character_file import load_character

    character = load_character(testdata / rel)
    if "leftUpperArm" not in character.skeleton.humanoid:
        pytest.fail(f"{rel} has no humanoid arms")
    rest = arm_drop_deg(character, Pose.empty())
    assert rest < 40.0  # a T- or A-pose rest
    desk = make_desk(character=testdata / rel)
    view = desk.window.view
    qtbot.waitUntil(lambda: view.pose is not None or view.failure is not None, timeout=30_000)
    assert view.failure is None, view.failure
    for side in ("left", "right"):
        assert 70.0 <= arm_drop_deg(character, view.pose, side) <= 85.0


def test_render_without_a_behaviour_shows_the_stance_unless_rest_is_asked(tmp_path, testdata):
    from woz_app.character.character_file import load_character
    from woz_app.commands.render import _pose

    source = testdata / "gltf" / "RiggedFigure.glb"
    folder = tmp_path / "robot"
    folder.mkdir()
    shutil.copy(source, folder / source.name)
    (folder / "character.toml").write_text(f'model = "{source.name}"\n')
    character = load_character(folder)
    drawable = type("Drawable", (), {"character": character})()
    assert 70.0 <= arm_drop_deg(character, _pose(drawable, folder, None, 1.0)) <= 85.0
    (folder / "character.toml").write_text(f'model = "{source.name}"\nstance = "rest"\n')
    character = load_character(folder)
    drawable = type("Drawable", (), {"character": character})()
    rest = arm_drop_deg(character, Pose.empty())
    assert arm_drop_deg(character, _pose(drawable, folder, None, 1.0)) == pytest.approx(rest)
