from __future__ import annotations

import itertools
import math
import sys

import numpy as np
import pytest

from tests.motion.helpers import assert_pose_close, euler, max_step
from woz_app.motion import (
    FSM,
    Add,
    Choice,
    Keyframes,
    Loop,
    MotionError,
    RandomChoice,
    Sequence,
    State,
    Transition,
    Zero,
    quat,
    uniform,
)
from woz_app.motion.transition import Fade

FPS = 90.0


def idle() -> Keyframes:
    return Keyframes.from_keys(
        rotations={"head": [(0, euler(-5)), (1, euler(5)), (2, euler(-5))]},
        weights={"happy": [(0, 0.1), (2, 0.1)]},
        name="idle",
    )


def gesture(name: str = "wave", deg: float = 40.0) -> Keyframes:
    return Keyframes.from_keys(
        rotations={"head": [(0, euler(0)), (0.5, euler(deg)), (1, euler(0))]},
        weights={"aa": [(0, 0), (0.5, 1), (1, 0)]},
        name=name,
    )


def run(m, t0: float, t1: float, events: dict[int, str] | None = None):  # type: ignore[no-untyped-def]
    """Sample at FPS from t0 to t1, sending events at frame indices; return the poses."""
    out = []
    for i in range(round(t0 * FPS), round(t1 * FPS)):
        t = i / FPS
        if events and i in events:
            m.send(events[i], t)
        out.append(m(t))
    return out


def test_choice_plays_default_then_one_shot_then_back() -> None:
    c = Choice([idle(), gesture()], blend=0.2)
    assert c.current == "idle" and math.isinf(c.duration) and not c.random_access
    run(c, 0, 1.0)
    c.send("wave", 1.0)
    assert c.current == "wave"
    poses = run(c, 1.0, 3.0)
    # the one-shot peaks 0.5 s after the event, faded in by then
    peak = poses[int(0.5 * FPS)]
    assert quat.to_euler(peak.rotation("head"))[0] == pytest.approx(40, abs=0.5)
    assert c.current == "idle"  # back to default after 1 s - 0.2 s lead


# Timeline (blend 0.2):  0 ─ idle ─ 1.0 event ─ wave (fade 0.2) ─ 1.8 fade back ─ 2.0 idle
@pytest.mark.parametrize(
    ("t", "current"), [(0.5, "idle"), (1.01, "wave"), (1.79, "wave"), (1.81, "idle")]
)
def test_choice_timeline(t: float, current: str) -> None:
    c = Choice([idle(), gesture()], blend=0.2)
    run(c, 0, min(t, 1.0))
    if t >= 1.0:
        c.send("wave", 1.0)
        run(c, 1.0, t)
    c(t)
    assert c.current == current


def test_choice_switches_are_continuous_even_mid_fade() -> None:
    c = Choice([idle(), gesture("a", 40), gesture("b", -40)], blend=0.4)
    events = {90: "a", 110: "b", 125: "a", 300: "idle", 310: "b"}
    poses = run(c, 0, 6, events)
    worst_rot = max(
        float(quat.angle(p.rotations, q.rotations).max()) for p, q in itertools.pairwise(poses)
    )
    worst_w = max(float(np.abs(p.weights - q.weights).max()) for p, q in itertools.pairwise(poses))
    # at 90 fps a 40° gesture over 0.5 s moves ~0.9° per frame; pops would be tens of degrees
    assert np.degrees(worst_rot) < 3.0
    assert worst_w < 0.1


def test_choice_ignores_unknown_events_and_hard_switch_without_blend() -> None:
    c = Choice([idle(), gesture()], blend=0.0)
    run(c, 0, 0.5)
    c.send("nothing", 0.5)
    assert c.current == "idle"
    c.send("wave", 0.5)
    assert_pose_close(c(0.5), gesture()(0.0))


def test_choice_default_loops_and_named_mapping() -> None:
    c = Choice({"rest": Zero(0.5), "wave": gesture()}, default="rest", blend=0.1)
    run(c, 0, 5)
    assert c.current == "rest"
    with pytest.raises(MotionError, match="default"):
        Choice([idle()], default="nope")
    with pytest.raises(MotionError, match="name"):
        Choice([Zero(1)])
    with pytest.raises(MotionError, match="duplicate"):
        Choice([idle(), idle()])


