"""LookAt: gaze towards a scene-space target, shared between eyes and head (pure tests).

Angles (degrees): yaw about +Y, positive towards the character's left (+X); pitch about +X,
positive down (a target above the eyes gives a negative pitch).  Defaults: eyes at
(0, 1.6, 0), head_share 0.4, eyes ±30° yaw / ±20° pitch, head chain ±60° / ±40°, head chain
``neck head`` sharing 0.35 : 0.45.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from tests.motion.helpers import assert_unit
from woz_app.motion import (
    BehaviourError,
    Const,
    Curve,
    Input,
    Keyframes,
    LookAt,
    MotionError,
    Override,
    Pose,
    parse_behaviour,
    quat,
)
from woz_app.motion.lookat import yaw_pitch_quat

EYE = 1.6
NECK, HEAD = 0.35 / 0.8, 0.45 / 0.8  # default head-chain shares
ROWS = ("neck", "head", "leftEye", "rightEye")


def yaw_pitch(q: np.ndarray) -> tuple[float, float]:
    """(yaw, pitch) in degrees of the direction a rotation turns +Z to."""
    f = Rotation.from_quat(q).apply([0.0, 0.0, 1.0])
    return math.degrees(math.atan2(f[0], f[2])), math.degrees(math.asin(-np.clip(f[1], -1, 1)))


def ahead(yaw: float, pitch: float = 0.0, dist: float = 2.0) -> tuple[float, float, float]:
    """A scene point at (yaw, pitch) degrees from the default eyes of a character at rest."""
    y, p = math.radians(yaw), math.radians(pitch)
    return (
        dist * math.sin(y) * math.cos(p),
        EYE - dist * math.sin(p),
        dist * math.cos(y) * math.cos(p),
    )


def chain_gaze(pose: Pose, joints: tuple[str, ...] = ("neck", "head", "leftEye")) -> np.ndarray:
    """World-aligned rotation of the eye: the chain's rotations composed parent first."""
    q = np.array([0.0, 0.0, 0.0, 1.0])
    for j in joints:
        q = quat.mul(q, pose.rotation(j))
    return q


def test_yaw_pitch_quat_is_ry_times_rx() -> None:
    for y, p in ((0.3, 0.2), (-1.0, 0.5), (2.0, -0.7)):
        expected = (Rotation.from_euler("y", y) * Rotation.from_euler("x", p)).as_quat()
        assert np.allclose(yaw_pitch_quat(y, p), expected) or np.allclose(
            yaw_pitch_quat(y, p), -expected
        )


def test_convention_plus_x_rotation_nods_down() -> None:
    # +10 deg about X turns the front (+Z) towards -Y: pitch +10 is "down"
    assert yaw_pitch(quat.from_euler([10.0, 0.0, 0.0])) == pytest.approx((0.0, 10.0))


# target (scene) → expected total head-chain (yaw, pitch) and eye (yaw, pitch), degrees
TABLE = [
    # straight ahead at eye height → identity everywhere
    ("ahead", ahead(0), (0.0, 0.0), (0.0, 0.0)),
    ("far ahead", (0.0, EYE, 50.0), (0.0, 0.0), (0.0, 0.0)),
    # to the left (+X): positive yaw; head takes 0.4, eyes the rest
    ("left 20", ahead(20), (8.0, 0.0), (12.0, 0.0)),
    ("left 45", ahead(45), (18.0, 0.0), (27.0, 0.0)),
    ("right 45", ahead(-45), (-18.0, 0.0), (-27.0, 0.0)),
    # beyond the eyes' 30 deg the head takes the rest
    ("left 80", ahead(80), (50.0, 0.0), (30.0, 0.0)),
    # beyond head + eyes (90 deg) both stop at their limits
    ("behind left", ahead(135), (60.0, 0.0), (30.0, 0.0)),
    ("behind right", ahead(-170), (-60.0, 0.0), (-30.0, 0.0)),
    # above: pitch up is negative; eyes' pitch limit 20
    ("up 10", ahead(0, -10), (0.0, -4.0), (0.0, -6.0)),
    ("up 45", ahead(0, -45), (0.0, -25.0), (0.0, -20.0)),
    ("down 30", ahead(0, 30), (0.0, 12.0), (0.0, 18.0)),
    ("straight up", (0.0, 10.0, 0.0), (0.0, -40.0), (0.0, -20.0)),
]


