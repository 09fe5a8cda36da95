"""Humanoid mapping that does not give up: tokens, then the skeleton's shape.

The real skeletons of ``tests/data`` (VRM humanoids, a Mixamo, a CMU and a Biovision BVH) are
renamed to robot styles and to random strings; the mapping must still find the bones the
original names (or the VRM file) gave.  A quadruped and broken hierarchies must come out as
not humanoid without raising.
"""

from __future__ import annotations

import random
import string

import numpy as np
import numpy.typing as npt
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.paths import TESTDATA
from woz_app.character.bvh import load_bvh
from woz_app.character.gltf import load_model
from woz_app.character.humanoid import (
    guess_humanoid,
    match_humanoid,
    name_tokens,
    token_side,
)
from woz_app.character.humanoid_structure import infer_structure
from woz_app.motion.names import REQUIRED_HUMANOID_BONES

Rig = tuple[list[str], list[int], npt.NDArray[np.float64], dict[str, str]]

SKELETONS = [
    "vrm/vrm1/basic_armature_vrm1.vrm",
    "vrm/vrm1/expression_migration.vrm",
    "vrm/vrm1/modifier_shapekey_vrm1.vrm",
    "vrm/vrm0/custom_normal.vrm",
    "vrm/vrm0/simple_morph.vrm",
    "vrm/addon/material.vrm",
    "bvh/01_01.bvh",
    "bvh/cmu_12_01_walk.bvh",
    "bvh/test_freebvh.bvh",
    "bvh/bvh_test2.bvh",
]
CORE = [
    "hips", "spine", "chest", "upperChest", "neck", "head",
    "leftUpperArm", "leftLowerArm", "leftHand", "rightUpperArm", "rightLowerArm", "rightHand",
    "leftUpperLeg", "leftLowerLeg", "leftFoot", "rightUpperLeg", "rightLowerLeg", "rightFoot",
]  # fmt: skip


def _rig(rel: str) -> Rig:
    """Names, parents, rest positions (Y up) and the reference mapping of a test file."""
    path = TESTDATA / rel
    if path.suffix == ".bvh":
        bvh = load_bvh(path)
        names = list(bvh.names)
        return names, list(bvh.parents), bvh.rest_positions(), guess_humanoid(names, bvh.parents)
    skel = load_model(path).skeleton
    pos = np.asarray(skel.rest_global[:, :3, 3], dtype=np.float64)
    return list(skel.names), [int(p) for p in skel.parents], pos, skel.humanoid_names


def _robot_names(names: list[str], reference: dict[str, str]) -> list[str]:
    """``jnt_<limb>_<L|R>_<nn>`` by limb and side, ``jnt_body_<nn>`` for the rest."""
    bone_of = {joint: bone for bone, joint in reference.items()}
    counts: dict[str, int] = {}
    out = []
    for name in names:
        bone = bone_of.get(name, "")
        side = "L" if bone.startswith("left") else "R" if bone.startswith("right") else ""
        limb = "leg" if any(w in bone for w in ("Leg", "Foot", "Toes")) else "arm" if side else ""
        key = f"jnt_{limb}_{side}" if side else "jnt_body"
        counts[key] = counts.get(key, 0) + 1
        out.append(f"{key}_{counts[key]:02d}")
    return out


def _expected(reference: dict[str, str], rename: dict[str, str]) -> dict[str, str]:
    return {b: rename[reference[b]] for b in CORE if b in reference}


# --------------------------------------------------------------------- (a) robot styles
@pytest.mark.parametrize("rel", SKELETONS)
@pytest.mark.parametrize("style", ["bone_number", "jnt_limb_side"])
def test_robot_names_recover_the_core_bones(rel: str, style: str) -> None:
    names, parents, pos, reference = _rig(rel)
    assert REQUIRED_HUMANOID_BONES <= set(reference)
    if style == "bone_number":
        new = [f"Bone_{i:03d}" for i in range(len(names))]
    else:
        new = _robot_names(names, reference)
    rename = dict(zip(names, new, strict=True))
    before = guess_humanoid(new, parents)
    got = match_humanoid(new, parents, pos)
    expected = _expected(reference, rename)
    assert {b: got.bones.get(b) for b in expected} == expected
    assert len(before) < len(REQUIRED_HUMANOID_BONES)  # names alone give up on these
    assert set(got.methods.values()) <= {"name", "structure"}


