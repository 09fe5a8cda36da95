"""guess_humanoid on BVH and DCC rig names (tables of names → expected bones)."""

from __future__ import annotations

import pytest

from tests.paths import TESTDATA
from woz_app.character.bvh import load_bvh
from woz_app.character.humanoid import guess_humanoid, split_side
from woz_app.motion.names import REQUIRED_HUMANOID_BONES

BVH_DIR = TESTDATA / "bvh"

CMU = [
    "Hips", "LHipJoint", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase", "RHipJoint",
    "RightUpLeg", "RightLeg", "RightFoot", "RightToeBase", "LowerBack", "Spine", "Spine1", "Neck",
    "Neck1", "Head", "LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand", "LeftFingerBase",
    "LFingers", "LThumb", "RightShoulder", "RightArm", "RightForeArm", "RightHand",
    "RightFingerBase", "RFingers", "RThumb",
]  # fmt: skip
BIOVISION = [
    "Hips", "Chest", "Chest2", "Chest3", "Chest4", "Neck", "Head", "RightCollar", "RightShoulder",
    "RightElbow", "RightWrist", "LeftCollar", "LeftShoulder", "LeftElbow", "LeftWrist",
    "RightHip", "RightKnee", "RightAnkle", "RightToe", "LeftHip", "LeftKnee", "LeftAnkle",
    "LeftToe",
]  # fmt: skip
MIXAMO = [
    "mixamorig:Hips", "mixamorig:Spine", "mixamorig:Spine1", "mixamorig:Spine2",
    "mixamorig:Neck", "mixamorig:Head", "mixamorig:HeadTop_End", "mixamorig:LeftShoulder",
    "mixamorig:LeftArm", "mixamorig:LeftForeArm", "mixamorig:LeftHand",
    "mixamorig:LeftHandThumb1", "mixamorig:LeftHandThumb2", "mixamorig:LeftHandThumb3",
    "mixamorig:LeftHandThumb4", "mixamorig:LeftHandPinky1", "mixamorig:LeftUpLeg",
    "mixamorig:LeftLeg", "mixamorig:LeftFoot", "mixamorig:LeftToeBase", "mixamorig:LeftToe_End",
]  # fmt: skip
UNREAL = [
    "pelvis", "spine_01", "spine_02", "spine_03", "neck_01", "head", "clavicle_l", "upperarm_l",
    "lowerarm_l", "hand_l", "thumb_01_l", "index_02_l", "thigh_l", "calf_l", "foot_l", "ball_l",
    "thigh_twist_01_l",
]  # fmt: skip
VROID = [
    "J_Bip_C_Hips", "J_Bip_C_Spine", "J_Bip_C_Chest", "J_Bip_C_UpperChest", "J_Bip_C_Neck",
    "J_Bip_C_Head", "J_Bip_L_Shoulder", "J_Bip_L_UpperArm", "J_Bip_L_LowerArm", "J_Bip_L_Hand",
    "J_Bip_L_Thumb1", "J_Bip_L_Index3", "J_Bip_R_UpperLeg", "J_Bip_R_LowerLeg", "J_Bip_R_Foot",
    "J_Bip_R_ToeBase", "J_Adj_L_FaceEye",
]  # fmt: skip

