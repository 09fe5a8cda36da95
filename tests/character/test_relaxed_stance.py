"""The relaxed arms-down stance (woz_app.character.relaxed_stance) on real and synthetic rests."""

from __future__ import annotations

import functools
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from woz_app.character.character_file import load_character
from woz_app.character.gltf import load_model
from woz_app.character.model import Character
from woz_app.character.pose_stages import StagedMotion
from woz_app.character.relaxed_stance import (
    RelaxedStanceStage,
    arm_drop_deg,
    relaxed_stance,
    relaxed_stance_stages,
)
from woz_app.character.skeleton import Skeleton
from woz_app.motion import quat
from woz_app.motion.pose import ChannelLayout, Pose
from woz_app.motion.primitives import Procedural

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "tests" / "data"
ADA = ROOT / "characters" / "ada"

# model → rest upper-arm angle below horizontal, the stance's angle (degrees): T-poses, an
# A-pose; the blocky mtoon rig has its hip joints wider than its shoulders, so its arms stop
# at 70° to clear the thighs
MODELS = [
    (ADA / "ada.glb", 0.0, 77.0),
    (DATA / "gltf" / "RiggedFigure.glb", 26.7, 77.0),
    (DATA / "vrm" / "vrm1" / "basic_armature_vrm1.vrm", 0.0, 77.0),
    (DATA / "vrm" / "vrm1" / "expression_migration.vrm", 0.0, 77.0),
    (DATA / "vrm" / "vrm0" / "basic_armature.vrm", 0.0, 77.0),
    (DATA / "vrm" / "vrm0" / "simple_morph.vrm", 0.0, 77.0),
    (DATA / "vrm" / "addon" / "mtoon1_2_20_61_vrm1.vrm", 0.0, 70.0),
    (DATA / "vrm" / "addon" / "look_at_preview_enabled.vrm", 0.0, 77.0),
]


def _layout(stage: RelaxedStanceStage) -> ChannelLayout:
    return ChannelLayout.standard().extended(stage.channels()[0])


def _stance_pose(skeleton: Skeleton) -> Pose:
    stance = relaxed_stance(skeleton)
    assert stance is not None
    stage = RelaxedStanceStage(stance)
    return stage.apply(Pose.empty(_layout(stage)), 0.0)


def _positions(skeleton: Skeleton, pose: Pose) -> np.ndarray:
    return skeleton.pose_globals(pose)[:, :3, 3]


