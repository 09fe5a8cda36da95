"""A BVH whose joint names say nothing still drives a humanoid: the hierarchy's shape maps it.

Each BVH of the test data is copied with every joint renamed ``Bone_###`` (so no name matches),
then played on Ada.  The required humanoid bones are found from the shape of the hierarchy, and
the copy moves those bones exactly as the original does.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from woz_app.character.bvh import load_bvh
from woz_app.character.bvh_clip import bvh_frame
from woz_app.character.character_file import load_character
from woz_app.character.clip_files import load_clip
from woz_app.motion.keyframes import Keyframes
from woz_app.motion.names import REQUIRED_HUMANOID_BONES

ROOT = Path(__file__).resolve().parents[2]
BVH = ROOT / "tests" / "data" / "bvh"
FILES = ["cmu_12_01_walk.bvh", "01_01.bvh", "bvh_test2.bvh", "test_freebvh.bvh"]


def scrambled_copy(source: Path, out: Path) -> Path:
    """Write ``source`` with its ROOT/JOINT names replaced by ``Bone_000``, ``Bone_001``, …."""
    counter = iter(range(10_000))

    def rename(match: re.Match[str]) -> str:
        return f"{match.group(1)}Bone_{next(counter):03d}"

    out.write_text(re.sub(r"^(\s*(?:ROOT|JOINT)\s+)\S+", rename, source.read_text(), flags=re.M))
    return out


@pytest.fixture(scope="module")
def ada():
    return load_character(ROOT / "characters" / "ada")


@pytest.mark.parametrize("name", FILES)
def test_renamed_joints_still_give_the_required_bones(tmp_path, name):
    original = bvh_frame(load_bvh(BVH / name)).humanoid
    copy = bvh_frame(load_bvh(scrambled_copy(BVH / name, tmp_path / name))).humanoid
    assert not any(joint in original.values() for joint in copy.values())  # no name matched
    if REQUIRED_HUMANOID_BONES <= set(original):
        assert REQUIRED_HUMANOID_BONES <= set(copy)


@pytest.mark.parametrize("name", ["cmu_12_01_walk.bvh", "01_01.bvh", "bvh_test2.bvh"])
def test_a_renamed_bvh_moves_ada_as_the_original_does(tmp_path, ada, name):
    renamed = scrambled_copy(BVH / name, tmp_path / name)
    original = Keyframes(load_clip(BVH / name, target=ada.skeleton))
    copy = Keyframes(load_clip(renamed, target=ada.skeleton))
    found = set(bvh_frame(load_bvh(renamed)).humanoid)
    fingers_lost = any(
        b.startswith(("leftThumb", "leftIndex", "rightThumb", "rightIndex"))
        for b in set(bvh_frame(load_bvh(BVH / name)).humanoid) - found
    )
    # the shape finds no CMU thumb/index joints; the hand's rest direction then comes from
    # its own end, so the hands differ and only the other required bones are compared
    compared = REQUIRED_HUMANOID_BONES - ({"leftHand", "rightHand"} if fingers_lost else set())
    duration = min(original.duration, copy.duration)
    for t in np.linspace(0.0, duration, 7):
        a, b = original.sample(float(t)), copy.sample(float(t))
        for bone in sorted(compared & a.joints):
            qa, qb = a.rotation(bone), b.rotation(bone)
            assert min(np.abs(qa - qb).max(), np.abs(qa + qb).max()) < 1e-6, (bone, float(t))
        np.testing.assert_allclose(a.root_position, b.root_position, atol=1e-6)