def test_events_reach_nested_choices_through_time_transforms() -> None:
    inner = Choice([idle(), gesture()], blend=0.1)
    top = Add(Loop(Zero(1.0)), Sequence([Zero(0.5), inner]))
    run(top, 0, 1.0)
    top.send("wave", 1.0)
    assert inner.current == "wave"
    shared = Choice([idle(), gesture()], blend=0.0, name="shared")
    both = Add(shared, shared)  # a shared instance receives an event once
    both.send("wave", 0.0)
    assert shared.current == "wave"


def posture_fsm(blend: float = 0.3) -> FSM:
    sit = Keyframes.from_keys(rotations={"spine": [(0, euler(10)), (1.5, euler(12))]}, name="sit")
    lean = Keyframes.from_keys(rotations={"spine": [(0, euler(-15))]}, name="lean")
    away = Keyframes.from_keys(rotations={"spine": [(0, euler(0, 30))]}, name="away")
    return FSM(
        [State("sit", sit), State("lean", lean), State("away", away)],
        [
            Transition("sit", "lean", "closer"),
            Transition("lean", "sit", "back"),
            Transition("*", "away", "turn"),
        ],
        initial="sit",
        blend=blend,
    )


@pytest.mark.parametrize(
    ("events", "final"),
    [
        ([], "sit"),
        (["closer"], "lean"),
        (["closer", "back"], "sit"),
        (["back"], "sit"),  # no transition from sit on 'back': ignored
        (["closer", "closer"], "lean"),
        (["turn"], "away"),  # '*' source
        (["closer", "turn", "back"], "away"),
    ],
)
def test_fsm_transitions(events: list[str], final: str) -> None:
    f = posture_fsm()
    evs = {45 + 45 * i: e for i, e in enumerate(events)}
    run(f, 0, 1 + 0.5 * len(events), evs)
    assert f.state == final


def test_fsm_is_continuous_and_states_loop() -> None:
    f = posture_fsm(0.4)
    poses = run(f, 0, 8, {90: "closer", 200: "back", 230: "turn"})
    worst = max(
        float(quat.angle(p.rotations, q.rotations).max()) for p, q in itertools.pairwise(poses)
    )
    assert np.degrees(worst) < 2.0
    assert f.state == "away"
    with pytest.raises(MotionError, match="unknown state"):
        FSM([State("a", Zero(1))], [Transition("a", "b", "go")])
    with pytest.raises(MotionError, match="initial"):
        FSM({"a": Zero(1)}, initial="b")


def test_random_choice_frequencies_and_forcing() -> None:
    a, b = Zero(1.0, name="a"), Zero(2.0, name="b")
    rc = RandomChoice([a, b], p=[3, 1])
    rc.seed(0)
    picks = []
    for _ in range(2000):
        rc.restart()
        picks.append(rc.active_index)
    assert abs(np.mean(picks) - 0.25) < 0.04
    rc.send("b", 0.0)
    rc.restart()
    assert rc.active_index == 1 and rc.duration == 2.0
    with pytest.raises(MotionError, match="p"):
        RandomChoice([a, b], p=[1])
    with pytest.raises(MotionError, match="p"):
        RandomChoice([a, b], p=[0, 0])


def test_random_choice_in_loop_with_blend_is_continuous() -> None:
    g1 = gesture("g1", 30)
    g2 = Keyframes.from_keys(rotations={"head": [(0, euler(-20)), (1, euler(-10))]}, name="g2")
    loop = Loop(RandomChoice([g1, g2], blend=0.2))
    loop.seed(3)
    rot, _, _ = max_step(loop, np.arange(0, 10, 1 / FPS))
    assert np.degrees(rot) < 3.0


def behaviour(seed: int):  # type: ignore[no-untyped-def]
    blink = Keyframes.from_keys(
        weights={"blink": [(0, 0), (0.08, 1), (0.2, 0)]}, interpolation="linear", name="blink"
    )
    blinks = Loop(Sequence([blink, Zero(uniform(0.5, 3))]))
    moods = Loop(
        RandomChoice([gesture("x", 10), gesture("y", -10), Zero(1.0, name="z")], blend=0.2)
    )
    top = Add(Choice([idle(), gesture()], blend=0.3), blinks, moods)
    top.seed(seed)
    return top