# --------------------------------------------------------------------- (b) scrambled
@pytest.mark.parametrize("rel", SKELETONS)
def test_scrambled_and_shuffled_skeleton_recovers_the_required_bones(rel: str) -> None:
    names, parents, pos, reference = _rig(rel)
    rng = random.Random(rel)
    order = list(range(len(names)))
    rng.shuffle(order)  # joints in any order: children may come before their parents
    new_index = {old: new for new, old in enumerate(order)}
    scrambled = ["".join(rng.choices(string.ascii_letters, k=8)) for _ in names]
    new_names = [scrambled[old] for old in order]
    new_parents = [new_index[parents[old]] if parents[old] >= 0 else -1 for old in order]
    new_pos = pos[order]
    got = match_humanoid(new_names, new_parents, new_pos)
    rename = dict(zip(names, scrambled, strict=True))
    for bone in REQUIRED_HUMANOID_BONES:
        assert got.bones.get(bone) == rename[reference[bone]], bone
        assert got.methods[bone] == "structure"


@pytest.mark.parametrize("rel", ["bvh/01_01.bvh", "vrm/vrm1/basic_armature_vrm1.vrm"])
def test_a_model_facing_minus_z_keeps_its_own_left(rel: str) -> None:
    """Turned 180° about Y (toes to −Z), the left arm is still the one the names say."""
    names, parents, pos, reference = _rig(rel)
    turned = pos * np.array([-1.0, 1.0, -1.0])
    got = infer_structure(parents, turned)
    for bone in ("leftUpperArm", "leftHand", "rightUpperLeg", "leftFoot"):
        assert names[got[bone]] == reference[bone], bone


def test_fingers_follow_the_thumb_and_front_to_back_order() -> None:
    names, parents, pos, reference = _rig("vrm/vrm1/basic_armature_vrm1.vrm")
    got = {b: names[j] for b, j in infer_structure(parents, pos).items()}
    fingers = {b: j for b, j in reference.items() if any(f in b for f in ("Thumb", "Index",
               "Middle", "Ring", "Little"))}  # fmt: skip
    assert len(fingers) == 30
    assert {b: got.get(b) for b in fingers} == fingers


# --------------------------------------------------------------------- names stay first
def test_structure_fills_only_what_names_missed() -> None:
    names, parents, pos, _ = _rig("bvh/01_01.bvh")
    names = [n if n not in ("LeftArm", "RightForeArm", "Head") else f"x{i}" for i, n in
             enumerate(names)]  # fmt: skip
    got = match_humanoid(names, parents, pos)
    assert got.methods["hips"] == "name"
    assert got.methods["leftUpperArm"] == "structure"
    assert got.bones["leftUpperArm"] == names[18]
    assert got.methods["rightLowerArm"] == "structure"
    assert got.methods["head"] == "structure"
    assert got.bones["head"] == names[16]
    assert got.methods["leftThumbMetacarpal"] == "name"  # "LThumb": structure has no fingers
    assert len(set(got.bones.values())) == len(got.bones)


def test_a_wrong_looking_name_is_never_overwritten() -> None:
    names, parents, pos, _ = _rig("bvh/01_01.bvh")
    names = ["Head" if n == "Hips" else "Hips" if n == "Head" else n for n in names]
    got = match_humanoid(names, parents, pos)
    assert got.bones["hips"] == "Hips"  # the head joint: kept although the shape disagrees
    assert got.methods["hips"] == "name"
    assert list(got.bones.values()).count("Hips") == 1  # and not reused by the structure


def test_loaded_gltf_robot_gets_its_limbs_and_reports_how() -> None:
    character = load_model(TESTDATA / "gltf/RiggedFigure.glb")
    assert REQUIRED_HUMANOID_BONES <= set(character.humanoid)
    assert character.humanoid["leftHand"] == "arm_joint_L_3"
    assert character.humanoid["rightFoot"] == "leg_joint_R_3"
    assert character.humanoid["hips"] == "torso_joint_1"
    assert character.humanoid_source["neck"] == "name"
    assert character.humanoid_source["leftUpperArm"] == "structure"
    assert set(character.humanoid_source) == set(character.humanoid)


