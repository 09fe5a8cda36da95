from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.motion.helpers import assert_pose_close, clips, euler, max_step, nod
from woz_app.motion import Keyframes, Loop, MotionError, Sequence, TimeScale, Zero, uniform

NOD = nod()  # 1 s


# Loop(NOD, count=3), hard wraps:
#   t      0    0.5   1(wrap)  1.5   2.999   3 (end)   9
#   local  0    0.5   0        0.5   0.999   1 (held)  1
@pytest.mark.parametrize(
    ("t", "local"), [(0, 0), (0.5, 0.5), (1, 0), (1.5, 0.5), (2.999, 0.999), (3, 1), (9, 1)]
)
def test_counted_loop_table(t: float, local: float) -> None:
    loop = Loop(NOD, count=3)
    assert loop.duration == 3.0 and loop.random_access
    assert_pose_close(loop(t), NOD(local), atol=1e-9)


def test_forever_is_unbounded() -> None:
    assert math.isinf(Loop(NOD).duration)
    assert Loop(NOD, count=2, smooth=0.25).duration == pytest.approx(1.75)


@settings(max_examples=25, deadline=None)
@given(clips(), st.floats(0, 20), st.integers(1, 4))
def test_loop_periodicity(k: Keyframes, t: float, n: int) -> None:
    if k.duration < 0.01:
        return
    loop = Loop(k)
    assert_pose_close(loop(t + n * k.duration), loop(t), atol=1e-7)


def test_pure_loop_is_random_access() -> None:
    loop = Loop(NOD, smooth=0.2)
    ts = np.linspace(0, 5, 101)
    fwd = [loop(float(t)).rotations.copy() for t in ts]
    back = [loop(float(t)).rotations.copy() for t in ts[::-1]][::-1]
    np.testing.assert_array_equal(fwd, back)


def _pop_clip() -> Keyframes:
    # ends far from where it starts: a hard wrap pops by 40°
    return Keyframes.from_keys(
        rotations={"head": [(0, euler(0)), (1, euler(40))]},
        weights={"blink": [(0, 0), (1, 1)]},
        interpolation="linear",
    )


def test_hard_wrap_pops_and_smooth_wrap_does_not() -> None:
    ts = np.arange(0, 4, 1 / 500)
    hard, _, _ = max_step(Loop(_pop_clip()), ts)
    assert hard > np.radians(30)
    smooth_rot, smooth_w, _ = max_step(Loop(_pop_clip(), smooth=0.3), ts)
    assert smooth_rot < np.radians(1.0) and smooth_w < 0.02


def test_live_smooth_wrap_is_continuous() -> None:
    # a random parameter forces live mode (restart + Fade at each wrap)
    clip = TimeScale(_pop_clip(), uniform(0.9, 1.1))
    loop = Loop(clip, smooth=0.3)
    loop.seed(5)
    assert not loop.random_access
    rot, w, _ = max_step(loop, np.arange(0, 8, 1 / 500))
    assert rot < np.radians(1.0) and w < 0.02
    assert loop.cycle >= 6


def test_random_parameters_redrawn_each_cycle() -> None:
    blink = Keyframes.from_keys(
        weights={"blink": [(0, 0), (0.1, 1), (0.2, 0)]}, interpolation="linear"
    )
    loop = Loop(Sequence([blink, Zero(uniform(1, 3))]))
    loop.seed(11)
    onsets = []
    prev = 0.0
    for i in range(90 * 40):
        t = i / 90
        w = loop(t).weight("blink")
        if w > 0 and prev == 0:
            onsets.append(t)
        prev = w
    gaps = np.diff(onsets)
    assert len(gaps) > 8
    assert np.all(gaps > 1.1) and np.all(gaps < 3.3)
    assert len(set(np.round(gaps, 3))) > len(gaps) // 2  # not a fixed period


def test_live_loop_backwards_is_clamped_not_an_error() -> None:
    loop = Loop(TimeScale(NOD, uniform(1, 1)))
    loop(2.5)
    p = loop(0.1)  # before the current cycle: the cycle's start holds
    assert_pose_close(p, NOD(0.0), atol=1e-9)


def test_zero_length_child_does_not_spin() -> None:
    loop = Loop(Zero(0.0))
    assert loop(1000.0).rotations.shape[1] == 4


def test_loop_errors() -> None:
    for bad in (0, -1, 1.5, True):
        with pytest.raises(MotionError, match="count"):
            Loop(NOD, count=bad)  # type: ignore[arg-type]
    with pytest.raises(MotionError, match="smooth"):
        Loop(NOD, smooth=-1)
