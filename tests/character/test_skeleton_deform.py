"""The rotation convention, rest identity, LBS/morph maths and expression semantics."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from tests.paths import TESTDATA
from woz_app.character.character_file import load_character
from woz_app.character.deform import Deformer
from woz_app.character.model import (
    Character,
    Expression,
    MeshNode,
    MorphBind,
    MorphTarget,
    Override,
    Primitive,
    Skin,
)
from woz_app.character.skeleton import Skeleton
from woz_app.motion.pose import Pose


def _quat(axis: str, deg: float) -> np.ndarray:
    return Rotation.from_euler(axis, deg, degrees=True).as_quat()


def _rig() -> Character:
    """hips → spine → head, with twisted local axes (as DCC exports have), one skinned mesh."""
    rots = [_quat("z", 90), _quat("y", -130), _quat("x", 70)]
    skel = Skeleton(
        ["Hips", "Spine", "Head"],
        [-1, 0, 1],
        [[0, 1, 0], [0.0, 0.0, 0.3], [0.2, 0.1, 0.0]],
        rots,
        None,
        humanoid={"hips": 0, "spine": 1, "head": 2},
    )
    g = skel.rest_global
    ibm = np.linalg.inv(g)
    # vertices: one at each joint plus one in front of the head
    head = g[2, :3, 3]
    verts = np.array([g[0, :3, 3], g[1, :3, 3], head, head + np.array([0.0, 0.0, 0.1])], np.float32)
    joints = np.array([[0, 0, 0, 0], [1, 0, 0, 0], [2, 0, 0, 0], [2, 1, 0, 0]])
    weights = np.array([[1, 0, 0, 0], [1, 0, 0, 0], [1, 0, 0, 0], [1, 0, 0, 0]], np.float32)
    target = MorphTarget(np.array([[0, 0, 0], [0, 0, 0], [0, 0, 0], [0, 0.05, 0]], np.float32))
    prim = Primitive(
        verts,
        None,
        None,
        None,
        joints,
        weights,
        np.array([[0, 1, 2], [1, 2, 3]], np.uint32),
        None,
        (target, target),
    )
    mesh = MeshNode("body", 0, 0, 0, (prim,), ("smile_shape", "aa_shape"), np.zeros(2))
    exprs = {
        "happy": Expression("happy", True, (MorphBind(0, 0, 1.0),)),
        "aa": Expression("aa", True, (MorphBind(0, 1, 1.0),)),
        "surprised": Expression(
            "surprised", True, (), is_binary=True, override_mouth=Override.BLOCK
        ),
        "relaxed": Expression("relaxed", True, (), override_mouth=Override.BLEND),
    }
    return Character("rig", None, "gltf", skel, (Skin("s", np.arange(3), ibm),), (mesh,), (), exprs)


def test_rest_relative_identity_gives_bind_pose() -> None:
    char = _rig()
    d = Deformer(char)
    pos, _ = d.deform_pose(Pose.neutral())
    np.testing.assert_allclose(pos, char.meshes[0].primitives[0].positions, atol=1e-6)
    np.testing.assert_allclose(
        char.skeleton.local_rotations(Pose.neutral()), char.skeleton.rest.rotations, atol=1e-12
    )


def test_head_pitch_nods_down_on_any_local_axes() -> None:
    char = _rig()
    d = Deformer(char)
    pos, _ = d.deform_pose(Pose.from_channels(rotations={"head": _quat("x", 10)}))
    front = pos[3] - pos[2]
    # +10° about world X turns the head's front (+Z) towards −Y
    np.testing.assert_allclose(
        front, [0, -0.1 * np.sin(np.radians(10)), 0.1 * np.cos(np.radians(10))], atol=1e-6
    )


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-170, 170), min_size=6, max_size=6))
def test_world_deltas_compose_down_the_chain(angles: list[float]) -> None:
    char = _rig()
    skel = char.skeleton
    q_spine = Rotation.from_euler("xyz", angles[:3], degrees=True)
    q_head = Rotation.from_euler("xyz", angles[3:], degrees=True)
    pose = Pose.from_channels(rotations={"spine": q_spine.as_quat(), "head": q_head.as_quat()})
    local = skel.local_rotations(pose)
    delta = Rotation.from_quat(skel.world_rotation_delta(2, local))
    expected = q_spine * q_head
    assert (delta * expected.inv()).magnitude() == pytest.approx(0.0, abs=1e-6)
    # and the head joint's world position moves by the spine delta about the spine joint
    g = skel.global_matrices(type(skel.rest)(skel.rest.translations, local, skel.rest.scales))
    spine_p, head_p = skel.rest_global[1, :3, 3], skel.rest_global[2, :3, 3]
    np.testing.assert_allclose(g[2, :3, 3], spine_p + q_spine.apply(head_p - spine_p), atol=1e-9)


def test_expression_semantics_binary_and_overrides() -> None:
    d = Deformer(_rig())
    w = d.target_weights(Pose.from_channels(weights={"happy": 1.7, "aa": 0.6}))
    np.testing.assert_allclose(w, [1.0, 0.6])  # clamped to [0, 1]
    # a binary overriding expression below 0.5 outputs 0: no effect
    w = d.target_weights(Pose.from_channels(weights={"aa": 0.6, "surprised": 0.4}))
    np.testing.assert_allclose(w, [0.0, 0.6])
    # above 0.5 it blocks the mouth group
    w = d.target_weights(Pose.from_channels(weights={"aa": 0.6, "surprised": 0.6}))
    np.testing.assert_allclose(w, [0.0, 0.0])
    # blend multiplies the mouth group by 1 − weight
    w = d.target_weights(Pose.from_channels(weights={"aa": 0.6, "relaxed": 0.25}))
    np.testing.assert_allclose(w, [0.0, 0.45])
    # direct target names still work
    w = d.target_weights(Pose.from_channels(weights={"smile_shape": 0.3}))
    np.testing.assert_allclose(w, [0.3, 0.0])


def test_morph_then_skin_matches_the_formula() -> None:
    char = _rig()
    d = Deformer(char)
    pose = Pose.from_channels(rotations={"spine": _quat("y", 30)}, weights={"aa": 0.5})
    pos, nrm = d.deform_pose(pose)
    skel = char.skeleton
    g = skel.pose_globals(pose)
    prim = char.meshes[0].primitives[0]
    base = prim.positions + 0.5 * prim.targets[1].positions
    jm = g @ char.skins[0].inverse_bind
    expected = np.array(
        [(jm[j[0]] @ np.r_[v, 1.0])[:3] for v, j in zip(base, prim.joints, strict=True)]
    )
    np.testing.assert_allclose(pos, expected, atol=1e-5)
    np.testing.assert_allclose(np.linalg.norm(nrm, axis=1), 1.0, atol=1e-5)


def test_real_file_pose_rotates_arm_about_world_axis() -> None:
    path = TESTDATA / "vrm" / "vrm1" / "basic_armature_vrm1.vrm"
    if not path.is_file():
        pytest.fail("test data missing from tests/data")
    char = load_character(path)
    skel = char.skeleton
    arm = skel.humanoid["leftUpperArm"]
    hand = skel.humanoid["leftHand"]
    pose = Pose.from_channels(rotations={"leftUpperArm": _quat("z", -90)})
    g = skel.pose_globals(pose)
    shoulder = skel.rest_global[arm, :3, 3]
    rest_hand = skel.rest_global[hand, :3, 3]
    expected = shoulder + Rotation.from_euler("z", -90, degrees=True).apply(rest_hand - shoulder)
    np.testing.assert_allclose(g[hand, :3, 3], expected, atol=1e-6)
    assert g[hand, 1, 3] < rest_hand[1] - 0.05  # the arm hangs down