def test_seeded_determinism() -> None:
    events = {100: "wave", 400: "wave", 450: "nothing"}
    a = [p.as_dict() for p in run(behaviour(42), 0, 10, events)]
    b = [p.as_dict() for p in run(behaviour(42), 0, 10, events)]
    c = [p.as_dict() for p in run(behaviour(43), 0, 10, events)]
    assert a == b
    assert a != c


def test_soak_transition_state_stays_bounded() -> None:
    """An 8-hour session compressed: thousands of switches, constant nodes and memory."""
    top = behaviour(1)
    choice = next(n for n in top.walk() if isinstance(n, Choice))
    nodes = top.count_nodes()
    fades = [n._fade for n in top.walk() if hasattr(n, "_fade")]
    t = 0.0
    dt = 1 / 30  # coarse frames keep the test fast; switching logic is the same
    for i in range(30_000):  # ~16 simulated minutes, a gesture every 2 s, blinks every ~2 s
        if i % 60 == 0:
            top.send("wave", t)
        top(t)
        t += dt
    assert top.count_nodes() == nodes
    assert [n._fade for n in top.walk() if hasattr(n, "_fade")] == fades
    assert all(isinstance(f, Fade) for f in fades)
    # the fade holds one captured pose, never a chain of earlier ones
    src = choice._fade._source
    assert src is None or sys.getrefcount(src) < 10
    assert len(choice.__dict__) < 20


def test_soak_memory_does_not_grow() -> None:
    import tracemalloc

    top = behaviour(2)
    t, dt = 0.0, 1 / 30

    def advance(frames: int) -> None:
        nonlocal t
        for i in range(frames):
            if i % 45 == 0:
                top.send("wave", t)
            top(t)
            t += dt

    advance(2000)
    tracemalloc.start()
    try:
        advance(1000)
        base, _ = tracemalloc.get_traced_memory()
        advance(10_000)
        grown, _ = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert grown - base < 100_000  # bytes: nothing accumulates per switch


def test_accumulate_root_starts_clips_where_the_last_one_ended() -> None:
    step = Keyframes.from_keys(
        root_position=[(0, [0, 0, 0]), (1, [0, 0, 1])],  # one metre forward per cycle
        root_rotation=[(0, euler(0, 0)), (1, euler(0, 0))],
        interpolation="linear",
        name="step",
    )
    walk = Loop(step, accumulate_root=True)
    poses = run(walk, 0, 3.5)
    assert poses[-1].root_position[2] == pytest.approx(3.5, abs=0.02)
    rot, _, pos = max_step(walk, [])  # nothing sampled: no error
    assert rot == pos == 0.0
    c = Choice([Zero(0, name="stand"), step], blend=0.0, accumulate_root=True)
    run(c, 0, 0.5)
    c.send("step", 0.5)
    run(c, 0.5, 1.4)
    c.send("step", 1.4)  # interrupts the first step at 0.9 m and starts from there
    run(c, 1.4, 2.4)
    assert c(2.4).root_position[2] == pytest.approx(1.9, abs=0.02)
    assert c.current == "stand"
    assert c(3.0).root_position[2] == pytest.approx(1.9, abs=0.02)  # stands where it stopped


def test_switch_keeps_the_outgoing_velocity() -> None:
    """The captured source carries the outgoing velocity: no kink at the switch."""
    turn = Keyframes.from_keys(
        rotations={"head": [(0, euler(0, 0)), (4, euler(0, 90))]},
        interpolation="linear",
        name="turn",
    )  # 22.5°/s, 0.25° per frame
    hold = Keyframes.from_keys(rotations={"head": [(0, euler(0, 20))]}, name="hold")
    c = Choice([turn, hold], blend=0.5)
    poses = run(c, 0, 1.0)
    c.send("hold", 1.0)
    poses += run(c, 1.0, 1.1)
    steps = [
        float(np.degrees(quat.angle(p.rotation("head"), q.rotation("head"))))
        for p, q in itertools.pairwise(poses)
    ]
    before, after = steps[85], steps[91]
    assert after == pytest.approx(before, rel=0.2)
