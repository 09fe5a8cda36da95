"""Immutable composition and explicit seeding (DESIGN §3.2).

Building a tree never changes another tree: combinators do not mutate their children, and a
subtree used in two places behaves as two independent copies; every random draw comes from a
seeded generator (a node never seeded draws from fresh entropy, never a shared default).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.motion.helpers import assert_pose_close, clips, euler, nod, sway
from woz_app.behaviour.automatic import DecisionLog
from woz_app.behaviour.blink import Blink
from woz_app.motion import (
    FSM,
    Add,
    Blend,
    Choice,
    Input,
    Keyframes,
    Loop,
    Mask,
    Motion,
    MultiBlend,
    Override,
    RandomChoice,
    Scale,
    Sequence,
    Subtract,
    TimeOffset,
    TimeScale,
    Transition,
    Zero,
    parse_behaviour,
    uniform,
)
from woz_app.motion.tree_copy import copy_tree

TIMES = (0.0, 0.3, 0.75, 1.2, 2.5)


def extra() -> Keyframes:
    """A clip on a layout the others lack (a new morph and joint): parents must re-index."""
    return Keyframes.from_keys(
        rotations={"customJoint": [(0.0, euler(0)), (1.0, euler(30))]},
        weights={"customMorph": [(0.0, 0.3), (1.0, 0.6)]},
    )


# every constructor that takes children, over a child `c` (tables: name → build)
BUILDERS: dict[str, Callable[[Motion], Motion]] = {
    "Add": lambda c: Add(c, extra()),
    "Subtract": lambda c: Subtract(c, extra()),
    "Blend": lambda c: Blend(c, extra(), 0.3),
    "MultiBlend": lambda c: MultiBlend([extra(), c], [1.0, 2.0]),
    "Override": lambda c: Override(extra(), c),
    "Sequence": lambda c: Sequence([c, extra()], blend=0.2),
    "Loop": lambda c: Loop(c, count=3, smooth=0.1),
    "Loop accumulate": lambda c: Loop(c, accumulate_root=True),
    "Choice": lambda c: Choice({"idle": c, "x": extra()}),
    "FSM": lambda c: FSM({"a": c, "b": extra()}, [Transition("a", "b", "go")]),
    "RandomChoice": lambda c: RandomChoice([c, extra()]),
    "Mask": lambda c: Mask(c, morphs=["maskedOnly"], joints=["head"]),
    "Mask exclude": lambda c: Mask(c, joints=["head"], exclude=True),
    "TimeScale": lambda c: TimeScale(c, 2.0),
    "TimeOffset": lambda c: TimeOffset(c, 0.5),
    "Scale": lambda c: Scale(c, 0.5),
}


def child() -> Motion:
    """A random-access child with children of its own."""
    return Add(nod(), sway())


def assert_identical(actual: object, expected: object) -> None:
    """Assert two poses are bit for bit the same."""
    __tracebackhide__ = True
    for name in ("rotations", "joint_mask", "weights", "morph_mask", "root_position"):
        a, e = getattr(actual, name), getattr(expected, name)
        assert np.array_equal(a, e), f"{name}: {a} != {e}"


def every_motion(m: Motion) -> Iterator[Motion]:
    """Yield every occurrence of a motion in the tree (a shared one more than once)."""
    yield m
    for c in m.children:
        yield from every_motion(c)


def samples(m: Motion) -> list[object]:
    return [m.sample(t) for t in TIMES]


def assert_same_samples(m: Motion, expected: list[object]) -> None:
    __tracebackhide__ = True
    for t, e in zip(TIMES, expected, strict=True):
        assert_pose_close(m.sample(t), e)  # type: ignore[arg-type]


@pytest.mark.parametrize("kind", list(BUILDERS))
def test_building_leaves_the_child_and_its_other_tree_unchanged(kind: str) -> None:
    c = child()
    other = TimeScale(c, 1.0)  # a second tree holding the same child (it owns it)
    layout, kids, before = c.layout, tuple(c.children), samples(c)
    other_layout, other_before = other.layout, samples(other)
    built = BUILDERS[kind](c)
    built.sample(0.5)
    built.send("go", 0.6)
    built.sample(1.5)
    assert c.layout is layout
    assert tuple(c.children) == kids and all(a is b for a, b in zip(c.children, kids, strict=True))
    assert all(k.layout is layout for k in c.children)
    assert_same_samples(c, before)
    assert other.layout is other_layout and other.child is c
    assert_same_samples(other, other_before)
    # the built tree holds a private copy of c, on its own layout
    assert all(k is not c for k in built.walk())
    assert all(k.layout is built.layout for k in built.walk() if isinstance(k, Motion))


@pytest.mark.parametrize("kind", list(BUILDERS))
def test_an_unowned_child_on_the_layout_is_stored_as_it_is(kind: str) -> None:
    c = Add(nod(), sway(), extra(), Zero())
    c = Mask(c, joints=["head"], morphs=["maskedOnly"])  # c's layout holds every name used
    built = BUILDERS[kind](c)
    if built.layout is c.layout:
        assert any(k is c for k in built.walk())
    else:  # the builder added names: c itself stays as it was
        assert c.layout is not built.layout and all(k is not c for k in built.walk())


@settings(max_examples=40, deadline=None)
@given(clips(), clips(), st.lists(st.sampled_from(list(BUILDERS)), min_size=1, max_size=3))
def test_any_composition_leaves_the_children_unchanged(
    a: Keyframes, b: Keyframes, kinds: list[str]
) -> None:
    first = Add(a, b)
    layout, before = first.layout, samples(first)
    a_layout, a_before = a.layout, samples(a)
    tree: Motion = first
    for kind in kinds:
        tree = BUILDERS[kind](tree)
        tree = Add(tree, first, a)  # the same children again, in one tree
    assert first.layout is layout and a.layout is a_layout
    assert_same_samples(first, before)
    assert_same_samples(a, a_before)
    ids = [id(n) for n in every_motion(tree)]  # every occurrence: no motion is reached twice
    assert len(ids) == len(set(ids)) == tree.count_nodes()
    # the composition of copies samples as building it from fresh children would
    fresh = Add(Add(copy_tree(a), copy_tree(b)), copy_tree(a))
    assert_pose_close(tree.children[1].sample(0.4), first.sample(0.4))
    assert_pose_close(fresh.children[1].sample(0.4), a.sample(0.4), channels=False)


# ---------------------------------------------------------------------- used twice


def one_shot_choice() -> Choice:
    return Choice({"idle": Zero(), "wave": nod("wave")}, blend=0.0)


def test_add_of_one_motion_twice_holds_two_copies() -> None:
    a = nod()
    both = Add(a, a)
    first, second = both.children
    assert first is a and second is not a
    assert_pose_close(both(0.5), Add(nod(), nod())(0.5))


def test_a_choice_used_twice_switches_each_copy_on_its_own() -> None:
    ch = one_shot_choice()
    tree = Add(ch, TimeOffset(ch, 1.0))
    direct, offset = tree.children
    assert isinstance(offset, TimeOffset)
    copy = offset.child
    assert isinstance(direct, Choice) and isinstance(copy, Choice) and copy is not direct
    tree.sample(0.0)
    tree.sample(1.9)
    tree.send("wave", 2.0)  # the direct copy at local 2.0, the offset one at local 1.0
    tree.sample(2.5)
    assert (direct.current, copy.current) == ("wave", "wave")
    tree.sample(3.2)  # the offset copy's one-shot (from local 1.0) ended at local 2.0
    assert (direct.current, copy.current) == ("idle", "idle")
    # each copy sampled as a lone choice sent the event at its own time
    ref_a, ref_b = one_shot_choice(), one_shot_choice()
    for r, at in ((ref_a, 2.0), (ref_b, 1.0)):
        r.sample(0.0)
        r.send("wave", at)
    assert_pose_close(direct.sample(3.3), ref_a.sample(3.3))
    assert_pose_close(copy.sample(2.3), ref_b.sample(2.3))


def test_a_choice_in_a_use_twice_switches_each_copy_on_its_own() -> None:
    text = """<Behaviour version="1" seed="3">
      <Choice name="ch" blend="0">
        <Zero name="idle"/>
        <Keyframes name="wave"><Key t="0" joint="head" euler="0 0 0"/>
          <Key t="1" joint="head" euler="20 0 0"/></Keyframes>
      </Choice>
      <Add name="main"><Use name="ch"/><TimeOffset offset="1"><Use name="ch"/></TimeOffset></Add>
    </Behaviour>"""
    main = parse_behaviour(text).main
    direct, offset = main.children
    assert isinstance(direct, Choice) and isinstance(offset, TimeOffset)
    copy = offset.child
    assert isinstance(copy, Choice) and copy is not direct
    main.sample(0.0)
    main.send("wave", 0.5)  # the offset copy gets it at local -0.5 < 0: clamped to its start
    main.sample(1.2)
    main.send("wave", 1.6)
    main.sample(1.9)
    assert (direct.current, copy.current) == ("wave", "wave")
    assert direct.child_time(direct.children[1], 1.9) == pytest.approx(0.3)
    assert copy.child_time(copy.children[1], 0.9) == pytest.approx(0.3)


def accumulating_loop() -> Loop:
    return Loop(nod(), accumulate_root=True)  # live: each cycle starts where the last ended


def test_a_stateful_loop_used_twice_advances_each_copy_on_its_own() -> None:
    lp = accumulating_loop()
    tree = Add(lp, TimeOffset(lp, 0.5))
    direct, offset = tree.children
    assert isinstance(direct, Loop) and isinstance(offset, TimeOffset)
    copy = offset.child
    assert isinstance(copy, Loop) and copy is not direct
    ref_a, ref_b = accumulating_loop(), TimeOffset(accumulating_loop(), 0.5)
    for t in np.arange(0.0, 3.3, 1 / 30):
        tree.sample(float(t))
        assert_pose_close(direct.sample(float(t)), ref_a.sample(float(t)))
        assert_pose_close(offset.sample(float(t)), ref_b.sample(float(t)))
    assert (direct.cycle, copy.cycle) == (3, 2)
    assert 0.6 < direct(3.25).root_position[2] < 0.8  # three cycles of 0.2 m accumulated


# ---------------------------------------------------------------------- what a copy shares


def test_a_copy_shares_immutable_data_and_copies_live_state() -> None:
    k = nod()
    lp = Loop(k, accumulate_root=True)
    lp.sample(1.5)
    dup = copy_tree(lp)
    inner, dup_inner = lp.children[0], dup.children[0]
    assert dup is not lp and dup_inner is not inner
    assert dup.layout is lp.layout
    kf = next(n for n in lp.walk() if isinstance(n, Keyframes))
    dup_kf = next(n for n in dup.walk() if isinstance(n, Keyframes))
    assert dup_kf is not kf and dup_kf.clip is kf.clip  # the clip data is shared
    assert dup._fade is not lp._fade and dup.cycle == lp.cycle == 1
    assert_pose_close(dup.sample(1.7), lp.sample(1.7))
    dup.sample(2.4)  # the copy moves on; the original does not notice
    assert (dup.cycle, lp.cycle) == (2, 1)


def test_a_copy_never_takes_the_compiled_plan() -> None:
    class Plan:
        def sample_one(self, t: float) -> object:
            return sway()(t)

    m = Add(nod(), sway())
    m._plan = Plan()  # type: ignore[assignment]
    dup = m.copy_tree()
    assert dup._plan is None and m._plan is not None
    assert_pose_close(dup(0.5), Add(nod(), sway())(0.5))


def test_a_copied_input_reads_the_same_live_input() -> None:
    w = Input("w")
    tree = Blend(Zero(), nod(), w)
    both = Add(tree, tree)
    copy = both.children[1]
    assert isinstance(copy, Blend) and copy is not tree and copy.weight is w
    w.feed(0.0, 1.0)
    assert_pose_close(copy(0.5), nod()(0.5), channels=False)
    w.feed(1.0, 0.0)
    assert copy(1.2).weight("blink") == pytest.approx(0.0)


def test_a_copied_behaviour_instance_still_reads_the_behaviour_inputs() -> None:
    text = """<Behaviour version="1" seed="1">
      <Keyframes name="k"><Key t="0" morph="happy" value="1"/></Keyframes>
      <Blend name="main" weight="$w">
        <Zero/><TimeScale factor="2"><Use name="k"/></TimeScale>
      </Blend>
    </Behaviour>"""
    b = parse_behaviour(text)
    main = b.main
    scaled = Scale(main, 0.5)
    both = Add(main, scaled)  # the second use is a private copy of the instance
    copy = both.children[0]
    assert copy is not main and scaled.child is main
    assert both(0.1).weight("happy") == pytest.approx(0.0)
    b.feed("w", 1.0, 1.0)
    assert main(1.5).weight("happy") == pytest.approx(1.0)
    assert copy(1.5).weight("happy") == pytest.approx(1.0)
    assert both(2.0).weight("happy") == pytest.approx(1.5)


def test_a_copied_automatic_behaviour_records_into_the_same_log() -> None:
    log = DecisionLog()
    blink = Blink(decisions=log)
    both = Add(blink, blink)
    copy = both.children[1]
    assert isinstance(copy, Blink) and copy is not blink and copy.decisions is log
    assert copy._values is not blink._values  # live parameters are the copy's own


# ---------------------------------------------------------------------- seeding


def test_two_unseeded_nodes_draw_different_values() -> None:
    a, b = TimeOffset(Zero(), uniform(0, 1)), TimeOffset(Zero(), uniform(0, 1))
    assert a.offset != b.offset
    draws = {TimeOffset(Zero(), uniform(0, 1)).offset for _ in range(8)}
    assert len(draws) == 8


def random_tree() -> Motion:
    return Loop(
        Sequence(
            [
                TimeScale(nod(), uniform(0.5, 2.0)),
                RandomChoice([nod("a", amp=5), sway("b"), Zero(uniform(0.1, 0.5))]),
            ],
            blend=0.1,
        ),
        smooth=0.2,
    )


@pytest.mark.parametrize("seed", [0, 7, 2**40])
def test_the_same_seed_gives_identical_samples_over_five_seconds(seed: int) -> None:
    a, b, c = random_tree(), random_tree(), random_tree()
    a.seed(seed)
    b.seed(seed)
    c.seed(seed + 1)
    differ = False
    for t in np.arange(0.0, 5.0, 1 / 30):
        pa, pb, pc = a(float(t)), b(float(t)), c(float(t))
        assert_identical(pa, pb)
        differ = differ or not np.allclose(pa.rotations, pc.rotations)
    assert differ  # another seed gives another animation


RANDOM_FILE = """<Behaviour version="1">
  <Keyframes name="k"><Key t="0" joint="head" euler="0 0 0"/>
    <Key t="1" joint="head" euler="30 0 0"/></Keyframes>
  <Loop name="main"><Sequence>
    <TimeOffset offset="uniform(0, 1)"><Use name="k"/></TimeOffset>
    <Zero duration="uniform(0.2, 1)"/>
  </Sequence></Loop>
