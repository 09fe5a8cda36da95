"""A model's own clip played through the Pose path equals the file's animation on its nodes.

Two independent routes: (a) the glTF samplers evaluated on the file's own nodes
(``summary.deformed_vertices``, checked against a reference in test_gltf_conformance); (b) the
animation converted to a clip in the rest-relative convention (``gltf_clips``), sampled as
``Keyframes`` and applied by ``Skeleton.local_rotations``.  They must agree: this pins the
rotation convention end to end.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tests.paths import TESTDATA
from woz_app.character.character_file import load_character
from woz_app.character.deform import Deformer
from woz_app.character.gltf_clips import animation_clip
from woz_app.character.summary import deformed_vertices
from woz_app.motion.keyframes import Keyframes

CASES = [
    ("gltf/RiggedFigure.glb", "animation_0", 0.5),
    ("gltf/RiggedFigure.glb", "animation_0", 1.2),
    ("gltf/RiggedSimple.glb", "animation_0", 1.0),
    ("gltf/SimpleSkin.gltf", "animation_0", 2.25),
    ("gltf/MorphStressTest/MorphStressTest.gltf", "TheWave", 1.0),
]


@pytest.mark.parametrize(("rel", "clip", "t"), CASES)
def test_pose_path_reproduces_the_file_animation(rel: str, clip: str, t: float) -> None:
    path = TESTDATA / rel
    if not path.is_file():
        pytest.fail("test data missing from tests/data")
    char = load_character(path)
    expected = deformed_vertices(char, clip, t)
    pose = Keyframes(animation_clip(char, clip, joints="all")).sample(t)
    pos, _ = Deformer(char).deform_pose(pose)
    root = Rotation.from_quat(pose.root_rotation)
    got = root.apply(pos.astype(np.float64)) + pose.root_position
    np.testing.assert_allclose(got, expected, atol=2e-4)