@pytest.mark.parametrize(("label", "target", "head", "eye"), TABLE, ids=[r[0] for r in TABLE])
def test_target_table(
    label: str,
    target: tuple[float, float, float],
    head: tuple[float, float],
    eye: tuple[float, float],
) -> None:
    m = LookAt(target)
    pose = m.sample(0.0)  # the first sample snaps to the target
    assert pose.joints == frozenset(ROWS)
    assert pose.morphs == frozenset()
    assert not pose.has_root
    assert_unit(pose)
    assert yaw_pitch(pose.rotation("neck")) == pytest.approx(
        (NECK * head[0], NECK * head[1]), abs=1e-7
    )
    assert yaw_pitch(pose.rotation("head")) == pytest.approx(
        (HEAD * head[0], HEAD * head[1]), abs=1e-7
    )
    assert yaw_pitch(pose.rotation("leftEye")) == pytest.approx(eye, abs=1e-7)
    assert np.array_equal(pose.rotation("leftEye"), pose.rotation("rightEye"))
    assert m.angles.head_yaw == pytest.approx(head[0], abs=1e-9)
    assert m.angles.head_pitch == pytest.approx(head[1], abs=1e-9)
    if label in ("ahead", "far ahead"):
        assert np.allclose(pose.rotations[pose.joint_mask], [0, 0, 0, 1])


@pytest.mark.parametrize(
    ("yaw", "pitch"), [(20.0, -10.0), (-35.0, 12.0), (50.0, 15.0), (-10.0, -25.0)]
)
def test_gaze_is_exact_within_limits(yaw: float, pitch: float) -> None:
    # the eyes (composed after the head chain) point exactly at the target
    pose = LookAt(ahead(yaw, pitch)).sample(0.0)
    assert yaw_pitch(chain_gaze(pose)) == pytest.approx((yaw, pitch), abs=1e-7)


@pytest.mark.parametrize(
    ("target", "root", "heading"),
    [
        ((2.0, EYE, 0.0), (0.0, 0.0, 0.0), 90.0),  # facing +X
        ((0.0, EYE, -3.0), (0.0, 0.0, 0.0), 180.0),  # facing -Z
        ((1.0, EYE + 0.2, 3.0), (1.0, 0.2, 1.0), 0.0),  # moved and on a step
        ((-1.0, EYE, 2.0), (-2.0, 0.0, 1.0), 45.0),
    ],
)
def test_root_and_heading_move_the_target_into_the_character_frame(
    target: tuple[float, float, float], root: tuple[float, float, float], heading: float
) -> None:
    pose = LookAt(target, root_position=root, heading=heading).sample(0.0)
    assert np.allclose(pose.rotations[pose.joint_mask], [0, 0, 0, 1], atol=1e-12)


def test_heading_turns_the_target_the_other_way() -> None:
    # facing +X (heading 90), a target at +Z is on the character's right: negative yaw
    m = LookAt(ahead(0), heading=90.0)
    m.sample(0.0)
    assert m.angles.gaze_yaw == pytest.approx(-90.0)


def test_eye_position_and_eye_height() -> None:
    m = LookAt((0.0, 1.2, 2.0), eye_height=1.2)
    assert np.allclose(m.sample(0.0).rotations[m.sample(0.0).joint_mask], [0, 0, 0, 1])
    m = LookAt((0.5, 1.5, 2.1), eye_position=(0.5, 1.5, 0.1))
    m.sample(0.0)
    assert (m.angles.gaze_yaw, m.angles.gaze_pitch) == pytest.approx((0.0, 0.0))


targets = st.tuples(st.floats(-6, 6), st.floats(-3, 6), st.floats(-6, 6))


