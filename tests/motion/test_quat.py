from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation, Slerp

from tests.motion.helpers import unit_quats
from woz_app.motion import quat


def same_rotation(a: np.ndarray, b: np.ndarray, atol: float = 1e-9) -> bool:
    return bool(np.all(1.0 - np.abs(np.sum(a * b, axis=-1)) <= atol))


@settings(deadline=None)
@given(unit_quats(), unit_quats())
def test_mul_matches_scipy(a: np.ndarray, b: np.ndarray) -> None:
    expected = (Rotation.from_quat(a) * Rotation.from_quat(b)).as_quat()
    assert same_rotation(quat.mul(a, b), expected)
    assert same_rotation(quat.mul(a[None], b[None])[0], expected)


@settings(deadline=None)
@given(unit_quats())
def test_log_exp_roundtrip_and_matches_rotvec(q: np.ndarray) -> None:
    r = quat.log(q)
    assert np.linalg.norm(r) <= np.pi + 1e-9
    assert same_rotation(quat.exp(r), q)
    assert same_rotation(quat.exp(r), Rotation.from_rotvec(r).as_quat())


@settings(deadline=None)
@given(unit_quats(), unit_quats(), st.floats(0, 1))
def test_slerp_matches_scipy(a: np.ndarray, b: np.ndarray, w: float) -> None:
    # near 180° apart both arcs are (almost) shortest and the two libraries may pick differently
    assume(abs(float(np.dot(a, b))) > 1e-3)
    expected = Slerp([0, 1], Rotation.from_quat([a, b]))([w]).as_quat()[0]
    got = quat.slerp(a, b, w)
    assert same_rotation(got, expected, 1e-8)
    assert abs(np.linalg.norm(got) - 1) < 1e-9


@pytest.mark.parametrize(
    ("w", "angle_deg"), [(0.0, 0.0), (0.25, 22.5), (0.5, 45.0), (0.75, 67.5), (1.0, 90.0)]
)
def test_slerp_is_constant_speed(w: float, angle_deg: float) -> None:
    a, b = quat.from_euler([0, 0, 0]), quat.from_euler([90, 0, 0])
    got = quat.slerp(a, b, w)
    assert np.degrees(quat.angle(got, a)) == pytest.approx(angle_deg, abs=1e-9)


def test_slerp_takes_shortest_arc() -> None:
    a = quat.from_euler([10, 0, 0])
    b = -quat.from_euler([20, 0, 0])  # same rotation, other hemisphere
    assert np.degrees(quat.angle(quat.slerp(a, b, 0.5), a)) == pytest.approx(5.0)


@settings(deadline=None)
@given(unit_quats(), st.floats(-3, 3))
def test_power_scales_angle(q: np.ndarray, s: float) -> None:
    angle = float(quat.angle(q, quat.IDENTITY))
    got = quat.power(q, s)
    expected = (abs(s) * angle) % (2 * np.pi)
    expected = min(expected, 2 * np.pi - expected)
    assert float(quat.angle(got, quat.IDENTITY)) == pytest.approx(expected, abs=1e-7)


def test_identity_small_angle_limits() -> None:
    tiny = quat.exp(np.array([1e-12, 0, 0]))
    assert same_rotation(tiny, quat.IDENTITY)
    np.testing.assert_allclose(quat.log(quat.IDENTITY), 0.0)
    np.testing.assert_allclose(quat.power(quat.IDENTITY, 0.3), quat.IDENTITY)


def test_align_and_yaw() -> None:
    q = np.array([[0, 0, 0, -1.0], [0, 0, 0, 1.0]])
    np.testing.assert_allclose(quat.align(q, np.array([[0, 0, 0, 1.0]] * 2)), [[0, 0, 0, 1]] * 2)
    y = quat.yaw(quat.from_euler([0, 30, 0]))
    assert np.degrees(quat.angle(y, quat.from_euler([0, 30, 0]))) == pytest.approx(0, abs=1e-7)
    pitch_only = quat.yaw(quat.from_euler([40, 0, 0]))
    assert same_rotation(pitch_only, quat.IDENTITY)


def test_normalize_zero_row_becomes_identity() -> None:
    out = quat.normalize(np.array([[0.0, 0, 0, 0], [0, 0, 2.0, 0]]))
    np.testing.assert_allclose(out, [[0, 0, 0, 1], [0, 0, 1, 0]])


def test_euler_roundtrip() -> None:
    e = np.array([10.0, -20.0, 30.0])
    np.testing.assert_allclose(quat.to_euler(quat.from_euler(e)), e, atol=1e-9)
