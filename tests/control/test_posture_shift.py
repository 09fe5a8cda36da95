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


def glitch(at, dx, frames=1, rate_hz=60.0, until=4.0):
    """Still, but ``frames`` samples from ``at`` on are ``dx`` m off along x (a tracker glitch)."""
    out = []
    for s in path([(0.0, HEAD), (until, HEAD)], rate_hz=rate_hz, until=until):
        off = at <= s.t < at + frames / rate_hz - 1e-9
        out.append(TrackerSample(s.t, moved(dx) if off else HEAD))
    return out


PATHS = {
    # posture shifts: quick, then the head stays put
    "a lean of 0.15 m in 0.2 s that stays put": (step(1.0, 0.15, 0.2), 1),
    "a lean of 0.12 m in 0.4 s": (step(1.0, 0.12, 0.4), 1),
    "a big lean of 0.25 m in 0.3 s (passes the candidate point by 0.15 m)": (
        step(1.0, 0.25, 0.3),
        1,
    ),
    "sitting down: 0.2 m down in 0.3 s": (
        path([(0.0, HEAD), (1.0, HEAD), (1.3, moved(dy=-0.2))]),
        1,
    ),
    "sitting down 0.5 m in 0.4 s: vertical movement is no travel": (
        path([(0.0, HEAD), (1.0, HEAD), (1.4, moved(dy=-0.5))]),
        1,
    ),
    "one step of 0.3 m in 0.6 s, then still (cannot be told from a weight shift)": (
        step(1.0, 0.3, 0.6),
        1,
    ),
    # too small or too slow
    "a small step of 0.08 m": (step(1.0, 0.08, 0.2), 0),
    "a slow lean of 0.15 m in 1 s (0.15 m/s)": (step(1.0, 0.15, 1.0), 0),
    "a slow walk of 1 m over 10 s": (
        path([(0.0, HEAD), (1.0, HEAD), (11.0, moved(dz=1.0))], until=12.0),
        0,
    ),
    "a drift just under threshold / window (0.19 m/s)": (
        path([(0.0, HEAD), (1.0, HEAD), (6.0, moved(dx=0.95))], until=7.0),
        0,
    ),
    # walks: they keep moving, or they travel more than 0.4 m, so they never count
    "a walk just over threshold / window (0.22 m/s for 2.2 m) never settles": (
        path([(0.0, HEAD), (1.0, HEAD), (11.0, moved(dx=2.2))], until=14.0),
        0,
    ),
    "stepping aside 0.95 m in 3 s (0.32 m/s), then still": (
        path([(0.0, HEAD), (1.0, HEAD), (4.0, moved(dx=0.95))], until=8.0),
        0,
    ),
    "a walk of 0.6 m in 1.2 s, then still (a relocation)": (step(1.0, 0.6, 1.2, then=6.0), 0),
    "a brisk walk: 2 m at 1 m/s, then still": (step(1.0, 2.0, 2.0, then=7.0), 0),
    "a brisk walk of 7 m at 1 m/s (3 shifts before the settling rule)": (
        path([(0.0, HEAD), (1.0, HEAD), (8.0, moved(dz=7.0))], until=8.0),
        0,
    ),
    "walking up 2.2 m at 0.5 m/s, then talking still": (
        path([(0.0, moved(dz=2.2)), (1.0, moved(dz=2.2)), (5.4, HEAD)], until=12.0),
        0,
    ),
    # glitches and bobs: the head comes back
    "a one-frame glitch of 0.5 m that comes back": (glitch(1.0, 0.5), 0),
    "a three-frame glitch of 0.3 m that comes back": (glitch(1.0, 0.3, frames=3), 0),
    "a head bob: 0.15 m forward and back within 0.4 s": (
        path([(0.0, HEAD), (1.0, HEAD), (1.2, moved(dz=0.15)), (1.4, HEAD)], until=4.0),
        0,
    ),
    # the refractory period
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
}


@pytest.mark.parametrize("samples, shifts", PATHS.values(), ids=PATHS.keys())
def test_shifts_on_head_paths(samples, shifts) -> None:
    detector = PostureShiftDetector()
    assert detector.feed(samples) == shifts
    assert detector.count == shifts