@settings(max_examples=60, deadline=None)
@given(
    st.lists(targets, min_size=1, max_size=6),
    st.floats(-180, 180),
    st.floats(0, 1),
    st.lists(st.floats(0.001, 0.5), min_size=1, max_size=6),
)
def test_limits_never_exceeded_and_quaternions_unit(
    points: list[tuple[float, float, float]],
    heading: float,
    share: float,
    steps: list[float],
) -> None:
    target = Input("target", default=np.array(points[0]))
    m = LookAt(
        target, heading=heading, head_share=share, head_joints=("upperChest", "neck", "head")
    )
    t = 0.0
    for i, p in enumerate(points):
        target.feed(t, p)
        for dt in steps:
            t += dt
            pose = m.sample(t)
            assert_unit(pose)
            ey, ep = yaw_pitch(pose.rotation("leftEye"))
            assert abs(ey) <= 30.0 + 1e-6 and abs(ep) <= 20.0 + 1e-6, (i, ey, ep)
            a = m.angles
            assert abs(a.head_yaw) <= 60.0 + 1e-9 and abs(a.head_pitch) <= 40.0 + 1e-9
            assert abs(a.eye_yaw) <= 30.0 + 1e-9 and abs(a.eye_pitch) <= 20.0 + 1e-9
            for joint, share_j in (("upperChest", 0.2), ("neck", 0.35), ("head", 0.45)):
                jy, jp = yaw_pitch(pose.rotation(joint))
                assert abs(jy) <= share_j * 60.0 + 1e-6 and abs(jp) <= share_j * 40.0 + 1e-6


def test_smoothing_converges_without_overshoot() -> None:
    target = Input("target", default=np.array(ahead(0)))
    m = LookAt(target)
    m.sample(0.0)
    # each sample integrates from the previous one towards the target it sees, so a target
    # first seen at t = 0.51 is followed from t = 0.50 on
    target.feed(0.505, ahead(45))
    heads, gazes, eyes = [], [], []
    for i in range(1, 401):  # 10 ms steps to t = 4 s
        m.sample(i * 0.01)
        heads.append(m.angles.head_yaw)
        gazes.append(m.angles.gaze_yaw)
        eyes.append(m.angles.eye_yaw)
    assert all(b >= a - 1e-12 for a, b in itertools.pairwise(heads))
    assert all(b >= a - 1e-12 for a, b in itertools.pairwise(gazes))
    assert max(heads) <= 18.0 + 1e-12 and max(gazes) <= 45.0 + 1e-12
    assert max(eyes) <= 30.0 + 1e-12
    assert heads[-1] == pytest.approx(18.0, abs=1e-3)
    assert gazes[-1] == pytest.approx(45.0, abs=1e-9)
    assert eyes[-1] == pytest.approx(27.0, abs=1e-3)
    # one time constant after the step: 63 % (head 0.25 s, eyes 0.05 s)
    assert heads[74] == pytest.approx(18.0 * (1 - math.exp(-1)), rel=1e-6)  # t = 0.75
    assert gazes[54] == pytest.approx(45.0 * (1 - math.exp(-1)), rel=1e-6)  # t = 0.55
    # the eyes lead and then counter-rotate as the head catches up
    peak = int(np.argmax(eyes))
    assert eyes[peak] > eyes[-1] + 1.0 and 49 < peak < 80


def test_time_jumps_back_reset_and_far_forward_snap() -> None:
    target = Input("target", default=np.array(ahead(0)))
    m = LookAt(target)
    for i in range(50):
        m.sample(i / 90)
    target.feed(0.0, ahead(20))  # an older sample replaces the history from t = 0 on
    m.sample(0.2)  # backwards: reset, snap to the current target
    assert (m.angles.head_yaw, m.angles.eye_yaw) == pytest.approx((8.0, 12.0))
    target.feed(0.3, ahead(-20))
    m.sample(0.31)
    assert m.angles.head_yaw > 0.0  # still following
    m.sample(10.0)  # far forward (> snap_after): snap
    assert (m.angles.head_yaw, m.angles.eye_yaw) == pytest.approx((-8.0, -12.0))
    m.restart()
    target.feed(10.5, ahead(45))
    m.sample(10.5)
    assert m.angles.head_yaw == pytest.approx(18.0)


def test_same_time_twice_gives_the_same_pose() -> None:
    target = Input("target", default=np.array(ahead(0)))
    m = LookAt(target)
    m.sample(0.0)
    target.feed(0.1, ahead(30, -10))
    a = m.sample(0.2).rotations.copy()
    b = m.sample(0.2).rotations
    assert np.array_equal(a, b)


