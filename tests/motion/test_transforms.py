from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from tests.motion.helpers import assert_pose_close, assert_unit, clips, euler, nod, sway, times_st
from woz_app.motion import (
    Curve,
    Keyframes,
    Mask,
    MotionError,
    Reposition,
    Scale,
    SubMotion,
    TimeOffset,
    TimeScale,
    TimeWarp,
    Zero,
    quat,
)

NOD = nod()  # head 0 → 10° (t=0.5) → 0 (t=1); blink 0 → 1 → 0; root z 0 → 0.2


def head_deg(p) -> float:  # type: ignore[no-untyped-def]
    return float(quat.to_euler(p.rotation("head"))[0])


# TimeScale factor 2:  out t   0   0.25  0.5   1
#                      child t 0   0.5   1     2 (held)
@pytest.mark.parametrize(("t", "child_t"), [(-1, 0), (0, 0), (0.25, 0.5), (0.5, 1.0), (1, 1.0)])
def test_time_scale_table(t: float, child_t: float) -> None:
    ts = TimeScale(NOD, 2.0)
    assert ts.duration == 0.5
    assert_pose_close(ts(t), NOD(child_t))


def test_time_scale_rejects_non_positive() -> None:
    for bad in (0, -1):
        with pytest.raises(MotionError, match="factor"):
            TimeScale(NOD, bad)


@settings(max_examples=30, deadline=None)
@given(clips(), st.floats(0.2, 5), times_st)
def test_time_scale_inverse_is_identity(k: Keyframes, f: float, t: float) -> None:
    twice = TimeScale(TimeScale(k, f), 1 / f)
    assert twice.duration == pytest.approx(k.duration)
    assert_pose_close(twice(t), k(t), atol=1e-9)


# TimeOffset 0.5:  out t 0    0.5   1.0   1.5   3
#                child t 0(h) 0     0.5   1     1(h)
@pytest.mark.parametrize(("t", "child_t"), [(0, 0), (0.5, 0), (1.0, 0.5), (1.5, 1.0), (3, 1.0)])
def test_time_offset_table(t: float, child_t: float) -> None:
    off = TimeOffset(NOD, 0.5)
    assert off.duration == 1.5
    assert_pose_close(off(t), NOD(child_t))
    assert TimeOffset(NOD, -2).duration == 0.0


# SubMotion 0.25..0.75: out t 0 → child 0.25, 0.5 → 0.75, duration 0.5
@pytest.mark.parametrize(
    ("t", "child_t"), [(-1, 0.25), (0, 0.25), (0.25, 0.5), (0.5, 0.75), (2, 0.75)]
)
def test_submotion_table(t: float, child_t: float) -> None:
    sub = SubMotion(NOD, 0.25, 0.75)
    assert sub.duration == 0.5
    assert_pose_close(sub(t), NOD(child_t))


def test_submotion_errors() -> None:
    with pytest.raises(MotionError):
        SubMotion(NOD, 0.8, 0.2)
    with pytest.raises(MotionError, match="unbounded"):
        SubMotion(TimeWarp(NOD, 0.0), 0.0)
    assert SubMotion(NOD).duration == NOD.duration


def test_time_warp_follows_signal() -> None:
    h = Curve([0, 2], [1.0, 0.0])  # play backwards at half speed
    tw = TimeWarp(NOD, h)
    assert tw.duration == 2.0
    for t in (0, 0.5, 1, 2, 3):
        assert_pose_close(tw(t), NOD(h.value(t)))
    assert tw.random_access


# Scale 2 of a 10° nod gives 20°, blink doubles, root doubles
def test_scale_table() -> None:
    s = Scale(NOD, 2.0)
    assert head_deg(s(0.5)) == pytest.approx(20.0)
    assert s(0.5).weight("blink") == pytest.approx(2 * NOD(0.5).weight("blink"))
    np.testing.assert_allclose(s(1).root_position, [0, 0, 0.4])
    assert head_deg(Scale(NOD, 0)(0.5)) == pytest.approx(0)


@settings(max_examples=30, deadline=None)
@given(clips(), st.floats(0.1, 4), times_st)
def test_scale_laws(k: Keyframes, s: float, t: float) -> None:
    assert_pose_close(Scale(k, 1.0)(t), k(t))
    p = k(t)
    # the law holds while the scaled angle stays below π (angles wrap beyond)
    assume(float(np.max(quat.angle(p.rotations, quat.IDENTITY))) * max(s, 1.0) < np.pi - 1e-3)
    assume(float(quat.angle(p.root_rotation, quat.IDENTITY)) * max(s, 1.0) < np.pi - 1e-3)
    assert_pose_close(Scale(Scale(k, s), 1 / s)(t), p, atol=1e-8)
    assert_unit(Scale(k, s)(t))


def test_mask_keeps_or_drops_channels() -> None:
    keep = Mask(NOD, joints=["head"], morphs=["blink"])
    p = keep(0.5)
    assert p.joints == {"head"} and p.morphs == {"blink"} and not p.has_root
    assert head_deg(p) == pytest.approx(10)
    drop = Mask(NOD, joints=["head"], exclude=True)
    q = drop(0.5)
    assert q.joints == {"neck"} and q.morphs == {"blink"} and q.has_root
    np.testing.assert_allclose(q.rotations[q.layout.joint_index["head"]], quat.IDENTITY)
    only_root = Mask(NOD, root=True)
    assert only_root(0.5).joints == frozenset() and only_root(0.5).has_root
    assert not Mask(NOD, root=True, exclude=True)(0.5).has_root


@settings(max_examples=30, deadline=None)
@given(
    clips(),
    st.lists(st.sampled_from(["head", "neck", "spine", "jaw"]), max_size=3),
    st.booleans(),
    st.booleans(),
    times_st,
)
def test_mask_is_idempotent(
    k: Keyframes, joints: list[str], root: bool, ex: bool, t: float
) -> None:
    once = Mask(k, joints=joints, morphs=["blink"], root=root, exclude=ex)
    twice = Mask(once, joints=joints, morphs=["blink"], root=root, exclude=ex)
    assert_pose_close(twice(t), once(t))


def test_reposition_starts_at_given_place_and_heading() -> None:
    walk = Keyframes.from_keys(
        root_position=[(0, [1, 0.1, 1]), (1, [1, 0.1, 2])],  # walks +Z from (1, 0.1, 1)
        root_rotation=[(0, euler(0, 0)), (1, euler(0, 0))],
        interpolation="linear",
    )
    r = Reposition(walk, position=[5, 0, 5], heading=90)
    np.testing.assert_allclose(r(0).root_position, [5, 0.1, 5], atol=1e-12)
    # +Z turned by 90° about +Y is +X
    np.testing.assert_allclose(r(1).root_position, [6, 0.1, 5], atol=1e-12)
    assert np.degrees(quat.angle(r(1).root_rotation, euler(0, 90))) == pytest.approx(0, abs=1e-6)
    start = r(1)
    r2 = Reposition(walk)
    r2.start_from(start)
    np.testing.assert_allclose(r2(1).root_position, [7, 0.1, 5], atol=1e-12)
    no_root = Reposition(Zero(1).__class__(1))
    assert no_root(0).has_root  # Zero defines the root


def test_random_access_propagates() -> None:
    assert TimeScale(sway(), 1.5).random_access
    assert not TimeOffset(sway(), 0.0).__class__(Zero(1), 0).needs_rng
    from woz_app.motion import uniform

    assert not TimeScale(sway(), uniform(1, 2)).random_access
    assert math.isinf(TimeWarp(NOD, 0.3).duration)