def test_a_shift_is_dated_when_it_happens_and_confirmed_once_settled() -> None:
    detector = PostureShiftDetector()
    confirmed = [s.t for s in step(1.0, 0.15, 0.2) if detector.update(s)]
    # 0.10 m of the 0.15 m step are done after 0.133 s; at 60 Hz the next sample sees it
    assert detector.last_shift_t is not None and 1.13 <= detector.last_shift_t <= 1.16
    # the rest (0.05 m) stays within threshold_m: settled settle_s after the candidate
    assert len(confirmed) == 1
    assert confirmed[0] - detector.last_shift_t == pytest.approx(0.5, abs=1 / 60 + 1e-9)


def test_the_scripted_conversation_counts_its_two_shifts_not_its_walks() -> None:
    # scenarios/conversation.json: walk up 2.2 m (1-5.5 s), shift 0.155 m in 0.4 s (45 s),
    # step aside 0.95 m in 3 s (73 s), shift 0.163 m in 0.3 s (86 s), step in 0.98 m in 2 s
    # (93 s), step back 1.88 m in 3 s (116 s); 90 Hz like `woz-app simulate`
    keys = [
        (1.0, (0.0, 1.62, 3.5)),
        (5.5, (0.0, 1.62, 1.3)),
        (45.0, (0.0, 1.62, 1.3)),
        (45.4, (0.15, 1.58, 1.3)),
        (73.0, (0.15, 1.58, 1.3)),
        (76.0, (1.1, 1.6, 1.3)),
        (86.0, (1.1, 1.6, 1.3)),
        (86.3, (0.95, 1.64, 1.35)),
        (93.0, (0.95, 1.64, 1.35)),
        (95.0, (0.3, 1.62, 0.62)),
        (116.0, (0.3, 1.62, 0.62)),
        (119.0, (0.2, 1.62, 2.5)),
    ]
    detector = PostureShiftDetector()
    shift_times = []
    for s in path(keys, rate_hz=90.0, until=120.0):
        if s.t >= 1.0 and detector.update(s):
            shift_times.append(detector.last_shift_t)
    assert len(shift_times) == 2
    assert 45.0 < shift_times[0] < 45.4 and 86.0 < shift_times[1] < 86.3


@pytest.mark.parametrize("rate_hz", [10.0, 30.0, 120.0, 1000.0])
def test_the_sample_rate_does_not_change_the_verdict(rate_hz) -> None:
    keys = [(0.0, HEAD), (1.0, HEAD), (1.2, moved(0.15))]
    assert PostureShiftDetector().feed(path(keys, rate_hz=rate_hz)) == 1
    slow = [(0.0, HEAD), (1.0, HEAD), (11.0, moved(dz=1.0))]
    assert PostureShiftDetector().feed(path(slow, rate_hz=rate_hz, until=12.0)) == 0
    walk = [(0.0, HEAD), (1.0, HEAD), (3.0, moved(dz=1.0))]
    detector = PostureShiftDetector()
    assert detector.feed(path(walk, rate_hz=rate_hz, until=6.0)) == 0
    # bounded memory: about 32 samples per window_s, 16 per travel_window_s over 2 of them
    assert len(detector._recent) <= 33 and len(detector._track) <= 33
    assert PostureShiftDetector().feed(glitch(1.0, 0.5, rate_hz=rate_hz)) == 0


def test_tracker_jitter_is_not_a_shift() -> None:
    rng = np.random.default_rng(3)
    detector = PostureShiftDetector()
    for i in range(600):  # 10 s at 60 Hz, ±1 cm noise (σ = 5 mm)
        noise = rng.normal(0.0, 0.005, size=3)
        detector.update_position(i / 60, tuple(np.add(HEAD, noise)))
    assert detector.count == 0


@pytest.mark.parametrize("seed", range(5))
def test_jitter_does_not_hide_a_shift_or_make_a_walk_one(seed) -> None:
    rng = np.random.default_rng(seed)

    def noisy(samples):
        return [
            TrackerSample(s.t, tuple(np.add(s.position, rng.normal(0.0, 0.005, size=3))))
            for s in samples
        ]

    assert PostureShiftDetector().feed(noisy(step(1.0, 0.15, 0.2))) == 1
    assert PostureShiftDetector().feed(noisy(step(1.0, 2.0, 4.0, then=8.0))) == 0


