"""The sample gate, the bounded queue, health and the thread life cycle of tracker sources."""

from __future__ import annotations

import math
import threading

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from tests.devices.tracker_fakes import FakeClock, ManualSource
from woz_app.control.input_samples import TrackerSample
from woz_app.devices import Calibration, DropReason, SampleGate, TrackerSource
from woz_app.limits import Limits, use_limits

NAN = math.nan
INF = math.inf
P = (0.0, 1.6, 1.2)
Q = (0.0, 0.0, 0.0, 1.0)

# One raw sample after a first good one (t=1.0, P, no orientation, no device time):
# (t, position, orientation, device_t) -> expected drop reason, or None for accepted.
SECOND_SAMPLE = {
    "later, moved": ((2.0, (0.1, 1.6, 1.2), None, None), None),
    "later, same place (a still head)": ((2.0, P, None, None), None),
    "same time, same values": ((1.0, P, None, None), "duplicate"),
    "same time, other values": ((1.0, (0.1, 1.6, 1.2), None, None), "out_of_order"),
    "earlier": ((0.5, (0.1, 1.6, 1.2), None, None), "out_of_order"),
    "nan x": ((2.0, (NAN, 1.6, 1.2), None, None), "nan"),
    "inf z": ((2.0, (0.0, 1.6, -INF), None, None), "nan"),
    "nan time": ((NAN, P, None, None), "nan"),
    "int too large for a float": ((2.0, (10**400, 1.6, 1.2), None, None), "nan"),
    "two values": ((2.0, (0.0, 1.6), None, None), "malformed"),
    "four values": ((2.0, (0.0, 1.6, 1.2, 9.0), None, None), "malformed"),
    "text value": ((2.0, ("0.0", 1.6, 1.2), None, None), "malformed"),
    "a bool": ((2.0, (True, 1.6, 1.2), None, None), "malformed"),
    "None position": ((2.0, None, None, None), "malformed"),
    "a string position": ((2.0, "0 1.6 1.2", None, None), "malformed"),
    "a dict position": ((2.0, {"x": 0, "y": 1, "z": 2}, None, None), "malformed"),
    "numpy bool": ((2.0, (np.bool_(True), 1.6, 1.2), None, None), "malformed"),
    "three-value orientation": ((2.0, P, (0.0, 0.0, 1.0), None), "malformed"),
    "zero orientation": ((2.0, P, (0.0, 0.0, 0.0, 0.0), None), "malformed"),
    "nan orientation": ((2.0, P, (0.0, NAN, 0.0, 1.0), None), "nan"),
    "coordinate beyond max_coordinate": ((2.0, (2e6, 1.6, 1.2), None, None), "out_of_range"),
    "numpy float32 values": ((2.0, np.array([0.5, 1.6, 1.2], dtype=np.float32), None, None), None),
    "numpy ints": ((2.0, (np.int64(1), np.int32(2), np.int16(3)), None, None), None),
    "text device time": ((2.0, P, None, "soon"), "malformed"),
}


@pytest.mark.parametrize("raw, expected", SECOND_SAMPLE.values(), ids=SECOND_SAMPLE.keys())
def test_the_gate_accepts_or_names_the_drop(raw, expected) -> None:
    gate = SampleGate()
    assert isinstance(gate.check(1.0, P), TrackerSample)
    t, position, orientation, device_t = raw
    result = gate.check(t, position, orientation, device_t)
    if expected is None:
        assert isinstance(result, TrackerSample)
        assert gate.accepted == 2 and gate.dropped == {}
    else:
        assert result == DropReason(expected)
        assert gate.accepted == 1 and gate.dropped == {expected: 1}


# Sequences with a device time: (arrival t, position, device_t) -> outcome per sample.
DEVICE_TIME_SEQUENCES = {
    "a resent packet is a duplicate even though it arrived later": (
        [(1.0, P, 10.0), (1.1, P, 10.0)],
        [None, "duplicate"],
    ),
    "a reordered packet is out of order": (
        [(1.0, P, 10.0), (1.1, (0.1, 1.6, 1.2), 10.2), (1.2, (0.2, 1.6, 1.2), 10.1)],
        [None, None, "out_of_order"],
    ),
    "same device time, new values: out of order": (
        [(1.0, P, 10.0), (1.1, (0.1, 1.6, 1.2), 10.0)],
        [None, "out_of_order"],
    ),
    "arrival order does not matter, device order does": (
        [(1.0, P, 10.0), (1.0, (0.1, 1.6, 1.2), 10.5)],
        [None, None],
    ),
}


@pytest.mark.parametrize(
    "offers, outcomes", DEVICE_TIME_SEQUENCES.values(), ids=DEVICE_TIME_SEQUENCES.keys()
)
def test_with_a_device_time_order_and_duplicates_follow_the_device(offers, outcomes) -> None:
    gate = SampleGate()
    got = []
    for t, position, device_t in offers:
        result = gate.check(t, position, device_t=device_t)
        got.append(None if isinstance(result, TrackerSample) else result.value)
    assert got == outcomes


def test_a_stamp_not_after_the_last_is_moved_just_after_it() -> None:
    gate = SampleGate()
    first = gate.check(5.0, P, device_t=1.0)
    second = gate.check(4.9, (0.1, 1.6, 1.2), device_t=1.1)  # a clock offset moved back
    assert isinstance(first, TrackerSample) and isinstance(second, TrackerSample)
    assert first.t == 5.0
    assert 5.0 < second.t < 5.0 + 1e-9


