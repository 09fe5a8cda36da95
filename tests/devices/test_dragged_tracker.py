"""The desk's simulated participant: dragged, repeated while idle, or on a scripted path."""

from __future__ import annotations

import math
import threading

import pytest

from tests.devices.tracker_fakes import FakeClock, wait_for
from woz_app.devices import DraggedTracker, ScriptedPath

KEYS = [[1.0, 0.0, 1.6, 2.0], [3.0, 1.0, 1.6, 1.0]]

# path time -> position (held before the first key and after the last)
PATH_POSITIONS = [
    (-5.0, (0.0, 1.6, 2.0)),
    (1.0, (0.0, 1.6, 2.0)),
    (1.0 + 1e-7, (0.5e-7, 1.6, 2.0 - 0.5e-7)),
    (2.0, (0.5, 1.6, 1.5)),
    (3.0, (1.0, 1.6, 1.0)),
    (99.0, (1.0, 1.6, 1.0)),
]


@pytest.mark.parametrize("t, position", PATH_POSITIONS)
def test_a_scripted_path_interpolates_and_holds(t, position) -> None:
    assert ScriptedPath.from_keys(KEYS).position_at(t) == pytest.approx(position)


def test_a_single_key_is_a_standing_participant() -> None:
    path = ScriptedPath.from_keys([[0.0, 0.0, 1.6, 1.2]])
    assert path.position_at(-1.0) == path.position_at(10.0) == (0.0, 1.6, 1.2)


@pytest.mark.parametrize(
    "keys, message",
    [
        ([], "at least one"),
        ([[0.0, 1.0, 2.0]], "four finite numbers"),
        ([[0.0, 1.0, 2.0, math.nan]], "four finite numbers"),
        ([[0.0, 1.0, 2.0, "3"]], "four finite numbers"),
        ([[1.0, 0, 0, 0], [1.0, 1, 1, 1]], "times must increase"),
        ([[0.0, 1e9, 0, 0]], "max_coordinate"),
    ],
)
def test_bad_paths_are_refused(keys, message) -> None:
    with pytest.raises(ValueError, match=message):
        ScriptedPath.from_keys(keys)


def test_a_drag_is_stamped_now_and_a_bad_one_keeps_the_last_position() -> None:
    clock = FakeClock(5.0)
    source = DraggedTracker(clock)
    source.set_position(0.5, 1.6, 1.0)
    clock.t = 5.1
    source.set_position(math.nan, 1.6, 1.0)
    assert source.position == (0.5, 1.6, 1.0)
    samples = source.drain()
    assert [(s.t, s.position) for s in samples] == [(5.0, (0.5, 1.6, 1.0))]
    assert source.health().dropped == {"nan": 1}


def test_the_thread_repeats_the_last_position_so_it_never_goes_stale() -> None:
    clock = FakeClock(0.0)
    source = DraggedTracker(clock, rate_hz=200.0)
    source.start()
    try:
        assert source.health().stale  # nothing yet: no participant
        source.set_position(0.0, 1.6, 1.2)
        for _ in range(5):  # the wizard's hand rests; the desk clock runs on
            clock.advance(0.4)
            before = source.health().accepted
            assert wait_for(lambda b=before: source.health().accepted > b)
            assert not source.health().stale
        samples = source.drain()
    finally:
        source.stop()
    assert {s.position for s in samples} == {(0.0, 1.6, 1.2)}
    assert [s.t for s in samples] == sorted({s.t for s in samples})


def test_an_initial_position_is_present_from_the_start() -> None:
    clock = FakeClock(0.0)
    source = DraggedTracker(clock, initial_position=(0.0, 1.6, 1.5), rate_hz=100.0)
    source.start()
    try:
        assert wait_for(lambda: source.health().accepted >= 1)
    finally:
        source.stop()
    assert source.drain()[0].position == (0.0, 1.6, 1.5)


def test_a_path_plays_against_the_desk_clock_and_a_drag_stops_it() -> None:
    clock = FakeClock(10.0)
    source = DraggedTracker(clock, rate_hz=200.0)
    source.start()
    try:
        source.play_path(KEYS)  # path time 0 = desk time 10
        assert source.path is not None
        clock.t = 12.0  # path time 2.0
        assert wait_for(
            lambda: any(s.position == pytest.approx((0.5, 1.6, 1.5)) for s in source.drain())
        )
        source.set_position(-1.0, 1.6, 3.0)
        assert source.path is None
        clock.t = 13.0
        source.drain()
        before = source.health().accepted
        assert wait_for(lambda: source.health().accepted > before)
        assert {s.position for s in source.drain()} == {(-1.0, 1.6, 3.0)}
    finally:
        source.stop()


def test_drags_from_another_thread_are_never_overtaken_by_the_repeat() -> None:
    clock_lock = threading.Lock()
    ticks = [0.0]

    def clock() -> float:  # a clock that moves on every read, as a real one does
        with clock_lock:
            ticks[0] += 1e-4
            return ticks[0]

    source = DraggedTracker(clock, rate_hz=1000.0)
    source.start()
    try:
        for i in range(300):
            source.set_position(i * 0.001, 1.6, 1.2)
    finally:
        source.stop()
    samples = source.drain()
    xs = [s.position[0] for s in samples]
    assert xs == sorted(xs)  # a repeat never brought back an older position
    assert xs[-1] == pytest.approx(0.299)
    assert source.health().dropped == {}


def test_a_bad_rate_is_refused() -> None:
    with pytest.raises(ValueError, match="rate_hz"):
        DraggedTracker(FakeClock(), rate_hz=0.0)