</Behaviour>"""


def five_seconds(m: Motion) -> list[object]:
    return [m(float(t)) for t in np.arange(0.0, 5.0, 1 / 30)]


def test_a_parse_without_a_seed_records_the_seed_it_drew() -> None:
    first, second = parse_behaviour(RANDOM_FILE), parse_behaviour(RANDOM_FILE)
    assert isinstance(first.seed, int) and 0 <= first.seed < 2**63
    assert first.seed != second.seed
    a, b = five_seconds(first.main), five_seconds(second.main)
    assert any(not np.allclose(p.rotations, q.rotations) for p, q in zip(a, b, strict=True))  # type: ignore[attr-defined]
    for replay in (parse_behaviour(RANDOM_FILE, seed=first.seed), parse_behaviour(first.to_xml())):
        assert replay.seed == first.seed
        for p, q in zip(a, five_seconds(replay.main), strict=True):
            assert_identical(p, q)


@pytest.mark.parametrize(
    ("given_seed", "file_seed", "expected"),
    [(5, None, 5), (None, 9, 9), (5, 9, 5), (0, 9, 0)],
)
def test_the_seed_used_is_the_one_given_else_the_files(
    given_seed: int | None, file_seed: int | None, expected: int
) -> None:
    text = RANDOM_FILE.replace('version="1"', f'version="1" seed="{file_seed}"', 1)
    b = parse_behaviour(text if file_seed is not None else RANDOM_FILE, seed=given_seed)
    assert b.seed == expected


def test_a_copy_of_a_seeded_tree_is_reproducible_and_independent() -> None:
    def build() -> Motion:
        t = random_tree()
        t.seed(11)
        return Add(t, TimeOffset(t, 0.25))

    x, y = build(), build()
    for t in np.arange(0.0, 5.0, 0.1):
        assert_identical(x(float(t)), y(float(t)))
    first, second = x.children
    assert isinstance(second, TimeOffset)
    assert first.rng is not second.child.rng  # type: ignore[attr-defined]
    assert math.isinf(x.duration)


def test_a_copy_keeps_aliases_and_shares_only_read_only_arrays() -> None:
    m = Zero()
    frozen = np.zeros(3)
    frozen.setflags(write=False)
    live = np.zeros(3)
    m.extra = {"frozen": frozen, "live": live, "again": live, "pair": (live, [live])}  # type: ignore[attr-defined]
    dup = copy_tree(m)
    got = dup.extra  # type: ignore[attr-defined]
    assert got is not m.extra  # type: ignore[attr-defined]
    assert got["frozen"] is frozen
    assert got["live"] is not live and got["again"] is got["live"]
    assert got["pair"][0] is got["live"] and got["pair"][1][0] is got["live"]
    got["live"][0] = 1.0
    assert live[0] == 0.0


class _Stage:
    """A pose stage writing a channel the motion lacks."""

    name = "extra"

    def channels(self) -> tuple[tuple[str, ...], tuple[str, ...]]:
        return ("stageJoint",), ("stageMorph",)

    def apply(self, pose: object, t: float) -> object:
        return pose

    def reset(self) -> None:
        pass


def test_a_layer_that_stands_for_its_motion_keeps_it_and_copies_an_owned_one() -> None:
    from woz_app.character.pose_stages import StagedMotion

    m = Choice({"idle": Zero(), "wave": nod("wave")}, blend=0.0)
    staged = StagedMotion(m, [_Stage()])
    assert staged.child is m and m.layout is staged.layout  # the caller's handle runs
    m.sample(0.0)
    m.send("wave", 0.1)
    assert staged.sample(0.2).weight("blink") == m.sample(0.2).weight("blink") > 0.0
    again = StagedMotion(m, [_Stage()])  # m is owned by `staged` now: a private copy
    assert again.child is not m
    assert isinstance(again.child, Choice) and again.child.current == "wave"
