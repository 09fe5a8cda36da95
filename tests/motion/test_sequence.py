from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.motion.helpers import assert_pose_close, clips, euler, max_step, nod, sway
from woz_app.motion import Keyframes, MotionError, Sequence, Zero, quat, uniform

NOD = nod()  # 1 s
SWAY = sway()  # 2 s


# Hard sequence [NOD (1 s), SWAY (2 s)]:
#   t      -1   0    0.5   1 (junction)   2     3     9
#   child  NOD  NOD  NOD   SWAY@0         SWAY  SWAY  SWAY@2 (held)
@pytest.mark.parametrize(
    ("t", "which", "local"),
    [
        (-1, 0, 0),
        (0, 0, 0),
        (0.5, 0, 0.5),
        (1 - 1e-7, 0, 1 - 1e-7),
        (1, 1, 0),
        (2, 1, 1),
        (3, 1, 2),
        (9, 1, 2),
    ],
)
def test_hard_sequence_table(t: float, which: int, local: float) -> None:
    s = Sequence([NOD, SWAY])
    assert s.duration == 3.0
    assert_pose_close(s(t), [NOD, SWAY][which](local))


def test_blended_sequence_timeline() -> None:
    s = Sequence([NOD, SWAY], blend=0.2)
    assert s.duration == pytest.approx(2.8)
    assert s.starts == (0.0, 0.8)
    assert_pose_close(s(0.5), NOD(0.5))  # before the window: only NOD
    mid = s(0.9)  # half-way through the window: both contribute
    assert mid.joints == {"head", "neck", "spine"}
    assert 0 < mid.weight("happy") < SWAY(0.1).weight("happy")
    assert_pose_close(s(1.5), SWAY(0.7))


@settings(max_examples=25, deadline=None)
@given(st.lists(clips(), min_size=1, max_size=4), st.floats(0, 0.3))
def test_sequence_durations_add_minus_blends(children: list[Keyframes], blend: float) -> None:
    s = Sequence(children, blend=blend)
    ds = [c.duration for c in children]
    bs = [min(blend, a / 2, b / 2) for a, b in itertools.pairwise(ds)]
    assert s.duration == pytest.approx(sum(ds) - sum(bs))
    if all(d >= 2 * blend for d in ds):
        assert s.duration == pytest.approx(sum(ds) - (len(ds) - 1) * blend)


def test_blended_junction_is_continuous() -> None:
    a = Keyframes.from_keys(
        rotations={"head": [(0, euler(0)), (1, euler(40))]}, weights={"aa": [(0, 0), (1, 1)]}
    )
    b = Keyframes.from_keys(
        rotations={"head": [(0, euler(-30)), (1, euler(-30))]}, weights={"oh": [(0, 1)]}
    )
    s = Sequence([a, b], blend=0.3)
    ts = np.arange(0.5, 1.3, 1e-3)
    rot, w, _ = max_step(s, ts)
    # over 1 ms steps, a 70° swing in 0.3 s must stay well below a pop
    assert rot < np.radians(1.0) and w < 0.02


def test_sequence_into_zero_returns_to_rest() -> None:
    s = Sequence([NOD, Zero(1.0)], blend=0.25)
    p = s(1.9)
    assert p.rotation("head") == pytest.approx(quat.IDENTITY)
    assert p.weight("blink") == 0.0


def test_unbounded_child_ends_sequence() -> None:
    from woz_app.motion import TimeWarp

    s = Sequence([NOD, TimeWarp(SWAY, 0.5), NOD])
    assert s.duration == float("inf")
    assert_pose_close(s(100), SWAY(0.5))


def test_random_durations_redrawn_on_restart() -> None:
    s = Sequence([NOD, Zero(uniform(1, 5))])
    s.seed(1)
    seen = set()
    for _ in range(5):
        s.restart()
        seen.add(round(s.duration, 9))
        assert 2 <= s.duration <= 6
    assert len(seen) == 5
    assert not s.random_access


def test_sequence_errors() -> None:
    with pytest.raises(MotionError):
        Sequence([])
    with pytest.raises(MotionError, match="blend"):
        Sequence([NOD], blend=-1)
