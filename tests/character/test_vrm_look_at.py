"""VRM lookAt range maps applied to the gaze layer's eyes (woz_app.character.vrm_look_at)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tests.character.glb_json import edited_copy
from woz_app.character.gltf import load_model
from woz_app.character.model import LookAt, LookAtRange
from woz_app.character.pose_stages import StagedMotion
from woz_app.character.vrm_look_at import (
    VrmLookAtStage,
    eye_angles,
    mapped_expressions,
    mapped_eye_angles,
    vrm_look_at_stages,
)
from woz_app.motion.lookat import LOOK_EXPRESSIONS, yaw_pitch_quat
from woz_app.motion.lookat import LookAt as GazeLookAt
from woz_app.motion.pose import ChannelLayout, Pose

ROOT = Path(__file__).resolve().parents[2]
VRM = ROOT / "tests" / "data" / "vrm"
PREVIEW = VRM / "addon" / "look_at_preview_enabled.vrm"  # horizontal 90→45, vertical 90→10
VRM0 = VRM / "vrm0" / "basic_armature.vrm"
DEG = math.pi / 180.0


def _eyes(yaw: float, pitch: float, *, layout: ChannelLayout | None = None, **extra: Any) -> Pose:
    q = yaw_pitch_quat(yaw * DEG, pitch * DEG)
    return Pose.from_channels(rotations={"leftEye": q, "rightEye": q, **extra}, layout=layout)


def _stage_layout(stage: VrmLookAtStage) -> ChannelLayout:
    joints, morphs = stage.channels()
    return ChannelLayout.standard().extended(joints, morphs)


@pytest.mark.parametrize(
    ("yaw", "pitch"),
    [(0.0, 0.0), (30.0, 0.0), (-45.0, 10.0), (10.0, -20.0), (170.0, 5.0), (-89.0, -60.0)],
)
def test_eye_angles_inverts_yaw_pitch(yaw: float, pitch: float) -> None:
    got = eye_angles(np.array(yaw_pitch_quat(yaw * DEG, pitch * DEG)))
    assert got == pytest.approx((yaw, pitch), abs=1e-9)


# the preview file: rangeMapHorizontalInner/Outer 90 → 45, rangeMapVerticalDown/Up 90 → 10
@pytest.mark.parametrize(
    ("yaw", "pitch", "out_yaw", "out_pitch"),
    [
        (0.0, 0.0, 0.0, 0.0),
        (45.0, 0.0, 22.5, 0.0),
        (-45.0, 0.0, -22.5, 0.0),
        (0.0, 45.0, 0.0, 5.0),  # 45° down becomes 5°
        (0.0, -45.0, 0.0, -5.0),
        (20.0, 27.0, 10.0, 3.0),
        (0.0, 90.0 - 1e-9, 0.0, 10.0),
        (120.0, 0.0, 45.0, 0.0),  # beyond inputMaxValue: the output stays at outputScale
    ],
)
def test_bone_type_on_the_preview_file(
    yaw: float, pitch: float, out_yaw: float, out_pitch: float
) -> None:
    character = load_model(PREVIEW)
    (stage,) = vrm_look_at_stages(character)
    pose = _eyes(yaw, pitch, layout=_stage_layout(stage))
    out = stage.apply(pose, 0.0)
    for eye in ("leftEye", "rightEye"):
        assert eye_angles(out.rotation(eye)) == pytest.approx((out_yaw, out_pitch), abs=1e-6)
    assert out.rotation("leftEye") is not pose.rotation("leftEye")
    assert eye_angles(pose.rotation("leftEye")) == pytest.approx((yaw, pitch), abs=1e-6)


def _ranges(inner: float, outer: float, down: float, up: float, *, kind: str = "bone") -> Any:
    def edit(doc: dict[str, Any]) -> None:
        look = doc["extensions"]["VRMC_vrm"]["lookAt"]
        look["type"] = kind
        for key, scale in (
            ("rangeMapHorizontalInner", inner),
            ("rangeMapHorizontalOuter", outer),
            ("rangeMapVerticalDown", down),
            ("rangeMapVerticalUp", up),
        ):
            look[key] = {"inputMaxValue": 30.0, "outputScale": scale}

    return edit


# inner 30 → 6, outer 30 → 15, down 30 → 9, up 30 → 3: each eye's own side
@pytest.mark.parametrize(
    ("yaw", "pitch", "left", "right"),
    [
        (15.0, 0.0, (7.5, 0.0), (3.0, 0.0)),  # to the left: outward for the left eye
        (-15.0, 0.0, (-3.0, 0.0), (-7.5, 0.0)),  # to the right: outward for the right eye
        (0.0, 10.0, (0.0, 3.0), (0.0, 3.0)),  # down
        (0.0, -10.0, (0.0, -1.0), (0.0, -1.0)),  # up
        (40.0, -40.0, (15.0, -3.0), (6.0, -3.0)),  # beyond inputMaxValue on both axes
    ],
)
def test_bone_type_inner_and_outer_per_eye(
    tmp_path: Path,
    yaw: float,
    pitch: float,
    left: tuple[float, float],
    right: tuple[float, float],
) -> None:
    path = edited_copy(PREVIEW, tmp_path / "ranges.vrm", _ranges(6.0, 15.0, 9.0, 3.0))
    (stage,) = vrm_look_at_stages(load_model(path))
    out = stage.apply(_eyes(yaw, pitch, layout=_stage_layout(stage)), 0.0)
    assert eye_angles(out.rotation("leftEye")) == pytest.approx(left, abs=1e-6)
    assert eye_angles(out.rotation("rightEye")) == pytest.approx(right, abs=1e-6)


# expression type, inputMaxValue 30: outer 30 → 1, down 30 → 0.5, up 30 → 2 (clamped to 1)
@pytest.mark.parametrize(
    ("yaw", "pitch", "weights"),
    [
        (0.0, 0.0, (0.0, 0.0, 0.0, 0.0)),
        (15.0, 0.0, (0.5, 0.0, 0.0, 0.0)),
        (-15.0, 0.0, (0.0, 0.5, 0.0, 0.0)),
        (-45.0, 0.0, (0.0, 1.0, 0.0, 0.0)),
        (0.0, 12.0, (0.0, 0.0, 0.0, 0.2)),
        (0.0, -6.0, (0.0, 0.0, 0.4, 0.0)),
        (0.0, -20.0, (0.0, 0.0, 1.0, 0.0)),  # 20/30 · 2 = 1.33 clamped to 1
        (6.0, 30.0, (0.2, 0.0, 0.0, 0.5)),
    ],
)
def test_expression_type(
    tmp_path: Path, yaw: float, pitch: float, weights: tuple[float, ...]
) -> None:
    edit = _ranges(0.1, 1.0, 0.5, 2.0, kind="expression")
    character = load_model(edited_copy(PREVIEW, tmp_path / "expr.vrm", edit))
    assert character.look_at is not None and character.look_at.type == "expression"
    (stage,) = vrm_look_at_stages(character)
    assert stage.channels() == (("leftEye", "rightEye"), LOOK_EXPRESSIONS)
    pose = _eyes(yaw, pitch, layout=_stage_layout(stage), head=[0.1, 0.0, 0.0, 1.0])
    out = stage.apply(pose, 0.0)
    got = tuple(out.weight(n) for n in ("lookLeft", "lookRight", "lookUp", "lookDown"))
    assert got == pytest.approx(weights, abs=1e-9)
    assert set(LOOK_EXPRESSIONS) <= out.morphs
    assert "leftEye" not in out.joints and "rightEye" not in out.joints  # eyes removed
    np.testing.assert_allclose(out.rotations[out.layout.joint_index["leftEye"]], [0, 0, 0, 1])
    np.testing.assert_allclose(out.rotation("head"), pose.rotation("head"))


def test_expression_type_leaves_a_pose_without_eyes_alone(tmp_path: Path) -> None:
    edit = _ranges(1.0, 1.0, 1.0, 1.0, kind="expression")
    (stage,) = vrm_look_at_stages(load_model(edited_copy(PREVIEW, tmp_path / "e.vrm", edit)))
    pose = Pose.from_channels(weights={"lookLeft": 0.7}, layout=_stage_layout(stage))
    assert stage.apply(pose, 0.0) is pose


def _v0(kind: str, outer: dict[str, Any]) -> Any:
    def edit(doc: dict[str, Any]) -> None:
        fp = doc["extensions"]["VRM"]["firstPerson"]
        fp["lookAtTypeName"] = kind
        fp["lookAtHorizontalOuter"] = outer
        fp["lookAtHorizontalInner"] = dict(outer)

    return edit


# VRM 0.x: the curve is ignored, xRange/yRange make a linear map
@pytest.mark.parametrize(
    ("kind", "yaw", "expected"),
    [
        ("Bone", 30.0, 7.5),
        ("Bone", 60.0, 15.0),
        ("Bone", 75.0, 15.0),
        ("BlendShape", 30.0, 0.5),
        ("BlendShape", 90.0, 1.0),
    ],
)
def test_vrm0_curves_are_linear(tmp_path: Path, kind: str, yaw: float, expected: float) -> None:
    scale = 15.0 if kind == "Bone" else 1.0
    curve = {"curve": [0.0, 0.0, 0.0, 3.0, 1.0, 1.0, 0.0, 0.0], "xRange": 60.0, "yRange": scale}
    character = load_model(edited_copy(VRM0, tmp_path / "v0.vrm", _v0(kind, curve)))
    (stage,) = vrm_look_at_stages(character)
    out = stage.apply(_eyes(yaw, 0.0, layout=_stage_layout(stage)), 0.0)
    if kind == "Bone":
        assert eye_angles(out.rotation("leftEye"))[0] == pytest.approx(expected, abs=1e-6)
    else:
        assert out.weight("lookLeft") == pytest.approx(expected, abs=1e-9)
        assert out.weight("lookRight") == 0.0


def test_real_vrm0_ranges_inner_and_outer() -> None:
    """basic_armature.vrm: inner 90 → 8, outer 90 → 12, vertical 90 → 10."""
    (stage,) = vrm_look_at_stages(load_model(VRM0))
    out = stage.apply(_eyes(45.0, -45.0, layout=_stage_layout(stage)), 0.0)
    assert eye_angles(out.rotation("leftEye")) == pytest.approx((6.0, -5.0), abs=1e-6)
    assert eye_angles(out.rotation("rightEye")) == pytest.approx((4.0, -5.0), abs=1e-6)


@pytest.mark.parametrize(
    ("path", "stages"),
    [
        (ROOT / "tests" / "data" / "gltf" / "RiggedFigure.glb", 0),  # plain glTF: no lookAt
        (VRM / "addon" / "mtoon1_2_20_61_vrm1.vrm", 0),  # bone type without eye bones
        (ROOT / "characters" / "ada" / "ada.glb", 1),  # Ada: bone type, 90 → 10
        (PREVIEW, 1),
        (VRM0, 1),
    ],
    ids=lambda v: getattr(v, "name", str(v)),
)
def test_which_characters_get_the_stage(path: Path, stages: int) -> None:
    assert len(vrm_look_at_stages(load_model(path))) == stages


def test_a_pose_without_eyes_passes_through() -> None:
    stage = VrmLookAtStage(LookAt())
    pose = Pose.from_channels(rotations={"head": [0.0, 0.1, 0.0, 1.0]})
    assert stage.apply(pose, 0.0) is pose


def test_one_eye_only() -> None:
    stage = VrmLookAtStage(LookAt(horizontal_outer=LookAtRange(90.0, 30.0)))
    q = yaw_pitch_quat(45.0 * DEG, 0.0)
    out = stage.apply(Pose.from_channels(rotations={"leftEye": q}), 0.0)
    assert eye_angles(out.rotation("leftEye"))[0] == pytest.approx(15.0)
    assert "rightEye" not in out.joints


@pytest.mark.parametrize("yaw", [-50.0, -10.0, 0.0, 5.0, 33.0])
@pytest.mark.parametrize("pitch", [-30.0, 0.0, 12.0])
def test_functions_agree_with_the_spec_formula(yaw: float, pitch: float) -> None:
    look = LookAt(
        horizontal_inner=LookAtRange(40.0, 8.0),
        horizontal_outer=LookAtRange(60.0, 12.0),
        vertical_down=LookAtRange(30.0, 10.0),
        vertical_up=LookAtRange(20.0, 6.0),
    )

    def spec(value: float, top: float, scale: float) -> float:
        return min(abs(value), top) / top * scale

    left = mapped_eye_angles(look, "leftEye", yaw, pitch)
    right = mapped_eye_angles(look, "rightEye", yaw, pitch)
    if yaw > 0:
        assert left[0] == pytest.approx(spec(yaw, 60, 12))
        assert right[0] == pytest.approx(spec(yaw, 40, 8))
    else:
        assert left[0] == pytest.approx(-spec(yaw, 40, 8))
        assert right[0] == pytest.approx(-spec(yaw, 60, 12))
    vertical = spec(pitch, 30, 10) if pitch > 0 else -spec(pitch, 20, 6)
    assert left[1] == pytest.approx(vertical) and right[1] == pytest.approx(vertical)
    weights = mapped_expressions(look, yaw, pitch)
    assert all(0.0 <= w <= 1.0 for w in weights.values())
    assert weights["lookLeft"] * weights["lookRight"] == 0.0
    assert weights["lookUp"] * weights["lookDown"] == 0.0


def test_gaze_motion_through_the_stage() -> None:
    """The gaze layer's eyes (18° left: 40 % of a 30° gaze goes to the head) become 9°."""
    character = load_model(PREVIEW)
    stages = vrm_look_at_stages(character)
    eye_height = 1.6
    target = (math.sin(30 * DEG) * 2.0, eye_height, math.cos(30 * DEG) * 2.0)
    gaze = GazeLookAt(target, eye_height=eye_height)
    motion = StagedMotion(gaze, stages)
    pose = motion.sample(0.0)
    assert gaze.angles.eye_yaw == pytest.approx(18.0, abs=1e-6)
    assert eye_angles(pose.rotation("leftEye")) == pytest.approx((9.0, 0.0), abs=1e-6)
    assert eye_angles(pose.rotation("rightEye")) == pytest.approx((9.0, 0.0), abs=1e-6)
    assert "head" in pose.joints  # the head chain passes through
