"""The playback clock on its own: exact without jitter, follows a drifting device, monotonic."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from woz_app.audio import PlaybackClock

RATE = 48_000
B = 256


def feed(clock: PlaybackClock, n: int, *, rate: float = RATE, t0: float = 0.0, jitter=None):
    for k in range(n):
        extra = 0.0 if jitter is None else float(jitter[k])
        clock.observe(k * B, B, t0 + k * B / rate + extra)


def test_before_any_observation_there_is_no_time() -> None:
    clock = PlaybackClock(RATE)
    assert not clock.locked
    assert clock.time_of(0) is None
    assert clock.position_at(1.0) is None
    assert clock.heard_position(1.0) is None


def test_without_jitter_the_mapping_is_exact_both_ways() -> None:
    clock = PlaybackClock(RATE)
    feed(clock, 1_000, t0=3.0)
    for position in [0, 1, 255, 256, 100_000, 255_744]:
        assert clock.time_of(position) == pytest.approx(3.0 + position / RATE, abs=1e-9)
    assert clock.position_at(3.5) == pytest.approx(0.5 * RATE, abs=1e-4)
    assert clock.rate_hz == pytest.approx(RATE, rel=1e-9)
    assert clock.resets == 0


def test_it_learns_a_device_that_runs_200_ppm_fast() -> None:
    fast = RATE * (1 + 200e-6)
    clock = PlaybackClock(RATE)
    feed(clock, 20_000, rate=fast)  # about 107 s
    assert clock.rate_hz == pytest.approx(fast, rel=2e-6)
    last = 19_999 * B
    assert clock.time_of(last) == pytest.approx(last / fast, abs=20e-6)


def test_a_jump_restarts_the_loop_at_the_new_observation() -> None:
    clock = PlaybackClock(RATE, reset_s=0.05)
    feed(clock, 100)
    clock.observe(100 * B, B, 100 * B / RATE + 0.2)  # 200 ms late: a stall, a new backend
    assert clock.resets == 1
    assert clock.time_of(100 * B) == pytest.approx(100 * B / RATE + 0.2)
    clock.observe(101 * B, B, 101 * B / RATE + 0.2 + 0.01)  # 10 ms: filtered, not a reset
    assert clock.resets == 1


def test_observations_that_do_not_move_forward_are_ignored() -> None:
    clock = PlaybackClock(RATE)
    feed(clock, 10)
    before = clock.time_of(0)
    clock.observe(5 * B, B, 99.0)
    clock.observe(9 * B, B, 99.0)
    assert clock.time_of(0) == before


def test_heard_position_is_held_at_the_end_of_what_was_mixed() -> None:
    clock = PlaybackClock(RATE)
    feed(clock, 10)
    assert clock.end_position == 10 * B
    assert clock.heard_position(100.0) == 10 * B  # the stream stalled: the clock waits
    assert clock.heard_position(-1.0) == 0.0


@settings(max_examples=60, deadline=None)
@given(
    ppm=st.floats(-500, 500),
    jitter_ms=st.lists(st.floats(0, 8), min_size=50, max_size=400),
    query_offsets_ms=st.lists(st.floats(-20, 20), min_size=50, max_size=400),
)
def test_heard_position_never_goes_backwards(ppm, jitter_ms, query_offsets_ms) -> None:
    # Observations arrive with arbitrary scheduling delays; queries come at increasing times in
    # between them.  Whatever the loop does to its estimate, the answers never step back.
    rate = RATE * (1 + ppm * 1e-6)
    clock = PlaybackClock(RATE)
    last_answer = -np.inf
    last_t = -np.inf
    for k, jitter in enumerate(jitter_ms):
        clock.observe(k * B, B, k * B / rate + jitter / 1e3)
        offset = query_offsets_ms[k % len(query_offsets_ms)]
        t = max(last_t, k * B / rate + offset / 1e3)
        answer = clock.heard_position(t)
        assert answer is not None
        assert answer >= last_answer
        assert 0.0 <= answer <= clock.end_position
        last_answer, last_t = answer, t


@pytest.mark.parametrize(
    "kwargs", [{"sample_rate_hz": 0}, {"sample_rate_hz": RATE, "phase_time_s": 0.0}]
)
def test_nonsense_parameters_are_refused(kwargs) -> None:
    with pytest.raises(ValueError):
        PlaybackClock(**kwargs)


def test_a_step_in_callback_timing_is_absorbed_without_a_rate_swing() -> None:
    # JACK reorders its graph when a client connects: from then on every callback comes 2.6 ms
    # later.  The phase must follow within about a second; the rate must stay near nominal
    # (a second-order loop's rate integrator went 1 % off on this step).
    clock = PlaybackClock(RATE)
    feed(clock, 2_000)
    rates = []
    for k in range(2_000, 2_400):
        clock.observe(k * B, B, k * B / RATE + 2.6e-3)
        rates.append(clock.rate_hz)
    assert max(abs(r / RATE - 1) for r in rates) < 600e-6
    assert clock.time_of(2_399 * B) == pytest.approx(2_399 * B / RATE + 2.6e-3, abs=0.1e-3)
    assert clock.resets == 0


def test_an_underflow_is_absorbed_by_the_phase_and_restarts_the_rate_baseline() -> None:
    # The device played 10 ms of silence: from then on every sample is heard 10 ms later.
    fast = RATE * (1 + 300e-6)
    clock = PlaybackClock(RATE)
    feed(clock, 3_000, rate=fast)  # 16 s: the rate is learned
    assert clock.rate_hz == pytest.approx(fast, rel=5e-6)
    rates = []
    for k in range(3_000, 6_000):
        clock.observe(k * B, B, k * B / fast + 0.010, discontinuity=k == 3_000)
        rates.append(clock.rate_hz)
    assert (clock.resets, clock.discontinuities) == (0, 1)
    assert max(abs(r / fast - 1) for r in rates) < 50e-6  # the jump never reads as a rate
    assert clock.time_of(5_999 * B) == pytest.approx(5_999 * B / fast + 0.010, abs=20e-6)