def _off_line(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """Distance (metres) of point ``p`` from the line through ``a`` and ``b``."""
    axis = (b - a) / np.linalg.norm(b - a)
    r = p - a
    return float(np.linalg.norm(r - np.dot(r, axis) * axis))


def _arm_report(skeleton: Skeleton, pose: Pose, side: str) -> dict[str, float]:
    h = skeleton.humanoid
    g = _positions(skeleton, pose)
    upper = g[h[f"{side}LowerArm"]] - g[h[f"{side}UpperArm"]]
    fore = g[h[f"{side}Hand"]] - g[h[f"{side}LowerArm"]]
    hips, neck = g[h["hips"]], g[h.get("neck", h["head"])]
    cos_bend = np.dot(upper, fore) / (np.linalg.norm(upper) * np.linalg.norm(fore))
    return {
        "drop": arm_drop_deg(upper),
        "forward": float(upper[2] / np.linalg.norm(upper)),
        "bend": math.degrees(math.acos(min(1.0, float(cos_bend)))),
        "hand_off_spine": _off_line(g[h[f"{side}Hand"]], hips, neck),
        "shoulder_off_spine": _off_line(g[h[f"{side}UpperArm"]], hips, neck),
        "leg_off_spine": _off_line(g[h[f"{side}UpperLeg"]], hips, neck),
    }


@pytest.mark.parametrize(
    ("path", "rest_drop", "drop"), MODELS, ids=lambda v: getattr(v, "name", str(v))
)
def test_stance_brings_the_arms_down(path: Path, rest_drop: float, drop: float) -> None:
    skeleton = load_model(path).skeleton
    stance = relaxed_stance(skeleton)
    assert stance is not None
    assert stance.relaxed == ("left", "right")
    for side in ("left", "right"):
        assert stance.rest_drop_deg[side] == pytest.approx(rest_drop, abs=0.5)
        assert stance.drop_deg[side] == drop
    pose = _stance_pose(skeleton)
    for side, sign in (("left", 1.0), ("right", -1.0)):
        arm = _arm_report(skeleton, pose, side)
        assert arm["drop"] == pytest.approx(drop, abs=0.01), arm
        assert 70.0 <= arm["drop"] <= 85.0, arm
        assert arm["forward"] > 0.02, arm  # slightly in front of the body
        assert 5.0 <= arm["bend"] <= 20.0, arm  # a slight elbow bend
        # hands outside the torso: beyond the shoulder joints and the hip joints
        clear = max(arm["shoulder_off_spine"], arm["leg_off_spine"])
        assert arm["hand_off_spine"] > clear + 0.03, arm
        g = _positions(skeleton, pose)
        h = skeleton.humanoid
        assert sign * (g[h[f"{side}Hand"]][0] - g[h["hips"]][0]) > 0  # each hand on its side


@pytest.mark.parametrize("path", [m[0] for m in MODELS if m[1] == 0.0], ids=lambda p: p.name)
def test_t_pose_palms_turn_towards_the_thighs(path: Path) -> None:
    """A VRM T-pose has the palms down (-Y); after the stance they face the body (medial)."""
    skeleton = load_model(path).skeleton
    pose = _stance_pose(skeleton)
    for side, medial in (("left", -1.0), ("right", 1.0)):
        # the hand's world-aligned delta: the chain's pose rotations composed
        q = quat.mul(pose.rotation(f"{side}UpperArm"), pose.rotation(f"{side}LowerArm"))
        palm = quat.to_matrix(q) @ np.array([0.0, -1.0, 0.0])
        assert medial * palm[0] > 0.85, palm


def _a_pose(skeleton: Skeleton, degrees: float) -> Skeleton:
    """Ada's skeleton with the upper arms' rest turned ``degrees`` down (an A-pose)."""
    rotations = skeleton.rest.rotations.copy()
    for side, sign in (("left", -1.0), ("right", 1.0)):
        node = skeleton.humanoid[f"{side}UpperArm"]
        half = math.radians(sign * degrees) / 2
        turn = np.array([0.0, 0.0, math.sin(half), math.cos(half)])  # about +Z
        rotations[node] = quat.mul(rotations[node], turn)
    return Skeleton(
        skeleton.names,
        skeleton.parents,
        skeleton.rest.translations,
        rotations,
        skeleton.rest.scales,
        joints=skeleton.joints,
        humanoid=skeleton.humanoid,
        root_matrix=skeleton.root_matrix,
    )


@pytest.mark.parametrize("degrees", [20.0, 35.0, 45.0, 55.0])
def test_synthetic_a_pose(degrees: float) -> None:
    skeleton = _a_pose(load_model(ADA / "ada.glb").skeleton, degrees)
    stance = relaxed_stance(skeleton)
    assert stance is not None
    assert stance.rest_drop_deg["left"] == pytest.approx(degrees, abs=0.5)
    pose = _stance_pose(skeleton)
    for side in ("left", "right"):
        assert 70.0 <= _arm_report(skeleton, pose, side)["drop"] <= 85.0


@pytest.mark.parametrize(("degrees", "changed"), [(59.0, True), (61.0, False), (80.0, False)])
def test_an_arms_down_rest_is_left_alone(degrees: float, changed: bool) -> None:
    skeleton = _a_pose(load_model(ADA / "ada.glb").skeleton, degrees)
    stance = relaxed_stance(skeleton)
    assert stance is not None
    assert bool(stance.rotations) is changed
    assert (stance.relaxed == ("left", "right")) is changed


def test_idempotent_on_the_stance_itself() -> None:
    """A rest that *is* the stance (Ada re-rested in it) gets no rotation: nothing changes."""
    ada = load_model(ADA / "ada.glb").skeleton
    local = ada.local_rotations(_stance_pose(ada))
    relaxed = Skeleton(
        ada.names,
        ada.parents,
        ada.rest.translations,
        local,
        ada.rest.scales,
        joints=ada.joints,
        humanoid=ada.humanoid,
    )
    stance = relaxed_stance(relaxed)
    assert stance is not None
    assert stance.rotations == {}
    assert stance.rest_drop_deg["left"] == pytest.approx(77.0, abs=0.5)


def test_defined_channels_are_untouched() -> None:
    skeleton = load_model(ADA / "ada.glb").skeleton
    stance = relaxed_stance(skeleton)
    assert stance is not None
    stage = RelaxedStanceStage(stance)
    raised = np.array([0.0, 0.0, 0.38268343, 0.92387953])  # 45° about +Z: left arm up
    pose = Pose.from_channels(
        rotations={"leftUpperArm": raised, "head": [0.1, 0.0, 0.0, 1.0]},
        weights={"happy": 0.5},
        root_position=[0.0, 0.0, 1.0],
        layout=_layout(stage),
    )
    out = stage.apply(pose, 0.0)
    assert out is not pose
    np.testing.assert_allclose(out.rotation("leftUpperArm"), raised)
    np.testing.assert_allclose(out.rotation("head"), pose.rotation("head"))
    # the left elbow stays at rest under a behaviour's upper arm; the right arm relaxes
    assert "leftLowerArm" not in out.joints
    assert {"rightUpperArm", "rightLowerArm"} <= out.joints
    np.testing.assert_allclose(out.rotation("rightUpperArm"), stance.rotations["rightUpperArm"])
    assert out.weight("happy") == 0.5
    np.testing.assert_allclose(out.root_position, [0.0, 0.0, 1.0])
    assert "rightUpperArm" not in pose.joints  # the input is not modified
    # a pose defining every stance channel comes back as it is
    full = Pose.neutral(_layout(stage))
    assert stage.apply(full, 0.0) is full


def test_lower_arm_alone_defined_keeps_the_upper_arm_stance() -> None:
    skeleton = load_model(ADA / "ada.glb").skeleton
    stance = relaxed_stance(skeleton)
    assert stance is not None
    stage = RelaxedStanceStage(stance)
    bent = np.array([0.3, 0.0, 0.0, 0.9539392])
    pose = Pose.from_channels(rotations={"rightLowerArm": bent}, layout=_layout(stage))
    out = stage.apply(pose, 0.0)
    np.testing.assert_allclose(out.rotation("rightLowerArm"), bent / np.linalg.norm(bent))
    np.testing.assert_allclose(out.rotation("rightUpperArm"), stance.rotations["rightUpperArm"])


def test_staged_motion_fills_a_behaviour_without_arms() -> None:
    character = load_character(ADA)
    stages = relaxed_stance_stages(character)
    assert len(stages) == 1
    head = Pose.from_channels(rotations={"head": [0.0, 0.0, 0.0, 1.0]})
    motion = StagedMotion(Procedural(lambda t, values: head), stages)
    for t in (0.0, 0.5, 0.25):
        pose = motion.sample(t)
        assert {"leftUpperArm", "rightUpperArm", "head"} <= pose.joints
        drop = _arm_report(character.skeleton, pose, "left")["drop"]
        assert 70.0 <= drop <= 85.0


def _with_settings(character: Character, **settings: object) -> Character:
    character.settings = dict(settings)
    return character


@pytest.mark.parametrize(
    ("settings", "expected"),
    [({}, 1), ({"stance": "relaxed"}, 1), ({"stance": "rest"}, 0), ({"stance": "REST"}, 0)],
)
def test_stance_rest_in_settings_turns_it_off(settings: dict[str, object], expected: int) -> None:
    character = _with_settings(load_model(ADA / "ada.glb"), **settings)
    assert len(relaxed_stance_stages(character)) == expected


def test_no_stance_without_a_humanoid_arm() -> None:
    simple = load_model(DATA / "gltf" / "RiggedSimple.glb")
    assert simple.skeleton.humanoid.get("leftUpperArm") is None
    assert relaxed_stance(simple.skeleton) is None
    assert relaxed_stance_stages(simple) == []
    ada = load_model(ADA / "ada.glb").skeleton
    armless = Skeleton(
        ada.names,
        ada.parents,
        ada.rest.translations,
        ada.rest.rotations,
        joints=ada.joints,
        humanoid={b: n for b, n in ada.humanoid.items() if "Arm" not in b},
    )
    assert relaxed_stance(armless) is None


def test_one_armed_skeleton_relaxes_the_arm_it_has() -> None:
    ada = load_model(ADA / "ada.glb").skeleton
    one = Skeleton(
        ada.names,
        ada.parents,
        ada.rest.translations,
        ada.rest.rotations,
        joints=ada.joints,
        humanoid={b: n for b, n in ada.humanoid.items() if not b.startswith("right")},
    )
    stance = relaxed_stance(one)
    assert stance is not None
    assert stance.relaxed == ("left",)
    assert set(stance.rotations) == {"leftUpperArm", "leftLowerArm"}


@functools.lru_cache(maxsize=1)
def _ada_skeleton() -> Skeleton:
    return load_model(ADA / "ada.glb").skeleton


def _turned_rest(drop: float, yaw: float) -> Skeleton:
    """Ada's rest with each upper arm ``drop``° down and ``yaw``° forward (mirrored)."""
    ada = _ada_skeleton()
    rotations = ada.rest.rotations.copy()
    for side, sign in (("left", 1.0), ("right", -1.0)):
        node = ada.humanoid[f"{side}UpperArm"]
        down = Rotation.from_euler("z", -sign * drop, degrees=True)
        forward = Rotation.from_euler("y", -sign * yaw, degrees=True)
        rotations[node] = (forward * down * Rotation.from_quat(rotations[node])).as_quat()
    return Skeleton(
        ada.names,
        ada.parents,
        ada.rest.translations,
        rotations,
        ada.rest.scales,
        joints=ada.joints,
        humanoid=ada.humanoid,
    )


@given(st.floats(-20.0, 59.0), st.floats(-30.0, 45.0))
@settings(max_examples=40, deadline=None)
def test_any_raised_rest_ends_in_the_stance(drop: float, yaw: float) -> None:
    skeleton = _turned_rest(drop, yaw)
    stance = relaxed_stance(skeleton)
    assert stance is not None
    assert stance.relaxed == ("left", "right")
    pose = _stance_pose(skeleton)
    g = _positions(skeleton, pose)
    for side, sign in (("left", 1.0), ("right", -1.0)):
        arm = _arm_report(skeleton, pose, side)
        assert 70.0 <= arm["drop"] <= 85.0, arm
        assert arm["forward"] > 0.02, arm
        assert sign * g[skeleton.humanoid[f"{side}Hand"]][0] > 0.1


def test_a_layout_without_the_arm_channels_passes_through() -> None:
    stance = relaxed_stance(_ada_skeleton())
    assert stance is not None
    pose = Pose.from_channels(
        rotations={"head": [0.0, 0.0, 0.0, 1.0]}, layout=ChannelLayout(["head"], [])
    )
    assert RelaxedStanceStage(stance).apply(pose, 0.0) is pose
