"""The LSL tracker fed by a real pylsl StreamOutlet on this machine."""

from __future__ import annotations

import math
import time
import uuid

import pylsl
import pytest

from tests.devices.tracker_fakes import wait_for
from woz_app.devices import LslTracker, MessageLayout, TrackerSpecError
from woz_app.devices.lsl_tracker import desk_time

DESK_ZERO = 1234.5


def desk_clock() -> float:
    """A desk clock on another zero than LSL's, as a session clock is."""
    return time.perf_counter() - DESK_ZERO


def unique(prefix: str = "woz") -> str:
    return f"{prefix}-{uuid.uuid4().hex[:10]}"


@pytest.fixture
def lsl():
    """Make an outlet and a started tracker reading it; close both after the test."""
    made = []

    def make(channels: int = 3, fmt: str = "float32", layout: str = "x y z", **kwargs):
        name = unique()
        info = pylsl.StreamInfo(name, "Mocap", channels, 0, fmt, name)
        outlet = pylsl.StreamOutlet(info)
        source = LslTracker(desk_clock, name=name, layout=MessageLayout.parse(layout), **kwargs)
        source.start()
        made.append((source, outlet))
        assert outlet.wait_for_consumers(10.0)
        assert wait_for(lambda: source.clock_offset_s is not None)
        return source, outlet

    yield make
    for source, outlet in made:
        source.stop()
        del outlet


def judged(source: LslTracker, count: int) -> bool:
    health = source.health()
    rejected = health.dropped_total - health.dropped.get("overflow", 0)
    return health.accepted + rejected >= count


def test_samples_arrive_with_positions_and_no_error(lsl) -> None:
    source, outlet = lsl()
    for x in (0.0, 0.1, 0.2):
        outlet.push_sample([x, 1.6, 1.2])
    assert wait_for(lambda: judged(source, 3))
    samples = source.drain()
    assert [s.position for s in samples] == [pytest.approx((x, 1.6, 1.2)) for x in (0, 0.1, 0.2)]
    health = source.health()
    assert health.error is None and health.running and not health.stale
    assert health.name.startswith("lsl name=woz-")


def test_time_correction_puts_samples_on_the_desk_clock_when_they_were_captured(lsl) -> None:
    source, outlet = lsl()
    # captured 0.3 s before it is pushed, on the sender's LSL clock
    desk_at_push = desk_clock()
    outlet.push_sample([0.0, 1.6, 1.2], pylsl.local_clock() - 0.3)
    assert wait_for(lambda: judged(source, 1))
    drained_at = desk_clock()
    (sample,) = source.drain()
    # on the desk clock (not LSL's, which is DESK_ZERO s apart), 0.3 s before the push
    assert sample.t == pytest.approx(desk_at_push - 0.3, abs=0.02)
    assert sample.t < drained_at
    assert abs(source.clock_offset_s) < 0.01  # one machine: the clocks agree


def test_a_timestamp_from_the_future_is_clamped_to_the_arrival(lsl) -> None:
    source, outlet = lsl()
    before = desk_clock()
    outlet.push_sample([0.0, 1.6, 1.2], pylsl.local_clock() + 60.0)
    assert wait_for(lambda: judged(source, 1))
    after = desk_clock()
    (sample,) = source.drain()
    assert before <= sample.t <= after


def test_order_and_duplicates_follow_the_lsl_timestamps(lsl) -> None:
    source, outlet = lsl()
    now = pylsl.local_clock()
    pushes = [(0.0, now - 1.0), (0.0, now - 1.0), (0.1, now - 1.5), (0.2, now - 0.5)]
    for x, ts in pushes:
        outlet.push_sample([x, 1.6, 1.2], ts)
    assert wait_for(lambda: judged(source, 4))
    assert [s.position[0] for s in source.drain()] == pytest.approx([0.0, 0.2])
    assert source.health().dropped == {"duplicate": 1, "out_of_order": 1}


def test_nans_and_orientation(lsl) -> None:
    source, outlet = lsl(channels=7, layout="x y z qx qy qz qw")
    outlet.push_sample([math.nan, 1.6, 1.2, 0, 0, 0, 1])
    outlet.push_sample([0.0, 1.6, 1.2, 0, 0, 0, 2])
    assert wait_for(lambda: judged(source, 2))
    (sample,) = source.drain()
    assert sample.orientation == pytest.approx((0.0, 0.0, 0.0, 1.0))
    assert source.health().dropped == {"nan": 1}