def test_orientation_is_normalised_and_calibration_applied_after_the_checks() -> None:
    calibration = Calibration(scale=0.001, axes=("x", "z", "-y"))
    gate = SampleGate(calibration)
    sample = gate.check(1.0, (100.0, 2000.0, 1600.0), (0.0, 0.0, 0.0, 2.0))
    assert isinstance(sample, TrackerSample)
    assert sample.position == pytest.approx((0.1, 1.6, -2.0))
    assert sample.orientation == pytest.approx((0.0, 0.0, 0.0, 1.0))
    # duplicates are judged on what the device sent
    assert gate.check(1.0, (100.0, 2000.0, 1600.0), (0.0, 0.0, 0.0, 2.0)) is DropReason.DUPLICATE


def test_the_coordinate_limit_can_be_raised() -> None:
    with use_limits(Limits.from_text("max_coordinate=1e9")):
        gate = SampleGate()
    assert isinstance(gate.check(1.0, (2e6, 0.0, 0.0)), TrackerSample)


raw_value = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-(10**6), 10**6),
    st.just("x"),
    st.none(),
    st.booleans(),
)
offer = st.tuples(
    st.floats(-10, 10, allow_nan=False) | st.just(NAN),
    st.lists(raw_value, min_size=0, max_size=4),
    st.none() | st.lists(raw_value, min_size=4, max_size=4),
)


@given(st.lists(offer, max_size=40))
def test_accepted_samples_are_finite_and_strictly_ordered_and_all_are_counted(offers) -> None:
    gate = SampleGate()
    accepted = []
    for t, position, orientation in offers:
        result = gate.check(t, position, orientation)
        if isinstance(result, TrackerSample):
            accepted.append(result)
    assert gate.accepted == len(accepted)
    assert gate.accepted + sum(gate.dropped.values()) == len(offers)
    times = [s.t for s in accepted]
    assert times == sorted(times) and len(set(times)) == len(times)
    for s in accepted:
        assert all(math.isfinite(v) for v in s.position)
        if s.orientation is not None:
            assert math.isclose(math.hypot(*s.orientation), 1.0)


# ---------------------------------------------------------------------- queue and health
def test_a_full_queue_drops_the_oldest_and_counts_overflow() -> None:
    clock = FakeClock()
    source = ManualSource(clock, capacity=4)
    for i in range(10):
        clock.t = float(i)
        assert source.offer((float(i), 1.6, 1.2)) is None
    drained = source.drain()
    assert [s.t for s in drained] == [6.0, 7.0, 8.0, 9.0]
    health = source.health()
    assert health.accepted == 10
    assert health.dropped == {"overflow": 6}
    assert source.drain() == []


def test_health_rate_and_staleness_follow_the_desk_clock() -> None:
    clock = FakeClock(100.0)
    source = ManualSource(clock, stale_after_s=0.5)
    assert source.health().stale and source.health().last_t is None
    for _ in range(40):  # 20 Hz for 2 s
        clock.advance(0.05)
        source.offer(P if clock.t % 0.1 < 0.05 else (0.0, 1.6, 1.25))
    health = source.health()
    assert health.rate_hz == pytest.approx(20.0, abs=0.6)
    assert not health.stale and health.last_t == clock.t
    clock.advance(0.5)
    assert not source.health().stale
    clock.advance(0.01)
    assert source.health().stale
    clock.advance(2.0)
    assert source.health().rate_hz == 0.0


def test_a_source_sending_only_bad_samples_is_stale() -> None:
    clock = FakeClock()
    source = ManualSource(clock)
    for _ in range(10):
        clock.advance(0.01)
        source.offer((NAN, 0.0, 0.0))
    health = source.health()
    assert health.stale and health.accepted == 0 and health.dropped == {"nan": 10}


# ---------------------------------------------------------------------- life cycle
def test_start_and_stop_are_idempotent_and_a_source_restarts() -> None:
    source = ManualSource(FakeClock())
    assert not source.health().running
    source.stop()  # before start: nothing
    source.start()
    source.start()
    assert source.running and source.opened == 1
    assert source._thread is not None and not source._thread.daemon
    source.stop()
    source.stop()
    assert not source.running and source.closed == 1
    source.start()
    assert source.running and source.opened == 2
    source.stop()
    assert source.closed == 2


def test_an_exception_in_the_run_loop_ends_the_thread_with_the_error_shown() -> None:
    class Broken(TrackerSource):
        def _run(self, stop: threading.Event) -> None:
            raise RuntimeError("the device vanished\nsecond line")

    source = Broken("broken", FakeClock())
    source.start()
    assert source._thread is not None
    source._thread.join(5)
    health = source.health()
    assert not health.running
    assert health.error == "RuntimeError: the device vanished"
    source.stop()


def test_a_thread_that_ignores_stop_is_reported_not_waited_for_forever() -> None:
    release = threading.Event()

    class Stubborn(TrackerSource):
        def _run(self, stop: threading.Event) -> None:
            release.wait(30)

    source = Stubborn("stubborn", FakeClock())
    source.start()
    source.stop(timeout_s=0.05)
    assert "did not stop" in (source.health().error or "")
    release.set()


def test_the_context_manager_starts_and_stops() -> None:
    with ManualSource(FakeClock()) as source:
        assert source.running
    assert not source.running


@pytest.mark.parametrize(
    "kwargs, message",
    [({"capacity": 0}, "capacity"), ({"stale_after_s": 0.0}, "stale_after_s")],
)
def test_bad_source_settings_are_refused(kwargs, message) -> None:
    with pytest.raises(ValueError, match=message):
        ManualSource(FakeClock(), **kwargs)