def test_vrm_humanoid_is_reported_as_from_the_file() -> None:
    character = load_model(TESTDATA / "vrm/vrm1/expression_migration.vrm")
    assert set(character.humanoid_source.values()) == {"vrm"}
    assert set(character.humanoid_source) == set(character.humanoid)


# --------------------------------------------------------------------- (c) not humanoid
def _quadruped() -> tuple[list[int], npt.NDArray[np.float64]]:
    """A dog-like rig: pelvis, level spine along +Z, four legs, a raised neck, a tail."""
    joints: list[tuple[int, tuple[float, float, float]]] = [(-1, (0.0, 0.6, 0.0))]  # pelvis

    def chain(parent: int, points: list[tuple[float, float, float]]) -> int:
        for p in points:
            joints.append((parent, p))
            parent = len(joints) - 1
        return parent

    chest = chain(0, [(0.0, 0.62, 0.3), (0.0, 0.63, 0.6)])
    chain(chest, [(0.0, 0.75, 0.75), (0.0, 0.9, 0.85), (0.0, 0.88, 1.0)])  # neck, head, nose
    chain(0, [(0.0, 0.62, -0.2), (0.0, 0.65, -0.4)])  # tail
    for x in (-0.12, 0.12):
        chain(0, [(x, 0.5, 0.0), (x, 0.3, -0.05), (x, 0.05, 0.0), (x, 0.0, 0.05)])
        chain(chest, [(x, 0.5, 0.6), (x, 0.3, 0.62), (x, 0.05, 0.6), (x, 0.0, 0.65)])
    return [p for p, _ in joints], np.array([q for _, q in joints])


def test_quadruped_is_not_humanoid() -> None:
    parents, pos = _quadruped()
    assert infer_structure(parents, pos) == {}
    names = [f"Bone_{i:03d}" for i in range(len(parents))]
    got = match_humanoid(names, parents, pos)
    assert not REQUIRED_HUMANOID_BONES <= set(got.bones)
    assert len(got.bones) <= 2


@pytest.mark.parametrize(
    ("parents", "positions"),
    [
        ([], np.zeros((0, 3))),
        ([-1], np.zeros((1, 3))),
        ([-1, 0, 0, 0], np.zeros((4, 3))),  # every joint at one point
        ([1, 0, 1, 2], np.arange(12.0).reshape(4, 3)),  # a cycle, no root
        ([-1, 5, 9, 0], np.arange(12.0).reshape(4, 3)),  # parents out of range
        ([-1, 0, 1, 2, 3], np.array([[0, i, 0] for i in range(5)], float)),  # a single chain
    ],
)
def test_odd_hierarchies_give_no_humanoid_and_do_not_raise(
    parents: list[int], positions: npt.NDArray[np.float64]
) -> None:
    assert infer_structure(parents, positions) == {}
    names = [f"j{i}" for i in range(len(parents))]
    assert match_humanoid(names, parents, positions).bones == {}


def test_positions_of_the_wrong_shape_are_ignored() -> None:
    got = match_humanoid(["Hips", "Spine"], [-1, 0], np.zeros((5, 3)))
    assert got.bones == {"hips": "Hips", "spine": "Spine"}
    assert got.methods == {"hips": "name", "spine": "name"}


# --------------------------------------------------------------------- (d) tokens
@pytest.mark.parametrize(
    ("name", "tokens"),
    [
        ("mixamorig:LeftUpLeg", ["left", "up", "leg"]),
        ("Armature|Bone.L", ["bone", "l"]),
        ("jnt_arm_L_02", ["jnt", "arm", "l", "02"]),
        ("LThumb", ["l", "thumb"]),
        ("Bip01 R Forearm", ["bip", "01", "r", "forearm"]),
        ("thumb.01.L", ["thumb", "01", "l"]),
        ("RtUpperArm", ["rt", "upper", "arm"]),
        ("J_Bip_C_Spine", ["j", "bip", "c", "spine"]),
        ("upperarm-twist_01_r", ["upperarm", "twist", "01", "r"]),
        ("HeadTop_End", ["head", "top", "end"]),
        ("", []),
    ],
)
def test_name_tokens(name: str, tokens: list[str]) -> None:
    assert name_tokens(name) == tokens


