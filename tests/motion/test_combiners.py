from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.motion.helpers import assert_pose_close, assert_unit, clips, euler, nod, sway, times_st
from woz_app.motion import (
    Add,
    Blend,
    ChannelLayout,
    Curve,
    Input,
    Keyframes,
    MotionError,
    MultiBlend,
    Override,
    Scale,
    Subtract,
    Zero,
    quat,
    uniform,
)

NOD = nod()  # head 0 → 10° → 0 over 1 s, neck yaw 5 → -5, blink, root z 0 → 0.2
SWAY = sway()  # spine roll, head pitch -3 → 3 over 2 s, happy 0.2 → 0.6, root heading 0 → 20°


def head_deg(p) -> float:  # type: ignore[no-untyped-def]
    return float(quat.to_euler(p.rotation("head"))[0])


def test_add_composes_rotations_and_adds_weights() -> None:
    a = Keyframes.from_keys(rotations={"head": [(0, euler(10))]}, weights={"aa": [(0, 0.25)]})
    b = Keyframes.from_keys(rotations={"head": [(0, euler(5))]}, weights={"aa": [(0, 0.5)]})
    p = Add(a, b)(0)
    assert head_deg(p) == pytest.approx(15)
    assert p.weight("aa") == pytest.approx(0.75)  # not 0.9 + ... (Piavca's bug)
    c = Keyframes.from_keys(rotations={"head": [(0, euler(0, 90))]})
    d = Keyframes.from_keys(rotations={"head": [(0, euler(90))]})
    expected = quat.mul(euler(0, 90), euler(90))  # q_first · q_second
    assert 1 - abs(np.dot(Add(c, d)(0).rotation("head"), expected)) < 1e-12


def test_add_single_channel_layers_fall_through() -> None:
    p = Add(NOD, SWAY)(0.5)
    assert p.joints == {"head", "neck", "spine"}
    assert p.morphs == {"blink", "happy"}
    assert p.weight("blink") == pytest.approx(NOD(0.5).weight("blink"))
    assert Add(NOD, SWAY).duration == 2.0


@settings(max_examples=30, deadline=None)
@given(clips(), times_st)
def test_add_zero_is_identity(k: Keyframes, t: float) -> None:
    assert_pose_close(Add(k, Zero())(t), k(t), channels=False)
    assert_pose_close(Add(Zero(), k)(t), k(t), channels=False)


@settings(max_examples=30, deadline=None)
@given(clips(), clips(), times_st)
def test_subtract_then_add_is_identity(a: Keyframes, b: Keyframes, t: float) -> None:
    assert_pose_close(Add(Subtract(a, b), b)(t), a(t), atol=1e-9, channels=False)


def test_subtract_table() -> None:
    a = Keyframes.from_keys(
        rotations={"head": [(0, euler(30))]},
        weights={"aa": [(0, 0.8)]},
        root_position=[(0, [1, 2, 3])],
    )
    b = Keyframes.from_keys(
        rotations={"head": [(0, euler(10))]},
        weights={"aa": [(0, 0.3)]},
        root_position=[(0, [1, 1, 1])],
    )
    p = Subtract(a, b)(0)
    assert head_deg(p) == pytest.approx(20)
    assert p.weight("aa") == pytest.approx(0.5)
    np.testing.assert_allclose(p.root_position, [0, 1, 2])


# Blend weight is the weight of the SECOND child (10° nod vs 30° pitch key):
#   w    0    0.25   0.5   1
#   deg  10   15     20    30
@pytest.mark.parametrize(("w", "deg"), [(0, 10), (0.25, 15), (0.5, 20), (1, 30), (-1, 10), (2, 30)])
def test_blend_weight_of_second_child(w: float, deg: float) -> None:
    a = Keyframes.from_keys(rotations={"head": [(0, euler(10))]}, weights={"aa": [(0, 0.0)]})
    b = Keyframes.from_keys(rotations={"head": [(0, euler(30))]}, weights={"aa": [(0, 1.0)]})
    p = Blend(a, b, w)(0)
    assert head_deg(p) == pytest.approx(deg)
    assert p.weight("aa") == pytest.approx(min(max(w, 0), 1))  # same direction as rotations


def test_blend_weight_signal_and_input() -> None:
    a, b = Zero(), Keyframes.from_keys(rotations={"head": [(0, euler(40))]})
    ramp = Blend(a, b, Curve([0, 2], [0, 1]))
    assert head_deg(ramp(1.0)) == pytest.approx(20)
    live = Input("w")
    blend = Blend(a, b, live)
    assert head_deg(blend(0)) == pytest.approx(0)
    live.feed(1.0, 0.5)
    assert head_deg(blend(1.0)) == pytest.approx(20)
    assert not blend.random_access
    assert 0 <= Blend(a, b, uniform(0, 1)).weight.value(0) <= 1


def test_blend_falls_through_single_sided_channels() -> None:
    p = Blend(NOD, SWAY, 0.5)(0.5)
    assert p.weight("blink") == pytest.approx(NOD(0.5).weight("blink"))
    assert p.weight("happy") == pytest.approx(SWAY(0.5).weight("happy"))
    assert 1 - abs(np.dot(p.rotation("spine"), SWAY(0.5).rotation("spine"))) < 1e-12


@settings(max_examples=30, deadline=None)
@given(clips(), st.floats(0, 1), times_st)
def test_blend_with_itself_is_itself(k: Keyframes, w: float, t: float) -> None:
    assert_pose_close(Blend(k, k, w)(t), k(t), atol=1e-9)
    assert_unit(Blend(k, k, w)(t))


