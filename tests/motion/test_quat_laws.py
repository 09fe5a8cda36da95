"""Laws of the one quaternion module, :mod:`woz_app.motion.quat` (scipy as the oracle).

Every array function is checked on ``(4,)`` and on stacks ``(..., 4)`` (the stacked call must
equal the row-by-row calls), every ``*_tuple`` function against its array twin, and the
edges the docstrings promise (zero-length rows, antipodal and half-turn slerps, opposite
vectors for ``arc``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from scipy.spatial.transform import Rotation

from woz_app.motion import quat

TOL = 1e-12

_lead_shapes = hnp.array_shapes(min_dims=1, max_dims=3, min_side=1, max_side=4)
_unit_floats = st.floats(-1.0, 1.0, allow_nan=False, allow_infinity=False)


def _unit_rows(raw: np.ndarray) -> np.ndarray:
    """Normalise the rows of ``raw`` (``(..., 4)``); rows too short to point anywhere → +Z·90°."""
    n = np.linalg.norm(raw, axis=-1, keepdims=True)
    fallback = np.array([0.0, 0.0, math.sqrt(0.5), math.sqrt(0.5)])
    return np.where(n > 1e-3, raw / np.where(n > 1e-3, n, 1.0), fallback)


@st.composite
def quat_stacks(draw: st.DrawFn, lead: tuple[int, ...] | None = None) -> np.ndarray:
    """Unit quaternions of shape ``(*lead, 4)`` (a random leading shape when not given)."""
    shape = draw(_lead_shapes) if lead is None else lead
    return _unit_rows(draw(hnp.arrays(np.float64, (*shape, 4), elements=_unit_floats)))


@st.composite
def two_stacks(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray]:
    lead = draw(_lead_shapes)
    return draw(quat_stacks(lead)), draw(quat_stacks(lead))


def one_quat() -> st.SearchStrategy[np.ndarray]:
    return quat_stacks(())


def vectors(lead: tuple[int, ...] = ()) -> st.SearchStrategy[np.ndarray]:
    return hnp.arrays(np.float64, (*lead, 3), elements=st.floats(-10.0, 10.0))


def same_rotation(a: np.ndarray, b: np.ndarray, atol: float = 1e-9) -> bool:
    return bool(np.all(1.0 - np.abs(np.sum(a * b, axis=-1)) <= atol))


def rows(q: np.ndarray, width: int = 4) -> np.ndarray:
    return q.reshape(-1, width)


# --- group laws -----------------------------------------------------------------------------


@settings(deadline=None)
@given(two_stacks(), st.data())
def test_mul_is_associative(ab: tuple[np.ndarray, np.ndarray], data: st.DataObject) -> None:
    a, b = ab
    c = data.draw(quat_stacks(a.shape[:-1]))
    left = quat.mul(quat.mul(a, b), c)
    right = quat.mul(a, quat.mul(b, c))
    np.testing.assert_allclose(left, right, atol=TOL)


@settings(deadline=None)
@given(quat_stacks())
def test_q_times_its_inverse_is_the_identity(q: np.ndarray) -> None:
    expected = np.broadcast_to(quat.IDENTITY, q.shape)
    np.testing.assert_allclose(quat.mul(q, quat.conj(q)), expected, atol=TOL)
    np.testing.assert_allclose(quat.mul(quat.conj(q), q), expected, atol=TOL)


@settings(deadline=None)
@given(two_stacks())
def test_mul_matches_scipy_composition(ab: tuple[np.ndarray, np.ndarray]) -> None:
    a, b = ab
    expected = (Rotation.from_quat(rows(a)) * Rotation.from_quat(rows(b))).as_quat()
    assert same_rotation(rows(quat.mul(a, b)), expected)


@settings(deadline=None)
@given(quat_stacks(), one_quat())
def test_mul_broadcasts_a_single_quaternion(q: np.ndarray, one: np.ndarray) -> None:
    got = quat.mul(q, one)
    assert got.shape == q.shape
    for row, out in zip(rows(q), rows(got), strict=True):
        np.testing.assert_allclose(out, quat.mul(row, one), atol=TOL)


# --- rotation of vectors, matrices ------------------------------------------------------------


@settings(deadline=None)
@given(quat_stacks(), st.data())
def test_rotate_agrees_with_to_matrix_and_scipy(q: np.ndarray, data: st.DataObject) -> None:
    v = data.draw(vectors(q.shape[:-1]))
    got = quat.rotate(q, v)
    assert got.shape == v.shape
    by_matrix = np.einsum("...ij,...j->...i", quat.to_matrix(q), v)
    np.testing.assert_allclose(got, by_matrix, atol=1e-12)
    oracle = Rotation.from_quat(rows(q)).apply(rows(v, 3))
    np.testing.assert_allclose(rows(got, 3), oracle, atol=1e-10)


@settings(deadline=None)
@given(one_quat(), vectors())
def test_rotate_single_vector_is_q_v_q_inverse(q: np.ndarray, v: np.ndarray) -> None:
    pure = np.append(v, 0.0)
    sandwich = quat.mul(quat.mul(q, pure), quat.conj(q))
    np.testing.assert_allclose(quat.rotate(q, v), sandwich[:3], atol=1e-12)
    np.testing.assert_allclose(quat.rotate(q, v), quat.to_matrix(q) @ v, atol=1e-12)


@settings(deadline=None)
@given(quat_stacks())
def test_to_matrix_matches_scipy_and_is_a_rotation(q: np.ndarray) -> None:
    m = quat.to_matrix(q)
    assert m.shape == (*q.shape[:-1], 3, 3)
    np.testing.assert_allclose(
        rows(m.reshape(-1, 9), 9),
        Rotation.from_quat(rows(q)).as_matrix().reshape(-1, 9),
        atol=1e-12,
    )
    np.testing.assert_allclose(
        m @ np.swapaxes(m, -1, -2), np.broadcast_to(np.eye(3), m.shape), atol=1e-12
    )
    np.testing.assert_allclose(np.linalg.det(m), 1.0, atol=1e-12)
    np.testing.assert_array_equal(quat.to_matrix(-q), m)


@settings(deadline=None)
@given(quat_stacks())
def test_to_matrix_from_matrix_round_trip(q: np.ndarray) -> None:
    back = quat.from_matrix(quat.to_matrix(q))
    assert back.shape == q.shape
    assert same_rotation(back, q, 1e-12)
    assert np.all(back[..., 3] >= 0.0)
    np.testing.assert_allclose(quat.to_matrix(back), quat.to_matrix(q), atol=1e-12)


@settings(deadline=None)
@given(
    one_quat(),
    vectors(),
    hnp.arrays(np.float64, 3, elements=st.floats(0.05, 20.0)),
)
def test_compose_trs_decompose_matrix_round_trip(
    q: np.ndarray, t: np.ndarray, s: np.ndarray
) -> None:
    m = quat.compose_trs(t, q, s)
    t2, q2, s2 = quat.decompose_matrix(m)
    np.testing.assert_allclose(t2, t, atol=1e-12)
    np.testing.assert_allclose(s2, s, rtol=1e-10)
    assert same_rotation(q2, q, 1e-10)
    assert same_rotation(quat.rotation_of(m[None, None])[0, 0], q, 1e-10)


def test_rotation_of_degenerate_and_non_finite_matrices() -> None:
    flat = quat.compose_trs(np.zeros(3), quat.from_euler([0, 30, 0]), np.array([1.0, 0.0, 1.0]))
    assert same_rotation(quat.rotation_of(flat), quat.from_euler([0, 30, 0]), 1e-9)
    np.testing.assert_array_equal(quat.rotation_of(np.zeros((4, 4))), quat.IDENTITY)
    np.testing.assert_array_equal(quat.rotation_of(np.full((4, 4), np.nan)), quat.IDENTITY)


# --- interpolation ---------------------------------------------------------------------------


@settings(deadline=None)
@given(two_stacks())
def test_slerp_endpoints_and_unit_norm(ab: tuple[np.ndarray, np.ndarray]) -> None:
    a, b = ab
    np.testing.assert_allclose(quat.slerp(a, b, 0.0), a, atol=1e-9)
    assert same_rotation(quat.slerp(a, b, 1.0), b, 1e-9)
    for w in (0.25, 0.5, 0.8):
        got = quat.slerp(a, b, w)
        np.testing.assert_allclose(np.linalg.norm(got, axis=-1), 1.0, atol=1e-9)
        # constant speed: the angle from a is w times the whole angle
        np.testing.assert_allclose(quat.angle(got, a), w * quat.angle(a, b), atol=1e-6)


@settings(deadline=None)
@given(two_stacks(), st.data())
def test_slerp_with_per_row_weights_equals_rowwise(
    ab: tuple[np.ndarray, np.ndarray], data: st.DataObject
) -> None:
    a, b = ab
    w = data.draw(hnp.arrays(np.float64, a.shape[:-1], elements=st.floats(0.0, 1.0)))
    got = quat.slerp(a, b, w)
    for ra, rb, rw, out in zip(rows(a), rows(b), w.reshape(-1), rows(got), strict=True):
        np.testing.assert_allclose(out, quat.slerp(ra, rb, float(rw)), atol=TOL)


@pytest.mark.parametrize("w", [0.0, 0.3, 0.5, 1.0])
def test_slerp_of_antipodal_quaternions_stays_put(w: float) -> None:
    a = quat.from_euler([20, 40, 60])
    got = quat.slerp(a, -a, w)  # -a is the same rotation: no motion at all
    np.testing.assert_allclose(got, a, atol=1e-9)


def test_slerp_a_half_turn_apart_goes_towards_plus_b() -> None:
    a, b = quat.IDENTITY.copy(), np.array([1.0, 0.0, 0.0, 0.0])  # dot = 0
    half = math.sqrt(0.5)
    np.testing.assert_allclose(quat.slerp(a, b, 0.5), [half, 0.0, 0.0, half], atol=1e-12)
    np.testing.assert_allclose(quat.nlerp(a, b, 0.5), [half, 0.0, 0.0, half], atol=1e-12)


@settings(deadline=None)
@given(two_stacks(), st.floats(0.0, 1.0))
def test_slerp_tuple_agrees_with_slerp(ab: tuple[np.ndarray, np.ndarray], w: float) -> None:
    a, b = rows(ab[0])[0], rows(ab[1])[0]
    got = np.array(quat.slerp_tuple(quat.as_tuple(a), quat.as_tuple(b), w))
    assert same_rotation(got, quat.slerp(a, b, w), 1e-6)
    assert abs(np.linalg.norm(got) - 1.0) < 1e-12


# --- stacked calls equal row-by-row calls ------------------------------------------------------


@settings(deadline=None, max_examples=40)  # each example checks 12 functions row by row
@given(two_stacks(), st.floats(0.0, 1.0))
def test_stacked_calls_equal_rowwise_calls(ab: tuple[np.ndarray, np.ndarray], w: float) -> None:
    a, b = ab
    n = rows(a).shape[0]
    unary = (quat.conj, quat.normalize, quat.yaw, quat.to_matrix, quat.log)
    for f in unary:
        stacked = f(a).reshape(n, -1)
        for row, out in zip(rows(a), stacked, strict=True):
            np.testing.assert_allclose(out, f(row).reshape(-1), atol=TOL, err_msg=f.__name__)
    binary = (
        quat.mul,
        quat.dot,
        quat.align,
        lambda x, y: quat.slerp(x, y, w),
        lambda x, y: quat.nlerp(x, y, w),
        lambda x, y: quat.power(x, w),
    )
    for g in binary:
        stacked = np.asarray(g(a, b)).reshape(n, -1)
        for ra, rb, out in zip(rows(a), rows(b), stacked, strict=True):
            np.testing.assert_allclose(out, np.reshape(g(ra, rb), -1), atol=TOL)
    # arccos near 0 turns a one-ulp difference of the dot product into ~1e-8 rad
    stacked = quat.angle(a, b).reshape(n)
    for ra, rb, out in zip(rows(a), rows(b), stacked, strict=True):
        np.testing.assert_allclose(out, quat.angle(ra, rb), atol=1e-7)
    r = quat.log(a)
    assert r.shape == (*a.shape[:-1], 3)
    np.testing.assert_allclose(rows(quat.exp(r)), [quat.exp(x) for x in rows(r, 3)], atol=TOL)


def test_zero_length_rows_normalise_to_the_identity() -> None:
    q = np.zeros((2, 3, 4))
    q[0, 1] = (0.0, 3.0, 0.0, 4.0)
    got = quat.normalize(q)
    np.testing.assert_allclose(got[0, 1], [0.0, 0.6, 0.0, 0.8])
    np.testing.assert_array_equal(got[1], np.broadcast_to(quat.IDENTITY, (3, 4)))
    np.testing.assert_array_equal(quat.normalize(np.zeros(4)), quat.IDENTITY)
    np.testing.assert_array_equal(
        quat.exp(np.zeros((2, 2, 3))), np.broadcast_to(quat.IDENTITY, (2, 2, 4))
    )
    np.testing.assert_array_equal(quat.log(quat.identity(3)), np.zeros((3, 3)))
    np.testing.assert_array_equal(quat.to_matrix(np.zeros((1, 4))), np.eye(3)[None])


@settings(deadline=None)
@given(quat_stacks())
def test_make_continuous_keeps_rotations_and_one_hemisphere(q: np.ndarray) -> None:
    out = quat.make_continuous(q)
    assert same_rotation(out, q, 1e-15)
    if q.shape[0] > 1:
        assert np.all(np.sum(out[1:] * out[:-1], axis=-1) >= 0.0)
    np.testing.assert_array_equal(out[0], q[0])


# --- the tuple twins -------------------------------------------------------------------------


@settings(deadline=None)
@given(one_quat(), one_quat(), vectors())
def test_tuple_functions_equal_their_array_twins(
    a: np.ndarray, b: np.ndarray, v: np.ndarray
) -> None:
    ta, tb, tv = quat.as_tuple(a), quat.as_tuple(b), (float(v[0]), float(v[1]), float(v[2]))
    # the same arithmetic: bit for bit
    np.testing.assert_array_equal(quat.mul_tuple(ta, tb), quat.mul(a, b))
    np.testing.assert_array_equal(quat.conj_tuple(ta), quat.conj(a))
    np.testing.assert_array_equal(quat.rotate_tuple(ta, tv), quat.rotate(a, v))
    np.testing.assert_array_equal(quat.rotate_inv_tuple(ta, tv), quat.rotate(quat.conj(a), v))
    np.testing.assert_allclose(quat.forward_tuple(ta), quat.to_matrix(a)[:, 2], atol=1e-15)
    np.testing.assert_allclose(
        quat.forward_tuple(ta), quat.rotate(a, np.array([0.0, 0.0, 1.0])), atol=1e-12
    )


@settings(deadline=None)
@given(vectors(), vectors())
def test_arc_turns_a_onto_b(a: np.ndarray, b: np.ndarray) -> None:
    na, nb = np.linalg.norm(a), np.linalg.norm(b)
    a = a / na if na > 1e-3 else np.array([1.0, 0.0, 0.0])
    b = b / nb if nb > 1e-3 else np.array([0.0, 1.0, 0.0])
    # within ~4e-5 rad of opposite the vectors count as opposite (a half turn, see below)
    atol = 1e-9 if float(np.dot(a, b)) > -0.999 else 1e-4
    ta, tb = (float(a[0]), float(a[1]), float(a[2])), (float(b[0]), float(b[1]), float(b[2]))
    for q in (quat.arc(a, b), np.array(quat.arc_tuple(ta, tb))):
        assert abs(np.linalg.norm(q) - 1.0) < 1e-12
        np.testing.assert_allclose(quat.rotate(q, a), b, atol=atol)


@pytest.mark.parametrize("a", [(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, -1.0), (0.6, 0.0, 0.8)])
def test_arc_between_opposite_vectors_is_a_half_turn(a: tuple[float, float, float]) -> None:
    va = np.array(a)
    for q in (quat.arc(va, -va), np.array(quat.arc_tuple(a, (-a[0], -a[1], -a[2])))):
        assert q[3] == pytest.approx(0.0, abs=1e-12)  # a half turn
        assert abs(float(np.dot(q[:3], va))) < 1e-12  # about an axis perpendicular to a
        np.testing.assert_allclose(quat.rotate(q, va), -va, atol=1e-12)


def test_arc_of_equal_vectors_is_the_identity() -> None:
    v = np.array([0.0, 0.6, 0.8])
    np.testing.assert_allclose(quat.arc(v, v), quat.IDENTITY, atol=1e-15)


# --- yaw -------------------------------------------------------------------------------------


@settings(deadline=None)
@given(st.floats(-10.0, 10.0), vectors())
def test_from_yaw_and_rotate_y_agree_with_scipy(angle: float, v: np.ndarray) -> None:
    oracle = Rotation.from_euler("y", angle)
    q = quat.from_yaw(angle)
    assert same_rotation(q, oracle.as_quat(), 1e-12)
    np.testing.assert_allclose(quat.from_yaw(np.array([[angle]]))[0, 0], q, atol=1e-15)
    np.testing.assert_allclose(quat.rotate_y(angle, v), oracle.apply(v), atol=1e-10)
    np.testing.assert_allclose(quat.yaw(q), q, atol=1e-12)


def test_yaw_of_a_half_turn_about_a_horizontal_axis_is_the_identity() -> None:
    np.testing.assert_array_equal(quat.yaw(np.array([1.0, 0.0, 0.0, 0.0])), quat.IDENTITY)
