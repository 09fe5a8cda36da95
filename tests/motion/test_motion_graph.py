"""MotionGraph: transitions between similar clips, random and event-driven walks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from woz_app.motion import Keyframes, MotionError, MotionGraph, quat
from woz_app.motion.motion_graph import find_transitions


def sway(name: str, phase: float, amp: float, seconds: float = 4.0) -> Keyframes:
    ts = np.linspace(0.0, seconds, int(seconds * 10) + 1)
    return Keyframes.from_keys(
        rotations={
            "head": [(t, quat.from_euler([amp * math.sin(math.pi * t + phase), 0, 0])) for t in ts],
            "spine": [
                (t, quat.from_euler([0, amp * math.cos(math.pi * t + phase), 0])) for t in ts
            ],
        },
        name=name,
    )


def test_finds_transitions_between_similar_clips() -> None:
    a, b = sway("a", 0.0, 10.0), sway("b", 0.3, 11.0)
    found = find_transitions([a, b], threshold=5.0)
    between = [tr for tr in found if tr.source != tr.target]
    assert between, "similar clips must connect"
    for tr in found:
        assert tr.distance <= 5.0
        if tr.source == tr.target:
            assert abs(tr.source_time - tr.target_time) >= 0.5
    # the phase shift of 0.3 rad at pi rad/s: b at d matches a at d + 0.3/pi (mod 2 s)
    for tr in between:
        if tr.source == 0:
            shift = (tr.source_time - tr.target_time) % 2.0
            assert min(abs(shift - 0.3 / math.pi), abs(shift - 0.3 / math.pi - 2.0)) < 0.11


def test_dissimilar_clips_do_not_connect() -> None:
    a, b = sway("a", 0.0, 10.0), sway("b", 0.0, 60.0)
    assert not [tr for tr in find_transitions([a, b], threshold=5.0) if tr.source != tr.target]


def walk(graph: MotionGraph, seconds: float, events: dict[int, str] | None = None) -> list[int]:
    clips, prev, biggest = [], None, 0.0
    for i in range(int(seconds * 90)):
        t = i / 90
        if events and i in events:
            graph.send(events[i], t)
        pose = graph.sample(t)
        clips.append(graph.current_clip)
        head = pose.rotation("head")
        if prev is not None:
            biggest = max(biggest, float(quat.angle(prev, head)))
        prev = head
    assert math.degrees(biggest) < 2.0, "no pops between 90 Hz frames"
    return clips


def test_random_walk_is_deterministic_and_visits_both_clips() -> None:
    def make(seed: int) -> MotionGraph:
        g = MotionGraph([sway("a", 0.0, 10.0), sway("b", 0.3, 11.0)], threshold=5.0)
        g.seed(seed)
        return g

    first, second, other = walk(make(1), 30.0), walk(make(1), 30.0), walk(make(2), 30.0)
    assert first == second
    assert first != other
    assert set(first) == {0, 1}
    assert math.isinf(make(1).duration)


def test_event_mode_routes_to_the_named_clip_and_stays() -> None:
    g = MotionGraph([sway("a", 0.0, 10.0), sway("b", 0.3, 11.0)], threshold=5.0, mode="event")
    g.seed(0)
    clips = walk(g, 20.0, {90: "b"})
    assert set(clips[:90]) == {0}
    switch = clips.index(1)
    assert switch >= 90
    assert set(clips[switch:]) == {1}


def test_restart_when_sampled_backwards() -> None:
    g = MotionGraph([sway("a", 0.0, 10.0), sway("b", 0.3, 11.0)], threshold=5.0)
    g.seed(4)
    first = [g.sample(i / 30).rotation("head").copy() for i in range(300)]
    g.seed(4)
    again = [g.sample(i / 30).rotation("head").copy() for i in range(300)]
    assert np.allclose(first, again)


def test_errors() -> None:
    with pytest.raises(MotionError):
        MotionGraph([])
    with pytest.raises(MotionError):
        MotionGraph([sway("a", 0, 10)], mode="teleport")
    with pytest.raises(MotionError):
        MotionGraph([sway("a", 0, 10, seconds=0.1)], blend=0.3)


def walker(seconds: float = 4.0) -> Keyframes:
    ts = np.linspace(0.0, seconds, int(seconds * 10) + 1)
    return Keyframes.from_keys(
        rotations={
            "leftUpperLeg": [(t, quat.from_euler([20 * math.sin(math.pi * t), 0, 0])) for t in ts],
            "rightUpperLeg": [
                (t, quat.from_euler([-20 * math.sin(math.pi * t), 0, 0])) for t in ts
            ],
        },
        root_position=[(t, [0.0, 0.0, 0.5 * t]) for t in ts],
        interpolation="linear",
        name="walk",
    )


@pytest.mark.parametrize("accumulate", [True, False])
def test_root_accumulates_across_transitions(accumulate: bool) -> None:
    g = MotionGraph([walker()], threshold=2.0, blend=0.2, accumulate_root=accumulate)
    assert g.transitions, "a periodic walk has transitions into itself"
    g.seed(0)
    z = [float(g.sample(i / 90).root_position[2]) for i in range(20 * 90)]
    steps = np.diff(z)
    if accumulate:
        assert z[-1] > 5.0  # 20 s at 0.5 m/s, never sent back
        assert np.all(steps > -1e-9) and np.max(steps) < 0.5 / 90 * 3
    else:
        assert max(z) <= 2.0 + 1e-9


def test_real_walk_capture_loops_through_its_gait(testdata) -> None:  # type: ignore[no-untyped-def]
    from woz_app.character.clip_files import clip_loaders
    from woz_app.motion import ClipLoaders

    clip = ClipLoaders(clip_loaders()).load(testdata / "bvh" / "cmu_12_01_walk.bvh")
    graph = MotionGraph([Keyframes(clip)], threshold=10.0, blend=0.3)
    jumps = [tr.target_time - tr.source_time for tr in graph.transitions]
    assert jumps, "a walk capture has transitions into itself"
    # the jumps are whole gait cycles (about 1.2-1.3 s for this capture), not arbitrary
    cycles = np.abs(np.array(jumps)) / 1.27
    assert np.all(np.abs(cycles - np.round(cycles)) < 0.25)
    graph.seed(0)
    start = graph.sample(0.0).root_position.copy()
    end = graph.sample(0.0).root_position
    for i in range(1, 20 * 30):
        end = graph.sample(i / 30).root_position
    assert float(np.linalg.norm((end - start)[[0, 2]])) > 10.0  # keeps walking, 20 s


def test_xml_motion_graph_routes_on_events() -> None:
    from woz_app.motion import parse_behaviour

    def keys(phase: float, amp: float) -> str:
        out = []
        for t in np.linspace(0.0, 4.0, 41):
            x, y = amp * math.sin(math.pi * t + phase), amp * math.cos(math.pi * t + phase)
            out.append(f'<Key t="{t:.2f}" joint="head" euler="{x:.4f} 0 0"/>')
            out.append(f'<Key t="{t:.2f}" joint="spine" euler="0 {y:.4f} 0"/>')
        return "".join(out)

    text = f"""<Behaviour version="1">
  <MotionGraph name="main" threshold="5" mode="event" blend="0.3">
    <Keyframes name="calm">{keys(0.0, 10.0)}</Keyframes>
    <Keyframes name="lively">{keys(0.3, 11.0)}</Keyframes>
  </MotionGraph>