def test_a_jump_across_a_gap_in_the_stream_is_not_a_shift() -> None:
    detector = PostureShiftDetector()
    assert detector.feed(path([(0.0, HEAD), (1.0, HEAD)], until=1.0)) == 0
    # the tracker lost the head for a second and found it 0.5 m away, where it stays
    assert detector.feed(path([(2.0, moved(0.5)), (5.0, moved(0.5))], until=5.0)[120:]) == 0
    assert detector.count == 0


def test_a_candidate_that_never_settles_is_dropped() -> None:
    detector = PostureShiftDetector()
    detector.feed(path([(0.0, HEAD), (1.0, HEAD)], until=1.0))
    assert not detector.update_position(1.1, moved(0.2))  # a candidate
    # the tracker loses the head; 3 s later (> travel_window_s) it is found still there
    assert not detector.update_position(4.1, moved(0.2))
    assert detector.feed(path([(4.2, moved(0.2)), (8.0, moved(0.2))], until=8.0)[253:]) == 0
    assert detector.count == 0


def test_samples_out_of_order_or_not_finite_are_ignored() -> None:
    detector = PostureShiftDetector()
    detector.update_position(1.0, HEAD)
    assert not detector.update_position(0.9, moved(1.0))  # earlier
    assert not detector.update_position(1.0, moved(1.0))  # same time
    assert not detector.update_position(1.1, (math.nan, 1.6, 1.2))
    assert not detector.update_position(math.inf, moved(1.0))
    assert not detector.update_position(1.2, moved(0.2))  # a candidate
    assert not detector.update_position(1.5, (math.inf, 1.6, 1.2))
    assert not detector.update_position(1.15, HEAD)  # earlier: no glitch
    assert detector.update_position(1.7, moved(0.2))  # settled
    assert detector.count == 1 and detector.last_shift_t == 1.2


def test_reset_forgets_everything() -> None:
    detector = PostureShiftDetector()
    detector.feed(step(1.0, 0.15, 0.2))
    detector.reset()
    assert detector.count == 0 and detector.last_shift_t is None
    assert detector.feed(step(1.0, 0.15, 0.2)) == 1  # time may start again
    detector.reset()
    detector.feed(step(1.0, 0.15, 0.2, then=1.3))  # reset while a candidate settles
    detector.reset()
    assert detector.feed(step(1.0, 2.0, 2.0, then=6.0)) == 0  # no old candidate, no old track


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
    relocation = step(1.0, 0.6, 1.2, then=6.0)
    assert PostureShiftDetector().feed(relocation) == 0
    assert PostureShiftDetector(max_travel_m=0.7).feed(relocation) == 1
    # a candidate must settle within travel_window_s: shorter than settle_s, none can
    assert PostureShiftDetector(travel_window_s=0.3).feed(step(1.0, 0.15, 0.2)) == 0
    # a short settle_s lets a 0.22 m/s walk "settle" while it goes on: it counts as it starts
    walk = path([(0.0, HEAD), (1.0, HEAD), (11.0, moved(dx=2.2))], until=14.0)
    assert PostureShiftDetector().feed(walk) == 0
    assert PostureShiftDetector(settle_s=0.4).feed(walk) >= 1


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
        {"settle_s": 0.0},
        {"settle_s": math.inf},
        {"max_travel_m": -0.4},
        {"max_travel_m": math.nan},
        {"travel_window_s": 0.0},
        {"travel_window_s": math.inf},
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
def test_shifts_are_spaced_by_the_refractory_period_and_confirmed_after_settling(steps) -> None:
    detector = PostureShiftDetector()
    t = 0.0
    shift_times = []
    for dt, position in steps:
        t += dt
        if detector.update_position(t, position):
            assert detector.last_shift_t is not None
            # confirmed between settle_s and travel_window_s after the movement
            assert detector.settle_s <= t - detector.last_shift_t <= detector.travel_window_s
            shift_times.append(detector.last_shift_t)
    assert detector.count == len(shift_times)
    assert all(b - a >= detector.refractory_s for a, b in itertools.pairwise(shift_times))
    assert len(detector._recent) <= 34 and len(detector._track) <= 34