@pytest.mark.parametrize(
    ("tokens", "side", "rest"),
    [
        (["l", "thumb"], "left", ["thumb"]),
        (["upper", "arm", "r"], "right", ["upper", "arm"]),
        (["jnt", "arm", "l", "02"], "left", ["jnt", "arm", "02"]),
        (["lf", "elbow"], "left", ["elbow"]),
        (["rt", "knee"], "right", ["knee"]),
        (["leftarm"], "left", ["arm"]),
        (["rightfoot"], "right", ["foot"]),
        (["lft", "wrist"], "left", ["wrist"]),
        (["spine", "01"], "", ["spine", "01"]),
        (["leg"], "", ["leg"]),
    ],
)
def test_token_side(tokens: list[str], side: str, rest: list[str]) -> None:
    assert token_side(tokens) == (side, rest)


ROBOT = [
    "Root", "Pelvis", "Torso_01", "Torso_02", "Neck_Jnt", "Head_Jnt", "Lf_Clavicle",
    "Lf_UpperArm", "Lf_Fore_Arm", "Lf_Wrist", "Rt_Clavicle", "Rt_UpperArm", "Rt_Fore_Arm",
    "Rt_Wrist", "jnt_thigh_lft", "jnt_shin_lft", "jnt_ankle_lft", "jnt_ball_lft",
    "jnt_thigh_rgt", "jnt_shin_rgt", "jnt_ankle_rgt", "Lf_Thumb_01", "Lf_Index_Proximal",
    "Rt_Arm_Twist", "Lf_Hand_End",
]  # fmt: skip


@pytest.mark.parametrize(
    ("bone", "joint"),
    [
        ("hips", "Pelvis"), ("spine", "Torso_01"), ("chest", "Torso_02"), ("neck", "Neck_Jnt"),
        ("head", "Head_Jnt"), ("leftShoulder", "Lf_Clavicle"), ("leftUpperArm", "Lf_UpperArm"),
        ("leftLowerArm", "Lf_Fore_Arm"), ("leftHand", "Lf_Wrist"),
        ("rightLowerArm", "Rt_Fore_Arm"), ("leftUpperLeg", "jnt_thigh_lft"),
        ("leftLowerLeg", "jnt_shin_lft"), ("leftFoot", "jnt_ankle_lft"),
        ("leftToes", "jnt_ball_lft"), ("rightFoot", "jnt_ankle_rgt"),
        ("leftThumbMetacarpal", "Lf_Thumb_01"), ("leftIndexProximal", "Lf_Index_Proximal"),
    ],
)  # fmt: skip
def test_token_names_of_a_robot_rig(bone: str, joint: str) -> None:
    got = guess_humanoid(ROBOT)
    assert got.get(bone) == joint
    assert "Rt_Arm_Twist" not in got.values()
    assert "Lf_Hand_End" not in got.values()


def test_ambiguous_token_claims_claim_nothing() -> None:
    got = guess_humanoid(["Hips", "jnt_arm_L_01", "jnt_arm_L_02", "jnt_leg_R_01"])
    assert "leftUpperArm" not in got
    assert got.get("rightLowerLeg") == "jnt_leg_R_01"  # alone: "leg" is the lower leg


@st.composite
def _trees(draw: st.DrawFn) -> tuple[list[int], npt.NDArray[np.float64]]:
    n = draw(st.integers(0, 40))
    parents = [draw(st.integers(-1, i - 1)) for i in range(n)]
    coords = st.floats(-2.0, 2.0, allow_nan=False, allow_infinity=False)
    pos = np.array([[draw(coords) for _ in range(3)] for _ in range(n)]).reshape(n, 3)
    return parents, pos


@given(_trees())
@settings(max_examples=200, deadline=None)
def test_any_tree_gives_distinct_joints_and_no_error(
    tree: tuple[list[int], npt.NDArray[np.float64]],
) -> None:
    parents, pos = tree
    got = infer_structure(parents, pos)
    assert len(set(got.values())) == len(got)
    assert all(0 <= j < len(parents) for j in got.values())
    assert not got or REQUIRED_HUMANOID_BONES <= set(got)  # all of a humanoid or nothing