def test_a_stream_with_the_wrong_channel_count_is_malformed_and_says_so(lsl) -> None:
    source, outlet = lsl(channels=4, layout="x y z")
    outlet.push_sample([0.0, 1.6, 1.2, 9.0])
    assert wait_for(lambda: judged(source, 1))
    health = source.health()
    assert health.dropped == {"malformed": 1} and health.accepted == 0
    assert "4 channels" in (health.error or "")


def test_a_text_stream_is_malformed(lsl) -> None:
    source, outlet = lsl(fmt="string")
    outlet.push_sample(["0.0", "1.6", "1.2"])
    assert wait_for(lambda: judged(source, 1))
    assert source.health().dropped == {"malformed": 1}


def test_without_a_stream_it_keeps_looking_stays_stale_and_stops_promptly() -> None:
    name = unique("absent")
    source = LslTracker(desk_clock, name=name, resolve_timeout_s=0.2)
    source.start()
    try:
        assert wait_for(lambda: "looking for" in (source.health().error or ""))
        health = source.health()
        assert health.running and health.stale and health.accepted == 0
        # the stream appears later: it is found
        outlet = pylsl.StreamOutlet(pylsl.StreamInfo(name, "Mocap", 3, 0, "float32", name))
        assert outlet.wait_for_consumers(10.0)
        assert wait_for(lambda: source.health().error is None)
        outlet.push_sample([0.0, 1.6, 1.2])
        assert wait_for(lambda: judged(source, 1))
        del outlet
    finally:
        source.stop()
    assert not source.health().running and source.health().error is None


def test_an_outlet_that_goes_away_leaves_the_source_running_and_stale() -> None:
    name = unique()
    outlet = pylsl.StreamOutlet(pylsl.StreamInfo(name, "Mocap", 3, 0, "float32", name))
    source = LslTracker(desk_clock, name=name)
    source.start()
    try:
        assert outlet.wait_for_consumers(10.0)
        assert wait_for(lambda: source.clock_offset_s is not None)
        outlet.push_sample([0.0, 1.6, 1.2])
        assert wait_for(lambda: judged(source, 1))
        del outlet  # the only reference: liblsl destroys the outlet now
        assert wait_for(lambda: source.health().stale)
        health = source.health()
        assert health.running and health.accepted == 1
    finally:
        source.stop()
    assert not source.running


def test_resolving_by_type() -> None:
    kind = unique("type")
    outlet = pylsl.StreamOutlet(pylsl.StreamInfo(unique(), kind, 3, 0, "float32", unique()))
    source = LslTracker(desk_clock, stream_type=kind)
    assert source.name == f"lsl type={kind}"
    source.start()
    try:
        assert outlet.wait_for_consumers(10.0)
        assert wait_for(lambda: source.clock_offset_s is not None)
        outlet.push_sample([0.5, 1.6, 1.2])
        assert wait_for(lambda: judged(source, 1))
        assert source.drain()[0].position == pytest.approx((0.5, 1.6, 1.2))
    finally:
        source.stop()
        del outlet


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({}, "name or a stream type"),
        ({"name": "a", "stream_type": "b"}, "name or a stream type"),
        ({"name": "a", "layout": MessageLayout.parse("t x y z")}, "no 't'"),
    ],
)
def test_bad_settings_are_refused(kwargs, message) -> None:
    with pytest.raises(TrackerSpecError, match=message):
        LslTracker(desk_clock, **kwargs)


DESK_TIMES = [
    # ts, offset, lsl − desk, arrival → desk t
    (100.0, 0.0, 90.0, 11.0, 10.0),  # one machine: only the clocks' zeros differ
    (100.0, 0.5, 90.0, 11.0, 10.5),  # the sender's clock is 0.5 s behind ours
    (100.0, -0.5, 90.0, 11.0, 9.5),
    (100.0, 0.0, 90.0, 9.0, 9.0),  # would be after the arrival: clamped
]


@pytest.mark.parametrize("ts, offset, diff, arrival, expected", DESK_TIMES)
def test_the_desk_time_formula(ts, offset, diff, arrival, expected) -> None:
    assert desk_time(ts, offset, diff, arrival) == pytest.approx(expected)