</Behaviour>"""
    b = parse_behaviour(text)
    graph = b.main
    assert isinstance(graph, MotionGraph) and graph.transitions
    clips = walk(graph, 12.0, {180: "lively"})
    assert set(clips[:180]) == {0} and clips[-1] == 1
    again = b["main"]  # a fresh copy shares the analysis, not the walk
    assert isinstance(again, MotionGraph) and again.transitions is graph.transitions
    assert again.current_clip == 0


def test_joint_weights() -> None:
    # the clips differ only in the spine: ignoring the spine makes them identical
    a, b = sway("a", 0.0, 10.0), sway("b", 0.0, 10.0)
    b2 = Keyframes.from_keys(
        rotations={
            "head": [(t, a.sample(t).rotation("head")) for t in np.linspace(0, 4, 41)],
            "spine": [(t, quat.from_euler([0, 40, 0])) for t in np.linspace(0, 4, 41)],
        },
        name="b2",
    )
    del b
    plain = [tr for tr in find_transitions([a, b2], threshold=5.0) if tr.source != tr.target]
    weighted = find_transitions([a, b2], threshold=5.0, joint_weights={"spine": 0.0})
    assert not plain
    assert [tr for tr in weighted if tr.source != tr.target]
    with pytest.raises(MotionError):
        find_transitions([a], joint_weights={"head": -1.0})
