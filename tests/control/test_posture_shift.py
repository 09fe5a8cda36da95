"""The participant posture-shift detector on tables of head paths."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from woz_app.control.input_samples import TrackerSample
from woz_app.control.posture_shift import PostureShiftDetector

HEAD = (0.0, 1.6, 1.2)


def path(keys, rate_hz=60.0, until=None):
    """Samples of the piecewise-linear path ``keys`` = [(t, (x, y, z)), ...] at ``rate_hz``."""
    times = [k[0] for k in keys]
    end = until if until is not None else times[-1] + 1.0
    out = []
    for i in range(int(end * rate_hz) + 1):
        t = i / rate_hz
        position = tuple(np.interp(t, times, [k[1][axis] for k in keys]) for axis in range(3))
        out.append(TrackerSample(t, position))
    return out


def moved(dx=0.0, dy=0.0, dz=0.0):
    return (HEAD[0] + dx, HEAD[1] + dy, HEAD[2] + dz)


def step(at, dx, duration, then=None):
    """Still, then a move of ``dx`` m along x over ``duration`` s starting at ``at``."""
    keys = [(0.0, HEAD), (at, HEAD), (at + duration, moved(dx))]
    return path(keys, until=then)


PATHS = {
    "a step of 0.15 m in 0.2 s": (step(1.0, 0.15, 0.2), 1),
    "a lean of 0.12 m in 0.4 s": (step(1.0, 0.12, 0.4), 1),
    "sitting down: 0.2 m down in 0.3 s": (
        path([(0.0, HEAD), (1.0, HEAD), (1.3, moved(dy=-0.2))]),
        1,
    ),
    "a small step of 0.08 m": (step(1.0, 0.08, 0.2), 0),
    "a slow walk of 1 m over 10 s": (
        path([(0.0, HEAD), (1.0, HEAD), (11.0, moved(dz=1.0))], until=12.0),
        0,
    ),
    "a drift just under threshold / window (0.19 m/s)": (
        path([(0.0, HEAD), (1.0, HEAD), (6.0, moved(dx=0.95))], until=7.0),
        0,
    ),
    "two shifts within the refractory period count once": (
        path(
            [
                (0.0, HEAD),
                (1.0, HEAD),
                (1.2, moved(0.15)),
                (2.5, moved(0.15)),
                (2.7, moved(0.0)),
            ],
            until=4.0,
        ),
        1,
    ),
    "two shifts further apart than the refractory period count twice": (
        path(
            [
                (0.0, HEAD),
                (1.0, HEAD),
                (1.2, moved(0.15)),
                (5.0, moved(0.15)),
                (5.2, moved(0.0)),
            ],
            until=6.0,
        ),
        2,
    ),
    "a brisk walk counts once per refractory period (a known limit)": (
        path([(0.0, HEAD), (1.0, HEAD), (8.0, moved(dz=7.0))], until=8.0),
        3,  # at about 1.1 s, 4.1 s and 7.1 s
    ),
}


@pytest.mark.parametrize("samples, shifts", PATHS.values(), ids=PATHS.keys())
def test_shifts_on_head_paths(samples, shifts) -> None:
    detector = PostureShiftDetector()
    assert detector.feed(samples) == shifts
    assert detector.count == shifts


def test_a_step_is_detected_while_it_happens() -> None:
    detector = PostureShiftDetector()
    times = [s.t for s in step(1.0, 0.15, 0.2) if detector.update(s)]
    # 0.10 m of the 0.15 m step are done after 0.133 s; at 60 Hz the next sample sees it
    assert len(times) == 1 and 1.13 <= times[0] <= 1.16
    assert detector.last_shift_t == times[0]


@pytest.mark.parametrize("rate_hz", [10.0, 30.0, 120.0, 1000.0])
def test_the_sample_rate_does_not_change_the_verdict(rate_hz) -> None:
    keys = [(0.0, HEAD), (1.0, HEAD), (1.2, moved(0.15))]
    assert PostureShiftDetector().feed(path(keys, rate_hz=rate_hz)) == 1
    slow = [(0.0, HEAD), (1.0, HEAD), (11.0, moved(dz=1.0))]
    assert PostureShiftDetector().feed(path(slow, rate_hz=rate_hz, until=12.0)) == 0


def test_tracker_jitter_is_not_a_shift() -> None:
    rng = np.random.default_rng(3)
    detector = PostureShiftDetector()
    for i in range(600):  # 10 s at 60 Hz, ±1 cm noise (σ = 5 mm)
        noise = rng.normal(0.0, 0.005, size=3)
        detector.update_position(i / 60, tuple(np.add(HEAD, noise)))
    assert detector.count == 0


def test_a_jump_across_a_gap_in_the_stream_is_not_a_shift() -> None:
    detector = PostureShiftDetector()
    assert detector.feed(path([(0.0, HEAD), (1.0, HEAD)], until=1.0)) == 0
    # the tracker lost the head for a second and found it 0.5 m away
    assert not detector.update_position(2.0, moved(0.5))
    assert not detector.update_position(2.02, moved(0.5))
    assert detector.count == 0


def test_samples_out_of_order_or_not_finite_are_ignored() -> None:
    detector = PostureShiftDetector()
    detector.update_position(1.0, HEAD)
    assert not detector.update_position(0.9, moved(1.0))  # earlier
    assert not detector.update_position(1.0, moved(1.0))  # same time
    assert not detector.update_position(1.1, (math.nan, 1.6, 1.2))
    assert not detector.update_position(math.inf, moved(1.0))
    assert detector.update_position(1.2, moved(0.2))
    assert detector.count == 1


def test_reset_forgets_everything() -> None:
    detector = PostureShiftDetector()
    detector.feed(step(1.0, 0.15, 0.2))
    detector.reset()
    assert detector.count == 0 and detector.last_shift_t is None
    assert detector.feed(step(1.0, 0.15, 0.2)) == 1  # time may start again


def test_the_parameters_change_what_counts() -> None:
    small = step(1.0, 0.08, 0.2)
    assert PostureShiftDetector(threshold_m=0.05).feed(small) == 1
    slow_lean = step(1.0, 0.15, 1.5)  # 0.1 m/s: 0.05 m per 0.5 s window
    assert PostureShiftDetector().feed(slow_lean) == 0
    assert PostureShiftDetector(window_s=2.0).feed(slow_lean) == 1
    twice = path(
        [(0.0, HEAD), (1.0, HEAD), (1.2, moved(0.15)), (2.5, moved(0.15)), (2.7, HEAD)],
        until=4.0,
    )
    assert PostureShiftDetector(refractory_s=1.0).feed(twice) == 2


@pytest.mark.parametrize(
    "kwargs",
    [
        {"threshold_m": 0.0},
        {"threshold_m": -0.1},
        {"threshold_m": math.nan},
        {"window_s": 0.0},
        {"window_s": math.inf},
        {"refractory_s": -1.0},
        {"refractory_s": math.nan},
    ],
)
def test_bad_parameters_are_refused(kwargs) -> None:
    with pytest.raises(ValueError):
        PostureShiftDetector(**kwargs)


coordinate = st.floats(-3, 3, allow_nan=False)


@given(
    st.lists(
        st.tuples(st.floats(0.001, 0.5), st.tuples(coordinate, coordinate, coordinate)),
        max_size=80,
    )
)
def test_shifts_are_never_closer_than_the_refractory_period(steps) -> None:
    detector = PostureShiftDetector()
    t = 0.0
    shift_times = []
    for dt, position in steps:
        t += dt
        if detector.update_position(t, position):
            shift_times.append(t)
    assert detector.count == len(shift_times)
    assert all(b - a >= detector.refractory_s for a, b in itertools.pairwise(shift_times))