@settings(max_examples=30, deadline=None)
@given(clips(), clips(), times_st)
def test_blend_weights_0_and_1_give_operands(a: Keyframes, b: Keyframes, t: float) -> None:
    layout = ChannelLayout.standard()
    # give both clips every channel the other has, so fall-through plays no part
    both_a = Override(a, Zero(layout=layout))
    both_b = Override(b, Zero(layout=layout))
    assert_pose_close(Blend(both_a, both_b, 0.0)(t), both_a(t))
    assert_pose_close(Blend(both_a, both_b, 1.0)(t), both_b(t))


def test_override_first_wins() -> None:
    p = Override(NOD, SWAY)(0.5)
    assert head_deg(p) == pytest.approx(head_deg(NOD(0.5)))
    assert 1 - abs(np.dot(p.rotation("spine"), SWAY(0.5).rotation("spine"))) < 1e-12
    np.testing.assert_allclose(p.root_position, NOD(0.5).root_position)
    assert p.has_root_rotation  # only SWAY defines it
    q = Override(SWAY, NOD)(0.5)
    assert head_deg(q) == pytest.approx(head_deg(SWAY(0.5)))


def test_multiblend_normalises_weights() -> None:
    a = Keyframes.from_keys(rotations={"head": [(0, euler(0))]}, weights={"aa": [(0, 0.0)]})
    b = Keyframes.from_keys(rotations={"head": [(0, euler(30))]}, weights={"aa": [(0, 1.0)]})
    c = Keyframes.from_keys(weights={"oh": [(0, 1.0)]})
    p = MultiBlend([a, b, c], [1, 3, 5])(0)
    assert p.weight("aa") == pytest.approx(0.75)  # normalised over the children defining aa
    assert p.weight("oh") == pytest.approx(1.0)
    assert 0 < head_deg(p) < 30
    q = MultiBlend([a, b], [0, 2])(0)
    assert head_deg(q) == pytest.approx(30)
    zero_w = MultiBlend([a, b], [0, 0])(0)  # all-zero weights count as equal
    assert zero_w.weight("aa") == pytest.approx(0.5)


def test_multiblend_aligns_hemispheres() -> None:
    a = Keyframes.from_keys(rotations={"head": [(0, euler(20))]})
    b = Keyframes.from_keys(rotations={"head": [(0, -euler(20))]})
    assert head_deg(MultiBlend([a, b])(0)) == pytest.approx(20)


@settings(max_examples=20, deadline=None)
@given(clips(), st.lists(st.floats(0.01, 5), min_size=3, max_size=3), times_st)
def test_multiblend_of_copies_is_the_copy(k: Keyframes, w: list[float], t: float) -> None:
    assert_pose_close(MultiBlend([k, k, k], w)(t), k(t), atol=1e-9)


def test_combiner_errors() -> None:
    with pytest.raises(MotionError):
        Add()
    with pytest.raises(MotionError, match="weights"):
        MultiBlend([NOD, SWAY], [1.0])
    with pytest.raises(MotionError, match="not a motion"):
        Add(NOD, 3)  # type: ignore[arg-type]


def test_children_aligned_on_union_layout() -> None:
    custom = Keyframes.from_keys(weights={"mouthSmileLeft": [(0, 0.7)]})
    before = NOD.layout
    combo = Add(NOD, custom)
    assert all(c.layout is combo.layout for c in combo.children)
    assert NOD.layout is before  # the child given is never moved: the parent holds a copy
    assert "mouthSmileLeft" not in NOD.layout.morph_index
    assert combo(0).weight("mouthSmileLeft") == pytest.approx(0.7)
    assert combo(0.5).weight("blink") == pytest.approx(1.0)


def test_a_child_shared_by_two_parents_leaves_the_first_tree_alone() -> None:
    shared = nod("shared")
    first = Add(shared, sway())  # built on the standard layout
    layout, pose = first.layout, first(0.5)
    custom = Keyframes.from_keys(weights={"mouthFrownRight": [(0, 0.3)]})
    second = Add(shared, custom)  # holds a private copy of `shared` on an extended layout
    assert first.layout is layout is shared.layout
    assert second.layout is not layout and second.children[0] is not shared
    assert first.children[0] is shared
    assert_pose_close(first(0.5), pose)
    assert_pose_close(first(0.5), Add(nod(), sway())(0.5), channels=False)


@st.composite
def trees(draw: st.DrawFn, depth: int = 2):  # type: ignore[no-untyped-def]
    """A random composition of clips with every combinator and the space transforms."""
    if depth == 0 or draw(st.booleans()):
        return draw(clips())
    kind = draw(st.sampled_from(["add", "sub", "blend", "multi", "over", "scale"]))
    a, b = draw(trees(depth - 1)), draw(trees(depth - 1))
    if kind == "add":
        return Add(a, b)
    if kind == "sub":
        return Subtract(a, b)
    if kind == "blend":
        return Blend(a, b, draw(st.floats(0, 1)))
    if kind == "multi":
        return MultiBlend([a, b], draw(st.lists(st.floats(0, 3), min_size=2, max_size=2)))
    if kind == "over":
        return Override(a, b)
    return Scale(a, draw(st.floats(-2, 2)))


@settings(max_examples=40, deadline=None)
@given(trees(), times_st)
def test_unit_quaternions_through_any_composition(m, t: float) -> None:  # type: ignore[no-untyped-def]
    p = m(t)
    assert_unit(p, atol=1e-9)
    assert np.all(np.isfinite(p.weights)) and np.all(np.isfinite(p.root_position))
    assert m.random_access