def test_weight_zero_is_identity_and_weight_fades() -> None:
    pose = LookAt(ahead(70, -30), weight=0.0).sample(0.0)
    assert pose.joints == frozenset(ROWS)
    assert np.array_equal(pose.rotations[pose.joint_mask], np.tile([0.0, 0.0, 0.0, 1.0], (4, 1)))
    m = LookAt(ahead(40), weight=Curve([0.0, 1.0], [0.0, 1.0]))
    yaws = []
    for i in range(0, 101):
        m.sample(i / 100)
        yaws.append(m.angles.head_yaw)
    assert yaws[0] == 0.0 and yaws[-1] == pytest.approx(16.0)
    assert yaws[50] == pytest.approx(8.0)
    assert all(b >= a for a, b in itertools.pairwise(yaws))
    # out-of-range weights are clamped
    m = LookAt(ahead(40), weight=3.0)
    m.sample(0.0)
    assert m.angles.head_yaw == pytest.approx(16.0)


def test_determinism() -> None:
    def run() -> list[np.ndarray]:
        target = Input("target")
        m = LookAt(target, heading=Curve([0.0, 2.0], [0.0, 30.0]))
        out = []
        for i in range(180):
            t = i / 90
            if i % 20 == 0:
                target.feed(t, ahead(-40 + i / 3, 10 - i / 10))
            out.append(m.sample(t).rotations.copy())
        return out

    assert all(np.array_equal(a, b) for a, b in zip(run(), run(), strict=True))


def test_invalid_targets_hold_the_last_one() -> None:
    target = Input("participant_head")  # not fed yet: reads a scalar 0 → straight ahead
    m = LookAt(target)
    pose = m.sample(0.0)
    assert np.allclose(pose.rotations[pose.joint_mask], [0, 0, 0, 1])
    target.feed(0.0, ahead(45))
    m.sample(2.0)
    assert m.angles.gaze_yaw == pytest.approx(45.0)
    target.feed(2.0, [math.nan, 1.0, 1.0])  # tracker dropout
    m.sample(2.1)
    assert m.angles.gaze_yaw == pytest.approx(45.0)
    target.feed(2.1, [0.0, EYE, 0.0])  # at the eyes
    m.sample(2.2)
    assert m.angles.gaze_yaw == pytest.approx(45.0)


def test_expression_mode_drives_look_morphs() -> None:
    m = LookAt(ahead(20, -10), mode="expression")
    pose = m.sample(0.0)
    assert pose.joints == frozenset({"neck", "head"})
    assert pose.morphs == frozenset({"lookLeft", "lookRight", "lookUp", "lookDown"})
    eye_yaw, eye_pitch = m.angles.eye_yaw, m.angles.eye_pitch
    assert eye_yaw > 0 and eye_pitch < 0
    assert pose.weight("lookLeft") == pytest.approx(eye_yaw / 30.0)
    assert pose.weight("lookUp") == pytest.approx(-eye_pitch / 20.0)
    assert pose.weight("lookRight") == 0.0 and pose.weight("lookDown") == 0.0
    pose = LookAt(ahead(-170), mode="expression").sample(0.0)
    assert pose.weight("lookRight") == pytest.approx(1.0)
    pose = LookAt(ahead(0, 80), mode="expression").sample(0.0)
    assert pose.weight("lookDown") == pytest.approx(1.0)
    pose = LookAt(ahead(30), mode="expression", weight=0.0).sample(0.0)
    assert np.all(pose.weights == 0.0)