CASES = [
    (CMU, {
        "hips": "Hips", "spine": "LowerBack", "chest": "Spine", "upperChest": "Spine1",
        "neck": "Neck", "head": "Head", "leftUpperLeg": "LeftUpLeg", "leftLowerLeg": "LeftLeg",
        "leftFoot": "LeftFoot", "leftToes": "LeftToeBase", "rightUpperLeg": "RightUpLeg",
        "leftShoulder": "LeftShoulder", "leftUpperArm": "LeftArm",
        "leftLowerArm": "LeftForeArm", "leftHand": "LeftHand", "rightHand": "RightHand",
        "leftThumbMetacarpal": "LThumb",
    }, ["LHipJoint", "RHipJoint", "Neck1", "LeftFingerBase"]),
    (BIOVISION, {
        "hips": "Hips", "spine": "Chest", "chest": "Chest2", "upperChest": "Chest4",
        "neck": "Neck", "head": "Head", "leftShoulder": "LeftCollar",
        "leftUpperArm": "LeftShoulder", "leftLowerArm": "LeftElbow", "leftHand": "LeftWrist",
        "rightUpperArm": "RightShoulder", "leftUpperLeg": "LeftHip", "leftLowerLeg": "LeftKnee",
        "leftFoot": "LeftAnkle", "leftToes": "LeftToe",
    }, ["Chest3"]),
    (MIXAMO, {
        "hips": "mixamorig:Hips", "spine": "mixamorig:Spine", "chest": "mixamorig:Spine1",
        "upperChest": "mixamorig:Spine2", "neck": "mixamorig:Neck", "head": "mixamorig:Head",
        "leftShoulder": "mixamorig:LeftShoulder", "leftUpperArm": "mixamorig:LeftArm",
        "leftLowerArm": "mixamorig:LeftForeArm", "leftHand": "mixamorig:LeftHand",
        "leftThumbMetacarpal": "mixamorig:LeftHandThumb1",
        "leftThumbProximal": "mixamorig:LeftHandThumb2",
        "leftThumbDistal": "mixamorig:LeftHandThumb3",
        "leftLittleProximal": "mixamorig:LeftHandPinky1",
        "leftUpperLeg": "mixamorig:LeftUpLeg", "leftLowerLeg": "mixamorig:LeftLeg",
        "leftFoot": "mixamorig:LeftFoot", "leftToes": "mixamorig:LeftToeBase",
    }, ["mixamorig:HeadTop_End", "mixamorig:LeftHandThumb4", "mixamorig:LeftToe_End"]),
    (UNREAL, {
        "hips": "pelvis", "spine": "spine_01", "chest": "spine_02", "upperChest": "spine_03",
        "neck": "neck_01", "head": "head", "leftShoulder": "clavicle_l",
        "leftUpperArm": "upperarm_l", "leftLowerArm": "lowerarm_l", "leftHand": "hand_l",
        "leftThumbMetacarpal": "thumb_01_l", "leftIndexIntermediate": "index_02_l",
        "leftUpperLeg": "thigh_l", "leftLowerLeg": "calf_l", "leftFoot": "foot_l",
        "leftToes": "ball_l",
    }, ["thigh_twist_01_l"]),
    (VROID, {
        "hips": "J_Bip_C_Hips", "spine": "J_Bip_C_Spine", "chest": "J_Bip_C_Chest",
        "upperChest": "J_Bip_C_UpperChest", "neck": "J_Bip_C_Neck", "head": "J_Bip_C_Head",
        "leftShoulder": "J_Bip_L_Shoulder", "leftUpperArm": "J_Bip_L_UpperArm",
        "leftLowerArm": "J_Bip_L_LowerArm", "leftHand": "J_Bip_L_Hand",
        "leftThumbMetacarpal": "J_Bip_L_Thumb1", "leftIndexDistal": "J_Bip_L_Index3",
        "rightUpperLeg": "J_Bip_R_UpperLeg", "rightLowerLeg": "J_Bip_R_LowerLeg",
        "rightFoot": "J_Bip_R_Foot", "rightToes": "J_Bip_R_ToeBase",
    }, []),
]  # fmt: skip


@pytest.mark.parametrize(("names", "expected", "unmapped"), CASES, ids=[
    "cmu", "biovision", "mixamo", "unreal", "vroid"])  # fmt: skip
def test_guess_humanoid_tables(
    names: list[str], expected: dict[str, str], unmapped: list[str]
) -> None:
    got = guess_humanoid(names)
    for bone, joint in expected.items():
        assert got.get(bone) == joint, bone
    for joint in unmapped:
        assert joint not in got.values(), joint
    assert len(set(got.values())) == len(got)  # one joint per bone


@pytest.mark.parametrize(
    ("name", "side", "part"),
    [
        ("mixamorig:LeftUpLeg", "left", "upleg"),
        ("upperarm_r", "right", "upperarm"),
        ("LThumb", "left", "thumb"),
        ("Bip01 L Thigh", "left", "thigh"),
        ("thumb.01.L", "left", "thumb01"),
        ("J_Bip_C_Hips", "", "hips"),
        ("LowerBack", "", "lowerback"),
        ("leftUpperArm", "left", "upperarm"),
    ],
)
def test_split_side(name: str, side: str, part: str) -> None:
    assert split_side(name) == (side, part)


@pytest.mark.parametrize(
    "name", ["01_01.bvh", "cmu_12_01_walk.bvh", "bvh_test2.bvh", "test_freebvh.bvh"]
)
def test_real_bvh_files_map_every_required_bone(name: str) -> None:
    path = BVH_DIR / name
    if not path.exists():
        pytest.fail(f"test data {path} not present")
    bvh = load_bvh(path)
    got = guess_humanoid(bvh.names, bvh.parents)
    assert REQUIRED_HUMANOID_BONES <= set(got)
    # parents are consistent: every mapped bone descends from the mapped hips
    hips = bvh.index(got["hips"])
    for joint in got.values():
        j = bvh.index(joint)
        while j not in (hips, -1):
            j = bvh.parents[j]
        assert j == hips, joint
