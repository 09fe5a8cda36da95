from __future__ import annotations

import math

import numpy as np
import pytest

from woz_app.motion import Const, Curve, Input, MotionError, as_signal, uniform

# Curve times 0 1 3, values 0 2 -2 (linear):
#   t   -1  0  0.5  1   2   3   9
#   v    0  0   1   2   0  -2  -2
CURVE = Curve([0, 1, 3], [0, 2, -2])


@pytest.mark.parametrize(
    ("t", "v"), [(-1, 0), (0, 0), (0.5, 1), (1, 2), (1 + 1e-7, 2 - 2e-7), (2, 0), (3, -2), (9, -2)]
)
def test_linear_curve_table(t: float, v: float) -> None:
    assert CURVE(t) == pytest.approx(v)
    assert isinstance(CURVE(t), float)


def test_curve_duration_and_kinds() -> None:
    assert CURVE.duration == 3.0
    step = Curve([0, 1], [5, 7], interpolation="step")
    assert step(0.99) == 5 and step(1.0) == 7
    cubic = Curve([0, 1], [0, 1], interpolation="cubic")
    assert cubic(0.5) == pytest.approx(0.5) and cubic(0.25) == pytest.approx(0.15625)


def test_vector_curve() -> None:
    c = Curve([0, 2], [[0, 0, 0], [2, 4, 6]])
    np.testing.assert_allclose(c(1.0), [1, 2, 3])
    assert c.value(1.0) == pytest.approx(1.0)


def test_curve_errors() -> None:
    with pytest.raises(MotionError):
        Curve([0, 0], [1, 2])
    with pytest.raises(MotionError):
        Curve([0, 1], [1])
    with pytest.raises(ValueError, match="interpolation"):
        Curve([0, 1], [1, 2], interpolation="nope")


def test_const() -> None:
    c = Const(0.3)
    assert c(0) == c(1e9) == 0.3 and c.duration == math.inf and c.constant == 0.3
    np.testing.assert_allclose(Const([1, 2])(5), [1, 2])
    r = Const(uniform(2, 3))
    assert 2 <= r(0) <= 3 and r.constant is None
    assert as_signal(0.5).constant == 0.5
    assert as_signal(CURVE) is CURVE


# Input fed at t=1 (0.5) and t=2 (0.9), default 0.1:
#   t    0    0.99   1     1.5   2     5
#   v   0.1   0.1   0.5   0.5   0.9   0.9
@pytest.mark.parametrize(
    ("t", "v"), [(0, 0.1), (0.99, 0.1), (1, 0.5), (1.5, 0.5), (2, 0.9), (5, 0.9)]
)
def test_input_sample_and_hold(t: float, v: float) -> None:
    i = Input("gaze", default=0.1)
    i.feed(1.0, 0.5)
    i.feed(2.0, 0.9)
    assert i(t) == pytest.approx(v)


def test_input_default_vector_out_of_order_and_bounded() -> None:
    i = Input("target", default=[0, 1.6, 2], history=4)
    np.testing.assert_allclose(i(0), [0, 1.6, 2])
    i.feed(2.0, [1, 1, 1])
    i.feed(1.0, [2, 2, 2])  # late sample is placed in time order
    np.testing.assert_allclose(i(1.5), [2, 2, 2])
    np.testing.assert_allclose(i(3), [1, 1, 1])
    for k in range(100):
        i.feed(3.0 + k, float(k))
    assert len(i._times) == 4
    assert i.last == 99.0 and not i.random_access
    i.clear()
    np.testing.assert_allclose(i(10), [0, 1.6, 2])