def test_layers_over_idle_motion() -> None:
    idle = Keyframes.from_keys(
        rotations={
            "spine": [(0.0, quat.from_euler([3.0, 0.0, 0.0]))],
            "head": [(0.0, quat.from_euler([5.0, 0.0, 0.0]))],
        }
    )
    gaze = LookAt(Const(np.array(ahead(30))))
    pose = Override(gaze, idle).sample(0.0)
    assert pose.joints == frozenset({"spine", *ROWS})
    assert np.allclose(pose.rotation("spine"), quat.from_euler([3.0, 0.0, 0.0]))
    assert yaw_pitch(pose.rotation("head"))[0] == pytest.approx(HEAD * 12.0)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"head_share": 1.5}, "head_share"),
        ({"eye_yaw_limit": 0.0}, "eye_yaw_limit"),
        ({"head_time": -1.0}, "head_time"),
        ({"head_joints": ("spine",)}, "head_joints"),
        ({"head_joints": ("head", "head")}, "head_joints"),
        ({"mode": "eyes"}, "mode"),
        ({"eye_position": (0.0, 1.0)}, "eye_position"),
        ({"root_position": (0.0, math.nan, 0.0)}, "root_position"),
    ],
)
def test_bad_parameters(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(MotionError, match=match):
        LookAt((0.0, EYE, 1.0), **kwargs)  # type: ignore[arg-type]


def test_not_random_access() -> None:
    assert not LookAt((0.0, EYE, 1.0)).random_access


# ---------------------------------------------------------------------- XML
def _doc(body: str) -> str:
    return f'<Behaviour version="1">{body}</Behaviour>'


def test_xml_lookat_with_inputs() -> None:
    b = parse_behaviour(
        _doc(
            '<LookAt name="main" target="$participant_head" root_position="$character_root" '
            'heading="$character_heading_deg" head_time="0.2"/>'
        )
    )
    assert b.inputs == frozenset({"participant_head", "character_root", "character_heading_deg"})
    m = b.main
    assert np.allclose(m.sample(0.0).rotations[m.sample(0.0).joint_mask], [0, 0, 0, 1])
    b.feed("character_root", 0.0, [1.0, 0.0, 0.0])
    b.feed("character_heading_deg", 0.0, 90.0)
    b.feed("participant_head", 0.0, [3.0, EYE, 0.0])  # straight ahead of the turned character
    pose = m.sample(2.0)
    assert np.allclose(pose.rotations[pose.joint_mask], [0, 0, 0, 1], atol=1e-12)
    b.feed("participant_head", 2.0, [3.0, EYE, -2.0])  # to its left (-Z when facing +X)
    pose = m.sample(4.0)
    assert yaw_pitch(chain_gaze(pose))[0] == pytest.approx(45.0)


def test_xml_lookat_literal_and_signal_children() -> None:
    b = parse_behaviour(
        _doc(
            '<LookAt name="main" target="2 1.6 2" eye_position="0 1.6 0" mode="expression" '
            'head_joints="upperChest neck head">'
            '<weight><Curve times="0 1" values="0 1"/></weight></LookAt>'
        )
    )
    m = b.main
    assert m.sample(0.0).weight("lookLeft") == 0.0
    pose = m.sample(1.0)
    assert pose.weight("lookLeft") == pytest.approx(0.9)
    assert "upperChest" in pose.joints and "leftEye" not in pose.joints


@pytest.mark.parametrize(
    ("body", "match"),
    [
        ('<LookAt name="main"/>', "target"),
        ('<LookAt name="main" target="1 2"/>', "target"),
        ('<LookAt name="main" target="0 1 1" eye_height="1" eye_position="0 1 0"/>', "eye_"),
        ('<LookAt name="main" target="0 1 1" head_share="2"/>', "head_share"),
        ('<LookAt name="main" target="0 1 1" mode="eyes"/>', "mode"),
        ('<LookAt name="main" target="0 1 1" head_joints="spine"/>', "head_joints"),
        ('<LookAt name="main" target="0 1 1" head_time="0"/>', "head_time"),
    ],
)
def test_xml_lookat_errors(body: str, match: str) -> None:
    with pytest.raises(BehaviourError, match=match):
        parse_behaviour(_doc(body))


@settings(max_examples=80, deadline=None)
@given(st.floats(-50, 50), st.floats(-28, 28), st.floats(0.5, 8), st.floats(-180, 180))
def test_gaze_reaches_targets_within_the_combined_range(
    yaw: float, pitch: float, dist: float, heading: float
) -> None:
    # a target the eyes plus head can reach is looked at exactly, whatever the heading
    h = math.radians(heading)
    x, y, z = ahead(yaw, pitch, dist)
    target = (x * math.cos(h) + z * math.sin(h), y, -x * math.sin(h) + z * math.cos(h))
    pose = LookAt(target, heading=heading).sample(0.0)
    assert yaw_pitch(chain_gaze(pose)) == pytest.approx((yaw, pitch), abs=1e-6)
