"""Compiled plans equal the interpreted trees (issue 13): every node kind, random trees, batches.

Each case builds the same tree twice from one description: one copy is compiled
(:func:`woz_app.motion.plan.compile_tree`), the other is sampled by the interpreter, and both
must give the same poses to 1e-9 on every channel, with the same channel sets, at times
before, inside and past the clips (key times included).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from woz_app.motion import (
    FSM,
    Add,
    Blend,
    Choice,
    Keyframes,
    Loop,
    Mask,
    Motion,
    MultiBlend,
    Override,
    Pose,
    RandomChoice,
    Scale,
    Sequence,
    SubMotion,
    Subtract,
    TimeOffset,
    TimeScale,
    TimeWarp,
    Zero,
    sample_all,
)
from woz_app.motion.choice import State, Transition
from woz_app.motion.params import uniform
from woz_app.motion.plan import Plan, can_compile, clear_plans, compile_tree
from woz_app.motion.signals import Curve

JOINTS = ("hips", "spine", "chest", "neck", "head", "leftUpperArm")
MORPHS = ("blink", "happy", "aa")
GRIDS = (
    np.array([0.0, 0.25, 0.5, 1.0]),
    np.array([0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8]),
    np.array([0.2, 0.9]),
    np.array([0.0]),
)
TIMES = [-0.3, 0.0, 0.05, 0.1, 0.25, 0.333, 0.5, 0.61, 0.8, 0.9, 1.0, 1.37, 2.0, 2.55, 3.3, 5.0]


def assert_same(actual: Pose, expected: Pose, atol: float = 1e-9) -> None:
    """Poses equal to ``atol`` on every array, with the same channels (signs included)."""
    __tracebackhide__ = True
    assert actual.layout == expected.layout
    assert np.array_equal(actual.joint_mask, expected.joint_mask), "joint channels differ"
    assert np.array_equal(actual.morph_mask, expected.morph_mask), "morph channels differ"
    assert actual.has_root_position == expected.has_root_position
    assert actual.has_root_rotation == expected.has_root_rotation
    np.testing.assert_allclose(actual.rotations, expected.rotations, rtol=0, atol=atol)
    np.testing.assert_allclose(actual.weights, expected.weights, rtol=0, atol=atol)
    np.testing.assert_allclose(actual.root_position, expected.root_position, rtol=0, atol=atol)
    np.testing.assert_allclose(actual.root_rotation, expected.root_rotation, rtol=0, atol=atol)


def _quat(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


def clip(
    seed: int,
    joints: tuple[str, ...] = JOINTS[:3],
    morphs: tuple[str, ...] = MORPHS[:2],
    *,
    grid: int = 0,
    interpolation: str = "linear",
    root: bool = False,
) -> Keyframes:
    """A clip with random keys on ``GRIDS[grid]`` (same seed, same keys)."""
    rng = np.random.default_rng(seed)
    times = GRIDS[grid]
    return Keyframes.from_keys(
        rotations={j: [(float(t), _quat(rng)) for t in times] for j in joints},
        weights={m: [(float(t), float(rng.uniform(0, 1))) for t in times] for m in morphs},
        root_position=[(float(t), rng.normal(size=3)) for t in times] if root else None,
        root_rotation=[(float(t), _quat(rng)) for t in times] if root else None,
        interpolation=interpolation,
    )


def check(build: Callable[[], Motion], times: list[float] = TIMES) -> Motion:
    """Compile one copy, interpret another, compare at ``times``; return the compiled one.

    A lone clip gets its plan here directly (``compile_tree`` leaves lone leaves alone).
    """
    compiled, interpreted = build(), build()
    if compiled.children:
        assert compile_tree(compiled) == 1
    else:
        assert compile_tree(compiled) == 0
        compiled._plan = Plan([compiled])
    for t in times:
        assert_same(compiled.sample(t), interpreted.sample(t))
    return compiled


# ---------------------------------------------------------------------- every node kind
KINDS: dict[str, Callable[[], Motion]] = {
    "keyframes linear": lambda: clip(1),
    "keyframes cubic with root": lambda: clip(2, interpolation="cubic", root=True),
    "keyframes step": lambda: clip(3, interpolation="step", grid=1),
    "keyframes one key": lambda: clip(4, grid=3),
    "keyframes late start": lambda: clip(5, grid=2, interpolation="cubic"),
    "keyframes two time grids": lambda: Override(
        clip(6, JOINTS[:2], ()), clip(7, (), MORPHS, grid=1)
    ),
    "zero under add": lambda: Add(clip(8), Zero(1.0)),
    "add three": lambda: Add(clip(9), clip(10, JOINTS[2:5], MORPHS[1:]), clip(11, root=True)),
    "add additive layer": lambda: Add(clip(12, JOINTS), clip(13, JOINTS[:2], ())),
    "subtract": lambda: Subtract(clip(14, root=True), clip(15, JOINTS[1:4], MORPHS[:1])),
    "override partial": lambda: Override(
        clip(16, JOINTS[:2], MORPHS[:1]), clip(17, JOINTS, MORPHS)
    ),
    "override same channels": lambda: Override(clip(18), clip(19)),
    "blend constant": lambda: Blend(clip(20), clip(21), 0.3),
    "blend different channels": lambda: Blend(
        clip(22, JOINTS[:3], MORPHS[:1], root=True), clip(23, JOINTS[2:], MORPHS, grid=1), 0.6
    ),
    "blend curve weight": lambda: Blend(clip(24), clip(25), Curve([0.0, 1.0], [0.0, 1.0])),
    "blend weight outside 0..1": lambda: Blend(clip(26), clip(27), Curve([0.0, 2.0], [-0.5, 1.5])),
    "multiblend constant": lambda: MultiBlend([clip(28), clip(29), clip(30)], [0.5, 0.3, 0.2]),
    "multiblend one child": lambda: MultiBlend([clip(31)]),
    "multiblend zero weights": lambda: MultiBlend([clip(32), clip(33)], [0.0, 0.0]),
    "multiblend different channels": lambda: MultiBlend(
        [clip(34, JOINTS[:2], MORPHS[:1], root=True), clip(35, JOINTS[1:], MORPHS, grid=1)],
        [0.7, 0.3],
    ),
    "multiblend signal weights": lambda: MultiBlend(
        [clip(36), clip(37)], [Curve([0.0, 1.0], [1.0, 0.0]), 0.5]
    ),
    "multiblend fused loops": lambda: Add(
        MultiBlend([Loop(clip(k, grid=1)) for k in (38, 39, 40)], [0.5, 0.3, 0.2]),
        Loop(clip(41, JOINTS[:2], (), grid=1)),
    ),
    "clip blend of morph-only cubic clips": lambda: MultiBlend(
        [clip(k, (), MORPHS, interpolation="cubic") for k in (100, 101)], [0.7, 0.3]
    ),
    "clip blend of rotation-only clips": lambda: MultiBlend(
        [clip(k, JOINTS, ()) for k in (102, 103, 104)], [1.0, 2.0, 3.0]
    ),
    "clip blend with a negative weight": lambda: MultiBlend(
        [clip(k) for k in (105, 106, 107)], [-1.0, 2.0, 0.5]
    ),
    "clip blend under one time chain": lambda: MultiBlend(
        [TimeScale(TimeOffset(Loop(clip(k, grid=1)), 0.2), 1.5) for k in (108, 109)], [0.4, 0.6]
    ),
    "multiblend fused with heavy change": lambda: MultiBlend(
        [TimeScale(clip(k), 1.5) for k in (42, 43)], [Curve([0.0, 1.0], [0.0, 1.0]), 0.5]
    ),
    "scale": lambda: Scale(clip(44, root=True), 0.4),
    "scale one": lambda: Scale(clip(45), 1.0),
    "mask keep": lambda: Mask(clip(46, JOINTS, MORPHS, root=True), JOINTS[:2], MORPHS[:1]),
    "mask exclude with root": lambda: Mask(
        clip(47, JOINTS, MORPHS, root=True), JOINTS[:1], (), root=True, exclude=True
    ),
    "time scale": lambda: TimeScale(clip(48), 2.5),
    "time offset": lambda: TimeOffset(clip(49), 0.35),
    "sub motion": lambda: SubMotion(clip(50, grid=1), 0.15, 0.6),
    "time warp": lambda: TimeWarp(clip(51), Curve([0.0, 2.0], [1.0, 0.0])),
    "loop hard wrap": lambda: Loop(clip(52)),
    "loop smooth wrap": lambda: Loop(clip(53, root=True), smooth=0.3),
    "loop counted": lambda: Loop(clip(54, grid=1), count=2, smooth=0.2),
    "loop of zero length": lambda: Loop(clip(55, grid=3)),
    "loop of an unbounded child": lambda: Loop(Loop(clip(57), smooth=0.2), count=3),
    "nested loops and offsets": lambda: Loop(TimeOffset(Loop(clip(56), count=2), 0.2), smooth=0.1),
}


@pytest.mark.parametrize("kind", list(KINDS))
def test_plan_equals_interpreter_on_every_node_kind(kind: str) -> None:
    compiled = check(KINDS[kind])
    assert compiled._plan is not None  # the whole tree is one island


def test_a_shared_lookup_and_fused_clips_are_used() -> None:
    tree = KINDS["multiblend fused loops"]()
    compile_tree(tree)
    plan = tree._plan
    assert isinstance(plan, Plan)
    kinds = [type(s).__name__ for s in plan._steps]
    # one loop phase, one key lookup, the three blended clips in one step, the layer in another
    assert kinds.count("LoopTimeStep") == 1
    assert kinds.count("LookupStep") == 1
    assert kinds.count("ClipBlendStep") == 2
    assert "KeyframesStep" not in kinds  # one slerped and one linear group: the lean step


@pytest.mark.parametrize(
    ("kind", "one_step"),
    [
        ("multiblend constant", True),
        ("clip blend of morph-only cubic clips", True),
        ("clip blend of rotation-only clips", True),
        ("clip blend with a negative weight", True),
        ("clip blend under one time chain", True),
        ("multiblend zero weights", True),
        ("multiblend signal weights", False),  # weights change: the two-step form
        ("multiblend different channels", False),
        ("multiblend fused with heavy change", False),
    ],
)
def test_constant_blends_of_clips_on_one_clock_are_one_step(kind: str, one_step: bool) -> None:
    tree = KINDS[kind]()
    compile_tree(tree)
    assert isinstance(tree._plan, Plan)
    kinds = [type(s).__name__ for s in tree._plan._steps]
    assert ("MultiBlendStep" not in kinds) is one_step


def test_a_cubic_or_rooted_clip_blend_keeps_the_two_step_form() -> None:
    def cubic() -> Motion:
        return MultiBlend([clip(k, interpolation="cubic") for k in (110, 111)], [0.5, 0.5])

    def rooted() -> Motion:
        return MultiBlend([clip(k, root=True) for k in (112, 113)], [0.5, 0.5])

    for build in (cubic, rooted):
        tree = check(build)
        assert isinstance(tree._plan, Plan)
        assert "MultiBlendStep" in [type(s).__name__ for s in tree._plan._steps]


# ---------------------------------------------------------------------- dynamic nodes above islands
def _choice() -> Motion:
    return Choice(
        {"a": Loop(Add(clip(60), clip(61, JOINTS[:1], ()))), "b": Blend(clip(62), clip(63), 0.4)},
        default="a",
        blend=0.3,
    )


def _fsm() -> Motion:
    return FSM(
        [State("up", Loop(clip(64))), State("down", MultiBlend([clip(65), clip(66)], [1, 2]))],
        [Transition("*", "down", "go_down"), Transition("*", "up", "go_up")],
        initial="up",
        blend=0.25,
    )


def _random_choice() -> Motion:
    tree = Loop(RandomChoice([Scale(clip(67), 0.5), TimeOffset(clip(68), 0.1)], blend=0.2))
    tree.seed(11)
    return tree


def _sequence() -> Motion:
    return Sequence(
        [clip(69), Blend(clip(70), clip(71, grid=1), 0.5), Loop(clip(72), count=2)], blend=0.2
    )


def _live_loop() -> Motion:
    tree = Loop(TimeOffset(Add(clip(73), clip(74)), uniform(0.0, 0.5)))
    tree.seed(5)
    return tree


DYNAMIC: dict[str, tuple[Callable[[], Motion], list[tuple[float, str]], int]] = {
    "choice": (_choice, [(0.4, "b"), (1.3, "a"), (2.2, "b")], 2),
    "fsm": (_fsm, [(0.5, "go_down"), (1.6, "go_up"), (2.0, "go_down")], 2),
    "random choice": (_random_choice, [], 2),
    "sequence": (_sequence, [], 2),
    "live loop with a random offset": (_live_loop, [], 1),
}


@pytest.mark.parametrize("kind", list(DYNAMIC))
def test_islands_below_choices_fsms_and_sequences_equal_the_interpreter(kind: str) -> None:
    build, events, islands = DYNAMIC[kind]
    compiled, interpreted = build(), build()
    assert not can_compile(compiled)
    assert compile_tree(compiled) == islands  # the subtrees below the dynamic nodes
    pending = list(events)
    for t in np.arange(0.0, 4.0, 1 / 30).tolist():
        while pending and pending[0][0] <= t:
            _, event = pending.pop(0)
            compiled.send(event, t)
            interpreted.send(event, t)
        assert_same(compiled.sample(t), interpreted.sample(t))


# ---------------------------------------------------------------------- random trees
LEAF = st.builds(
    lambda seed, js, ms, grid, interp, root: ("clip", seed, js, ms, grid, interp, root),
    st.integers(0, 10_000),
    st.sets(st.sampled_from(JOINTS), max_size=4).map(lambda s: tuple(sorted(s))),
    st.sets(st.sampled_from(MORPHS), max_size=2).map(lambda s: tuple(sorted(s))),
    st.integers(0, len(GRIDS) - 1),
    st.sampled_from(["linear", "cubic", "step"]),
    st.booleans(),
) | st.just(("zero",))


def _node(children: st.SearchStrategy[Any]) -> st.SearchStrategy[Any]:
    pair = st.tuples(children, children)
    many = st.lists(children, min_size=1, max_size=3)
    weight = st.floats(-0.2, 1.2)
    return st.one_of(
        st.tuples(st.just("add"), many),
        st.tuples(st.just("subtract"), pair),
        st.tuples(st.just("override"), many),
        st.tuples(st.just("blend"), pair, weight, st.booleans()),
        st.tuples(
            st.just("multiblend"), many, st.lists(st.floats(0.0, 2.0), min_size=3, max_size=3)
        ),
        st.tuples(st.just("scale"), children, st.floats(-1.0, 2.0)),
        st.tuples(
            st.just("mask"),
            children,
            st.sets(st.sampled_from(JOINTS)),
            st.booleans(),
            st.booleans(),
        ),
        st.tuples(st.just("timescale"), children, st.floats(0.2, 3.0)),
        st.tuples(st.just("timeoffset"), children, st.floats(-1.0, 1.0)),
        st.tuples(st.just("submotion"), children, st.floats(0.0, 0.4), st.floats(0.0, 0.6)),
        st.tuples(
            st.just("loop"),
            children,
            st.sampled_from([None, 1, 2]),
            st.sampled_from([0.0, 0.1, 0.4]),
        ),
    )


TREES = st.recursive(LEAF, _node, max_leaves=7)


def build(spec: Any) -> Motion:
    """The tree a spec describes (a new object every call)."""
    kind = spec[0]
    if kind == "clip":
        _, seed, js, ms, grid, interp, root = spec
        return clip(seed, js, ms, grid=grid, interpolation=interp, root=root)
    if kind == "zero":
        return Zero(0.5)
    if kind == "add":
        return Add(*(build(c) for c in spec[1]))
    if kind == "subtract":
        return Subtract(build(spec[1][0]), build(spec[1][1]))
    if kind == "override":
        return Override(*(build(c) for c in spec[1]))
    if kind == "blend":
        _, (a, b), w, curve = spec
        weight = Curve([0.0, 2.0], [w, 1.0 - w]) if curve else w
        return Blend(build(a), build(b), weight)
    if kind == "multiblend":
        _, kids, ws = spec
        return MultiBlend([build(c) for c in kids], ws[: len(kids)])
    if kind == "scale":
        return Scale(build(spec[1]), spec[2])
    if kind == "mask":
        _, child, js, root, exclude = spec
        return Mask(build(child), sorted(js), MORPHS[:1], root=root, exclude=exclude)
    if kind == "timescale":
        return TimeScale(build(spec[1]), spec[2])
    if kind == "timeoffset":
        return TimeOffset(build(spec[1]), spec[2])
    if kind == "submotion":
        _, child, start, length = spec
        inner = build(child)
        end = start + length
        if math.isfinite(inner.duration):
            end = min(end, max(inner.duration, start))
        return SubMotion(inner, start, end)
    if kind == "loop":
        _, child, count, smooth = spec
        return Loop(build(child), count=count, smooth=smooth)
    raise AssertionError(kind)


@settings(max_examples=60, deadline=None)
@given(TREES)
def test_random_trees_compile_to_the_interpreter(spec: Any) -> None:
    compiled, interpreted = build(spec), build(spec)
    compile_tree(compiled)
    for t in TIMES:
        assert_same(compiled.sample(t), interpreted.sample(t))


# ---------------------------------------------------------------------- batches
def _crowd_member(k: int) -> Motion:
    """A character of a crowd: the same clips, its own phase, speed and blend weights."""
    return Add(
        MultiBlend(
            [Loop(TimeOffset(clip(s, grid=1), 0.07 * k)) for s in (80, 81, 82)],
            [0.5, 0.3 + 0.01 * k, 0.2],
        ),
        Loop(TimeScale(clip(83 + k % 3, JOINTS[:2], (), grid=1, root=True), 1.0 + 0.1 * k)),
    )


def test_sample_all_equals_sampling_each_character() -> None:
    crowd = [_crowd_member(k) for k in range(12)]
    alone = [_crowd_member(k) for k in range(12)]
    for t in TIMES:
        together = sample_all(crowd, t)
        for pose, motion in zip(together, alone, strict=True):
            assert_same(pose, motion.sample(t), atol=1e-12)
    lead = crowd[0]._plan
    assert isinstance(lead, Plan)
    batched = [p for p in lead._batches.values() if p is not None]
    assert [p.batch_size for p in batched] == [12]  # evaluated as one batch


def test_sample_all_mixes_batches_single_plans_and_interpreted_trees() -> None:
    def crowd() -> list[Motion]:
        return [
            _crowd_member(0),
            _fsm(),
            _crowd_member(1),
            clip(90),
            _sequence(),
            _crowd_member(2),
            Blend(clip(91), clip(92), 0.5),
        ]

    together, alone = crowd(), crowd()
    for t in TIMES:
        for pose, motion in zip(sample_all(together, t), alone, strict=True):
            assert_same(pose, motion.sample(t), atol=1e-12)


def test_sample_all_of_nothing_is_nothing() -> None:
    assert sample_all([], 1.0) == []


def test_a_batch_of_different_structures_is_refused_and_sampled_alone() -> None:
    a, b = TimeScale(clip(93), 1.0), TimeScale(clip(94, JOINTS[:1]), 1.0)
    compile_tree(a)
    compile_tree(b)
    assert isinstance(a._plan, Plan) and isinstance(b._plan, Plan)
    assert a._plan.batched_with([b._plan]) is None
    for t in TIMES:
        pa, pb = sample_all([a, b], t)
        assert_same(pa, clip(93).sample(t), atol=1e-12)
        assert_same(pb, clip(94, JOINTS[:1]).sample(t), atol=1e-12)


def test_lone_clips_keep_the_interpreter_and_a_layout_change_drops_a_plan() -> None:
    lone = clip(96)
    assert compile_tree(lone) == 0 and lone._plan is None
    tree = Add(clip(97), clip(98))
    assert compile_tree(tree) == 1 and tree._plan is not None
    tree.set_layout(tree.layout.extended(["tail"]))
    assert tree._plan is None
    assert_same(tree.sample(0.3), Add(clip(97), clip(98)).sample(0.3).with_layout(tree.layout))


def test_poses_from_a_plan_are_new_values_each_frame() -> None:
    tree = Scale(clip(95), 0.5)
    compile_tree(tree)
    first = tree.sample(0.1)
    held = first.rotations.copy()
    tree.sample(0.7)
    np.testing.assert_array_equal(first.rotations, held)


@pytest.mark.parametrize("x", [0.0, 1e-8, 0.01, -0.1, 0.25, 0.4, -0.5, 0.5])
def test_the_polynomial_sine_of_large_batches_is_sin_to_1e_11(x: float) -> None:
    from woz_app.motion.plan.keyframe_step import _small_sin

    assert abs(float(_small_sin(np.array([x]))[0]) - math.sin(x)) < 1.3e-11


def _blend_member(
    k: int, *, weights: tuple[float, ...] = (0.5, 0.3, 0.2), swap: bool = False
) -> Motion:
    """A constant blend of three large-angle clips on subsets of the channels, own phase."""
    seeds = (121, 120, 122) if swap else (120, 121, 122)
    return TimeOffset(MultiBlend([clip(s) for s in seeds], list(weights)), -0.13 * k)


@pytest.mark.parametrize(
    ("name", "one_step"),
    [("same weights and clips", True), ("own weights", False), ("clips swapped", False)],
)
def test_a_batch_of_clip_blends_equals_each_character_alone(name: str, one_step: bool) -> None:
    def member(k: int) -> Motion:
        if name == "own weights":
            return _blend_member(k, weights=(0.5, 0.3 + 0.01 * k, 0.2))
        return _blend_member(k, swap=name == "clips swapped" and k % 2 == 1)

    crowd = [member(k) for k in range(9)]
    alone = [member(k) for k in range(9)]
    for m in alone:
        clear_plans(m)
    for t in TIMES:
        for pose, motion in zip(sample_all(crowd, t), alone, strict=True):
            assert_same(pose, motion.sample(t))
    lead = crowd[0]._plan
    assert isinstance(lead, Plan)
    (batched,) = [p for p in lead._batches.values() if p is not None]
    assert batched.batch_size == 9
    assert ("MultiBlendStep" not in [type(s).__name__ for s in batched._steps]) is one_step


def test_a_large_crowd_batch_equals_each_character_alone() -> None:
    # 40 characters × 3 fused clips × 55 joints: large enough for the polynomial-sine path
    from woz_app.bench.crowd import same_work_character

    crowd = [same_work_character(0.37 * k % 4.0) for k in range(40)]
    alone = [same_work_character(0.37 * k % 4.0) for k in range(40)]
    for m in alone:
        clear_plans(m)
    for t in (0.0, 0.41, 1.9, 3.99, 4.0, 7.3):
        for pose, motion in zip(sample_all(crowd, t), alone, strict=True):
            assert_same(pose, motion.sample(t))
    batched = [p for p in crowd[0]._plan._batches.values() if p is not None]  # type: ignore[union-attr]
    assert [p.batch_size for p in batched] == [40]
