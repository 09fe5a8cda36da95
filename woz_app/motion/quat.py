"""The one module of quaternion, rotation and small-matrix maths (``(x, y, z, w)`` order).

Arrays: every array function takes float64 quaternions of shape ``(4,)``, ``(n, 4)`` or any
stack ``(..., 4)`` and returns the same leading shape; vectors are ``(..., 3)`` and matrices
``(..., 3, 3)`` or ``(..., 4, 4)``.  A stacked call gives the same values as the row-by-row
calls (to rounding: the ``(4,)`` fast paths use scalar arithmetic).  Functions never modify
their inputs.  The hot paths are plain numpy (a few microseconds for 55 joints);
:mod:`scipy.spatial.transform` is used only where speed does not matter (Euler angles,
matrix → quaternion).

Tuples: the ``*_tuple`` functions do the same maths on plain ``(x, y, z, w)`` / ``(x, y, z)``
float tuples in pure Python (about 0.5 µs a call, where a numpy call on a ``(4,)`` array costs
several): they serve per-frame loops over a few joints (the gaze, look-at and node-constraint
solvers).

Conventions: ``mul(a, b)`` is the Hamilton product ``a·b`` (apply ``b`` first, then ``a``);
``rotate(q, v)`` is ``q·v·q⁻¹``; ``to_matrix(q) @ v`` equals ``rotate(q, v)``; ``log`` returns
rotation vectors (axis × angle, radians, angle in ``[0, π]``); ``exp`` is its inverse;
``power(q, s)`` scales the rotation angle by ``s``.  Angles are radians unless a name says
degrees.  Inputs are assumed unit length where a docstring says "unit"; nothing renormalises
them silently.
"""

from __future__ import annotations

import math
from typing import Any, Final

import numpy as np
import numpy.typing as npt
from scipy.spatial.transform import Rotation

from woz_app.motion.arrays import FloatArray

__all__ = [
    "IDENTITY",
    "QuatTuple",
    "VecTuple",
    "align",
    "angle",
    "arc",
    "arc_tuple",
    "as_tuple",
    "compose_trs",
    "conj",
    "conj_tuple",
    "decompose_matrix",
    "dot",
    "exp",
    "forward_tuple",
    "from_euler",
    "from_matrix",
    "from_yaw",
    "identity",
    "log",
    "make_continuous",
    "mul",
    "mul_tuple",
    "nlerp",
    "normalize",
    "power",
    "rotate",
    "rotate_inv_tuple",
    "rotate_tuple",
    "rotate_y",
    "rotation_of",
    "slerp",
    "slerp_tuple",
    "to_euler",
    "to_matrix",
    "yaw",
]

QuatTuple = tuple[float, float, float, float]
"""A quaternion ``(x, y, z, w)`` as plain floats."""
VecTuple = tuple[float, float, float]
"""A vector ``(x, y, z)`` as plain floats."""

# mul(a, b)_i = sum_j _SIGN[i, j] * a[_IDX[i, j]] * b[j]   (xyzw Hamilton product)
_IDX: Final = np.array([[3, 2, 1, 0], [2, 3, 0, 1], [1, 0, 3, 2], [0, 1, 2, 3]])
_SIGN: Final = np.array(
    [[1.0, -1.0, 1.0, 1.0], [1.0, 1.0, -1.0, 1.0], [-1.0, 1.0, 1.0, 1.0], [-1.0, -1.0, -1.0, 1.0]]
)
IDENTITY: Final = np.array([0.0, 0.0, 0.0, 1.0])
"""The identity quaternion ``(0, 0, 0, 1)``; do not modify."""
IDENTITY.setflags(write=False)
_CONJ: Final = np.array([-1.0, -1.0, -1.0, 1.0])
_EPS: Final = 1e-9

# to_matrix: the nine products (xx, yy, zz, xy, xz, yz, wx, wy, wz) of each row, times
# _MATRIX (entries 0, ±2: exact), plus 1 on the diagonal, are the nine matrix entries
# 1 − 2(yy + zz), 2(xy − wz), ... in the same rounding as the written-out formula (one matrix
# product instead of nine small array operations: ~3x faster for a few dozen joints).
_PROD_A: Final = np.array([0, 1, 2, 0, 0, 1, 3, 3, 3])
_PROD_B: Final = np.array([0, 1, 2, 1, 2, 2, 0, 1, 2])
# entry of the (row-major) matrix → its two (product index, coefficient) terms
_TERMS: Final = (
    ((1, -2.0), (2, -2.0)),  # m00 = 1 − 2(yy + zz)
    ((3, 2.0), (8, -2.0)),  # m01 = 2(xy − wz)
    ((4, 2.0), (7, 2.0)),  # m02 = 2(xz + wy)
    ((3, 2.0), (8, 2.0)),  # m10 = 2(xy + wz)
    ((0, -2.0), (2, -2.0)),  # m11 = 1 − 2(xx + zz)
    ((5, 2.0), (6, -2.0)),  # m12 = 2(yz − wx)
    ((4, 2.0), (7, -2.0)),  # m20 = 2(xz − wy)
    ((5, 2.0), (6, 2.0)),  # m21 = 2(yz + wx)
    ((0, -2.0), (1, -2.0)),  # m22 = 1 − 2(xx + yy)
)


def _coefficients() -> FloatArray:
    """``(9, 9)``: the nine products of a row times this are the matrix entries less ``I``."""
    m = np.zeros((9, 9))
    for entry, terms in enumerate(_TERMS):
        for product, coefficient in terms:
            m[product, entry] = coefficient
    m.setflags(write=False)
    return m


_MATRIX: Final = _coefficients()
_EYE_ROW: Final = np.eye(3).reshape(9)  # (adding 0.0 elsewhere only turns -0.0 into 0.0)


def _stacked(q: FloatArray, width: int = 4) -> FloatArray:
    """``q`` viewed as rows ``(k, width)`` (a copy only where the layout needs one)."""
    return q.reshape(-1, width)


# --- arrays -----------------------------------------------------------------------------------


def identity(n: int) -> FloatArray:
    """Return ``n`` identity quaternions.

    Parameters
    ----------
    n
        How many rows (``0`` gives an empty ``(0, 4)`` array).

    Returns
    -------
    ndarray
        ``(n, 4)`` rows ``(0, 0, 0, 1)``.
    """
    out = np.zeros((n, 4))
    out[:, 3] = 1.0
    return out


def mul(a: FloatArray, b: FloatArray) -> FloatArray:
    """Hamilton products ``a·b`` (apply ``b`` first, then ``a``).

    Parameters
    ----------
    a, b
        Quaternions ``(..., 4)`` whose leading shapes broadcast (``(4,)`` with ``(n, 4)``,
        ``(n, 1, 4)`` with ``(m, 4)``, ...).  Need not be unit length.

    Returns
    -------
    ndarray
        ``(..., 4)``, the broadcast shape; ``(4,)`` for two ``(4,)`` inputs (a scalar path,
        equal to :func:`mul_tuple`).
    """
    if a.ndim == 2 and b.ndim == 2 and a.shape == b.shape:
        if len(a) >= _COLUMNS_FROM:
            return _mul_columns(a, b)
        out: FloatArray = np.matmul(a[:, _IDX] * _SIGN, b[:, :, None])[:, :, 0]
        return out
    if a.ndim == 1 and b.ndim == 1:
        return np.array(mul_tuple(a.tolist(), b.tolist()))
    shape = np.broadcast_shapes(a.shape, b.shape)
    a2 = _stacked(np.broadcast_to(a, shape))
    b2 = _stacked(np.broadcast_to(b, shape))
    res: FloatArray = np.matmul(a2[:, _IDX] * _SIGN, b2[:, :, None])[:, :, 0]
    return res.reshape(shape)


_COLUMNS_FROM = 512
"""Rows from which :func:`mul` works column by column (many tiny matrix products cost more)."""


def _mul_columns(a: FloatArray, b: FloatArray) -> FloatArray:
    """:func:`mul` of ``(n, 4)`` arrays by components, in :func:`mul_tuple`'s order."""
    ax, ay, az, aw = a[:, 0], a[:, 1], a[:, 2], a[:, 3]
    bx, by, bz, bw = b[:, 0], b[:, 1], b[:, 2], b[:, 3]
    out = np.empty(a.shape)
    out[:, 0] = aw * bx + ax * bw + ay * bz - az * by
    out[:, 1] = aw * by - ax * bz + ay * bw + az * bx
    out[:, 2] = aw * bz + ax * by - ay * bx + az * bw
    out[:, 3] = aw * bw - ax * bx - ay * by - az * bz
    return out


def conj(q: FloatArray) -> FloatArray:
    """Return the conjugates ``(-x, -y, -z, w)``: the inverses of unit quaternions.

    ``q`` is any stack ``(..., 4)``; the result, a new array, has its shape (for a non-unit
    ``q`` it is the inverse times ``|q|²``; a zero row stays zero).
    """
    out: FloatArray = q * _CONJ
    return out


def dot(a: FloatArray, b: FloatArray) -> FloatArray:
    """Row-wise 4D dot products.

    Parameters
    ----------
    a, b
        Quaternions ``(..., 4)`` whose leading shapes broadcast.

    Returns
    -------
    ndarray
        ``(...,)``; a 0-d array for two ``(4,)`` inputs.
    """
    if a.ndim == 2 and b.ndim == 2:
        out: FloatArray = np.vecdot(a, b)
        return out
    res: FloatArray = np.asarray(np.sum(a * b, axis=-1))
    return res


def normalize(q: FloatArray) -> FloatArray:
    """Scale each row to unit length.

    Parameters
    ----------
    q
        Quaternions ``(..., 4)``.

    Returns
    -------
    ndarray
        ``(..., 4)`` unit rows; a row shorter than 1e-9 (zero-length) becomes the identity.
    """
    if q.ndim != 2:
        one: FloatArray = normalize(_stacked(q)).reshape(q.shape)
        return one
    n = np.sqrt(np.vecdot(q, q))
    bad = n < _EPS
    if bad.any():
        q = q.copy()
        q[bad] = (0.0, 0.0, 0.0, 1.0)
        n = np.where(bad, 1.0, n)
    out: FloatArray = q / n[:, None]
    return out


def align(q: FloatArray, ref: FloatArray) -> FloatArray:
    """``q`` with rows negated where needed so that ``dot(q, ref) >= 0`` (same rotations).

    Parameters
    ----------
    q, ref
        Quaternions ``(..., 4)`` whose leading shapes broadcast to ``q``'s.

    Returns
    -------
    ndarray
        ``(..., 4)``; a row with ``dot = 0`` (a half turn apart) is kept as it is.
    """
    d = dot(q, ref)
    if q.ndim == 1:
        return -q if float(d) < 0 else q
    out: FloatArray = np.where((d < 0)[..., None], -q, q)
    return out


def make_continuous(q: FloatArray) -> FloatArray:
    """Flip signs along axis 0 so that consecutive quaternions lie in one hemisphere.

    Parameters
    ----------
    q
        ``(n, 4)`` unit quaternions over time, or ``(n, ..., 4)``: per channel.

    Returns
    -------
    ndarray
        A copy (the same rotations) with ``dot(q[i], q[i-1]) >= 0`` for every ``i``; the
        first row is kept as it is; fewer than two rows come back unchanged.
    """
    out = np.array(q, dtype=np.float64, copy=True)
    if out.shape[0] < 2:
        return out
    dots = np.sum(out[1:] * out[:-1], axis=-1)
    flips = np.cumsum(dots < 0, axis=0) % 2 == 1
    out[1:][flips] *= -1.0
    return out


def log(q: FloatArray) -> FloatArray:
    """Rotation vectors of unit quaternions.

    Parameters
    ----------
    q
        Unit quaternions ``(..., 4)``; ``q`` and ``-q`` give the same result.

    Returns
    -------
    ndarray
        ``(..., 3)``: axis × angle in radians, angle in ``[0, π]``; the identity gives zeros.
    """
    if q.ndim != 2:
        one: FloatArray = log(_stacked(q)).reshape((*q.shape[:-1], 3))
        return one
    w = q[:, 3]
    v = q[:, :3] * np.copysign(1.0, w)[:, None]
    s = np.sqrt(np.vecdot(v, v))
    # angle / |v| = 2·atan2(|v|, |w|) / |v|; the floor only matters for |v| = 0 (then v = 0)
    k = 2.0 * np.arctan2(s, np.abs(w)) / np.maximum(s, 1e-300)
    out: FloatArray = v * k[:, None]
    return out


def exp(r: FloatArray) -> FloatArray:
    """Return the unit quaternions of rotation vectors (the inverse of :func:`log`).

    Parameters
    ----------
    r
        Rotation vectors ``(..., 3)`` (axis × angle, radians, any length).

    Returns
    -------
    ndarray
        ``(..., 4)`` unit quaternions (``w >= 0`` for angles up to π); zeros give the identity.
    """
    if r.ndim != 2:
        one: FloatArray = exp(_stacked(r, 3)).reshape((*r.shape[:-1], 4))
        return one
    theta = np.sqrt(np.vecdot(r, r))
    half = 0.5 * theta
    # sin(θ/2) / θ; the floor only matters for θ = 0 (then r = 0)
    k = np.sin(half) / np.maximum(theta, 1e-300)
    out = np.empty((r.shape[0], 4))
    out[:, :3] = r * k[:, None]
    out[:, 3] = np.cos(half)
    return out


def power(q: FloatArray, s: float | FloatArray) -> FloatArray:
    """``q`` raised to the power ``s``: the same axis, the angle scaled by ``s``.

    Parameters
    ----------
    q
        Unit quaternions ``(..., 4)``.
    s
        A scalar or ``(...,)`` exponents (``0`` gives the identity, ``1`` the shorter-arc
        form of ``q``, negative values the inverse direction).

    Returns
    -------
    ndarray
        ``(..., 4)`` unit quaternions.
    """
    if q.ndim != 2:
        ss = s if np.ndim(s) == 0 else np.broadcast_to(s, q.shape[:-1]).reshape(-1)
        one: FloatArray = power(_stacked(q), ss).reshape(q.shape)
        return one
    r = log(q)
    if np.ndim(s) == 0:
        return exp(r * float(s))
    return exp(r * np.asarray(s, dtype=np.float64)[:, None])


def angle(a: FloatArray, b: FloatArray) -> FloatArray:
    """Rotation angles between unit quaternions.

    Parameters
    ----------
    a, b
        Unit quaternions ``(..., 4)`` whose leading shapes broadcast.

    Returns
    -------
    ndarray
        ``(...,)`` radians in ``[0, π]`` (the sign of either input does not matter).
    """
    d = np.minimum(np.abs(dot(a, b)), 1.0)
    out: FloatArray = 2.0 * np.arccos(d)
    return out


def slerp(a: FloatArray, b: FloatArray, w: float | FloatArray) -> FloatArray:
    """Spherical interpolation on the shorter arc: ``w = 0`` gives ``a``, ``w = 1`` gives ``±b``.

    Parameters
    ----------
    a, b
        Unit quaternions ``(..., 4)`` of one shape (or ``(4,)`` each).
    w
        A scalar or ``(...,)`` weights; values outside ``[0, 1]`` extrapolate along the arc.

    Returns
    -------
    ndarray
        ``(..., 4)`` unit quaternions (to rounding; not renormalised).  The arc is taken
        through the hemisphere of ``a`` (``b`` is negated where ``dot(a, b) < 0``), so
        antipodal inputs ``b = -a`` (the same rotation) give ``a`` for every ``w``, and
        nearly equal rows reduce to linear interpolation without a branch.  Rotations a
        half turn apart (``dot`` exactly 0: both arcs are equally short) go towards ``+b``.
    """
    if a.ndim != 2:
        ww = w if np.ndim(w) == 0 else np.broadcast_to(w, a.shape[:-1]).reshape(-1)
        one: FloatArray = slerp(_stacked(a), _stacked(b), ww).reshape(a.shape)
        return one
    d = np.vecdot(a, b)
    sign = np.copysign(1.0, d)
    # θ is kept >= 1e-9 so that sin(wθ)/sin θ → w for (nearly) equal rows, without a branch
    theta = np.maximum(np.arccos(np.minimum(np.abs(d), 1.0)), 1e-9)
    inv = 1.0 / np.sin(theta)
    wa = np.asarray(w, dtype=np.float64)
    w0 = np.sin((1.0 - wa) * theta) * inv
    w1 = np.sin(wa * theta) * (inv * sign)
    out: FloatArray = a * w0[:, None] + b * w1[:, None]
    return out


def nlerp(a: FloatArray, b: FloatArray, w: float | FloatArray) -> FloatArray:
    """Normalised linear interpolation on the shorter arc (cheaper than :func:`slerp`).

    Parameters
    ----------
    a, b
        Unit quaternions ``(..., 4)`` of one shape (or ``(4,)`` each).
    w
        A scalar or ``(...,)`` weights in ``[0, 1]``.

    Returns
    -------
    ndarray
        ``(..., 4)`` unit quaternions.  ``b`` is negated where ``dot(a, b) < 0``, so
        antipodal inputs ``b = -a`` give ``a``; a blend of zero length (only zero inputs
        make one) gives the identity.
    """
    if a.ndim != 2:
        ww = w if np.ndim(w) == 0 else np.broadcast_to(w, a.shape[:-1]).reshape(-1)
        one: FloatArray = nlerp(_stacked(a), _stacked(b), ww).reshape(a.shape)
        return one
    d = np.vecdot(a, b)
    wa = np.asarray(w, dtype=np.float64)
    w1 = np.where(d < 0, -wa, wa)
    r = a * (1.0 - wa if wa.ndim == 0 else (1.0 - wa)[:, None]) + b * w1[:, None]
    return normalize(r)


def yaw(q: FloatArray) -> FloatArray:
    """Return the heading part of ``q``: the rotation about +Y closest to it.

    Parameters
    ----------
    q
        Unit quaternions ``(..., 4)``.

    Returns
    -------
    ndarray
        ``(..., 4)`` rotations about +Y; where ``q`` has no heading (a half turn about a
        horizontal axis: ``y = w = 0``) the identity.
    """
    if q.ndim != 2:
        one: FloatArray = yaw(_stacked(q)).reshape(q.shape)
        return one
    out = np.zeros_like(q)
    out[:, 1] = q[:, 1]
    out[:, 3] = q[:, 3]
    return normalize(out)


def from_yaw(angle_rad: float | FloatArray) -> FloatArray:
    """Rotations by ``angle_rad`` radians about +Y.

    Parameters
    ----------
    angle_rad
        A float or an array ``(...)`` of angles in radians (any value; a full turn gives
        ``-identity``, the same rotation).

    Returns
    -------
    ndarray
        ``(4,)`` for a float, ``(..., 4)`` for an array: ``(0, sin(a/2), 0, cos(a/2))``.
    """
    if isinstance(angle_rad, float | int):
        half = 0.5 * angle_rad
        return np.array([0.0, math.sin(half), 0.0, math.cos(half)])
    a = np.asarray(angle_rad, dtype=np.float64) * 0.5
    out = np.zeros((*a.shape, 4))
    out[..., 1] = np.sin(a)
    out[..., 3] = np.cos(a)
    return out


def rotate(q: FloatArray, v: FloatArray) -> FloatArray:
    """Rotate vectors by unit quaternions: ``q·v·q⁻¹``.

    Parameters
    ----------
    q
        Unit quaternions ``(..., 4)`` (for other lengths the result is no rotation, and the
        two paths below differ).
    v
        Vectors ``(..., 3)`` (any unit) whose leading shape broadcasts with ``q``'s.

    Returns
    -------
    ndarray
        ``(..., 3)``, the broadcast shape.  Two 1-D inputs take a scalar path (about 1 µs,
        equal to :func:`rotate_tuple`); stacks go through :func:`to_matrix`.
    """
    if q.ndim == 1 and v.ndim == 1:
        return np.array(rotate_tuple(q.tolist(), v.tolist()))
    m = to_matrix(np.asarray(q, dtype=np.float64))
    return np.asarray(np.einsum("...ij,...j->...i", m, v), dtype=np.float64)


def rotate_y(angle_rad: float, v: FloatArray) -> FloatArray:
    """Rotate one vector about +Y by ``angle_rad`` radians (as :func:`from_yaw` would).

    Parameters
    ----------
    angle_rad
        The angle in radians (positive turns +Z towards +X).
    v
        A vector ``(3,)``.

    Returns
    -------
    ndarray
        ``(3,)``; the Y component is kept as it is.
    """
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    out: FloatArray = np.array([c * v[0] + s * v[2], v[1], -s * v[0] + c * v[2]])
    return out


def to_matrix(q: FloatArray) -> FloatArray:
    """Rotation matrices of unit quaternions.

    Parameters
    ----------
    q
        Unit quaternions ``(..., 4)`` (the formula assumes unit length: a non-unit row gives a
        non-orthogonal matrix; a zero row gives the identity matrix).

    Returns
    -------
    ndarray
        ``(..., 3, 3)`` with ``to_matrix(q) @ v == rotate(q, v)``; ``q`` and ``-q`` give the
        same matrix.  One ``(4,)`` row takes a scalar path with the same rounding.
    """
    if q.ndim == 1:
        x, y, z, w = q.tolist()
        return np.array(
            [
                [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
            ]
        )
    rows = _stacked(q)
    m = (rows[:, _PROD_A] * rows[:, _PROD_B]) @ _MATRIX + _EYE_ROW
    return m.reshape((*q.shape[:-1], 3, 3))


def from_matrix(m: npt.ArrayLike) -> FloatArray:
    """Return the unit quaternions of rotation matrices (:func:`to_matrix` inverted, ± sign).

    Parameters
    ----------
    m
        Rotation matrices ``(..., 3, 3)``.  A matrix that is not quite orthogonal is taken to a
        nearby rotation (scipy's method); for scaled, sheared, mirrored, degenerate or
        non-finite matrices use :func:`rotation_of`.

    Returns
    -------
    ndarray
        ``(..., 4)`` unit quaternions with ``w >= 0``.
    """
    arr = np.asarray(m, dtype=np.float64)
    q = Rotation.from_matrix(arr.reshape(-1, 3, 3)).as_quat(canonical=True)
    return np.asarray(q, dtype=np.float64).reshape((*arr.shape[:-2], 4))


def compose_trs(t: FloatArray, r: FloatArray, s: FloatArray) -> FloatArray:
    """Affine matrices ``T · R · S`` (glTF node order).

    Parameters
    ----------
    t
        Translations ``(..., 3)`` (metres).
    r
        Unit rotations ``(..., 4)``.
    s
        Scales ``(..., 3)`` along the local axes (negative and zero values are kept).

    Returns
    -------
    ndarray
        ``(..., 4, 4)`` with last row ``(0, 0, 0, 1)``.
    """
    m = np.zeros((*t.shape[:-1], 4, 4))
    m[..., :3, :3] = to_matrix(r) * s[..., None, :]
    m[..., :3, 3] = t
    m[..., 3, 3] = 1.0
    return m


def rotation_of(m: FloatArray) -> FloatArray:
    """Return the rotation parts of affine matrices.

    Parameters
    ----------
    m
        Affine matrices ``(..., 4, 4)`` (only the upper-left 3×3 block is read).

    Returns
    -------
    ndarray
        ``(..., 4)`` unit quaternions.  Scale is removed by normalising the columns (exact for
        rotation · scale with positive scales; for shear the result is the nearest rotation of
        the normalised columns).  A reflection (negative determinant) is turned into a rotation
        by flipping the X column.  A degenerate matrix (a zero scale flattens it) gives the
        nearest rotation of its non-zero part (the identity for a zero matrix); a non-finite
        one gives the identity.
    """
    a = np.array(m[..., :3, :3], dtype=np.float64)
    finite = np.all(np.isfinite(a), axis=(-2, -1))
    if not np.all(finite):
        a[~finite] = np.eye(3)
    norms = np.linalg.norm(a, axis=-2, keepdims=True)
    a = a / np.where(norms > 1e-12, norms, 1.0)
    det = np.linalg.det(a)
    flip = det < 0
    if np.any(flip):
        a[flip, :, 0] *= -1.0
        det = np.where(flip, -det, det)
    flat = a.reshape(-1, 3, 3)
    degenerate = det.reshape(-1) < 1e-6
    if np.any(degenerate):
        # polar decomposition: U·Vᵀ is the rotation nearest to the flattened matrix
        u, _, vt = np.linalg.svd(flat[degenerate])
        r = u @ vt
        mirrored = np.linalg.det(r) < 0
        u[mirrored, :, -1] *= -1.0
        flat[degenerate] = u @ vt
    q = Rotation.from_matrix(flat).as_quat()
    return np.asarray(q, dtype=np.float64).reshape((*m.shape[:-2], 4))


def decompose_matrix(m: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Split one affine matrix into translation, rotation and scale.

    Parameters
    ----------
    m
        An affine ``(4, 4)`` matrix.

    Returns
    -------
    tuple
        ``(t (3,), q (4,) unit (x, y, z, w), s (3,))`` with ``m ≈ compose_trs(t, q, s)`` for
        matrices without shear.  A negative determinant is carried by a negative X scale; see
        :func:`rotation_of` for degenerate and non-finite matrices.
    """
    t = np.array(m[:3, 3], dtype=np.float64)
    a = np.array(m[:3, :3], dtype=np.float64)
    s = np.linalg.norm(a, axis=0)
    if np.linalg.det(a) < 0:
        s[0] = -s[0]
    q = rotation_of(np.asarray(m, dtype=np.float64))
    return t, q, s


def arc(a: FloatArray, b: FloatArray) -> FloatArray:
    """Return the smallest rotation turning unit vector ``a`` onto unit vector ``b``.

    Parameters
    ----------
    a, b
        Unit vectors ``(3,)``.

    Returns
    -------
    ndarray
        A unit quaternion ``(4,)``; equal vectors give the identity, opposite vectors a half
        turn about an axis perpendicular to ``a`` (``a × X``, or ``a × Y`` where ``a`` is
        along X).
    """
    c = float(np.dot(a, b))
    axis = np.cross(a, b)
    if c < -1.0 + 1e-9:  # opposite: any perpendicular axis
        perp = np.cross(a, [1.0, 0.0, 0.0])
        if float(np.linalg.norm(perp)) < 1e-6:
            perp = np.cross(a, [0.0, 1.0, 0.0])
        perp = perp / np.linalg.norm(perp)
        return np.array([perp[0], perp[1], perp[2], 0.0])
    q = np.array([axis[0], axis[1], axis[2], 1.0 + c])
    out: FloatArray = q / np.linalg.norm(q)
    return out


def from_euler(euler_deg: npt.ArrayLike) -> FloatArray:
    """Quaternions from intrinsic XYZ Euler angles (the file convention).

    Parameters
    ----------
    euler_deg
        Angles ``(3,)`` or ``(n, 3)`` in degrees.

    Returns
    -------
    ndarray
        ``(4,)`` or ``(n, 4)`` unit quaternions.
    """
    arr = np.asarray(euler_deg, dtype=np.float64)
    out: FloatArray = Rotation.from_euler("XYZ", arr, degrees=True).as_quat()
    return out


def to_euler(q: FloatArray) -> FloatArray:
    """Intrinsic XYZ Euler angles (for saving files).

    Parameters
    ----------
    q
        Unit quaternions ``(4,)`` or ``(n, 4)``.

    Returns
    -------
    ndarray
        ``(3,)`` or ``(n, 3)`` degrees; at gimbal lock (Y = ±90°) scipy sets the third angle
        to 0 and warns.
    """
    out: FloatArray = Rotation.from_quat(q).as_euler("XYZ", degrees=True)
    return out


# --- tuples (pure Python, for per-frame loops over a few joints) -------------------------------


def as_tuple(q: FloatArray) -> QuatTuple:
    """Return a ``(4,)`` quaternion array as a :data:`QuatTuple` of floats."""
    return (float(q[0]), float(q[1]), float(q[2]), float(q[3]))


def mul_tuple(a: QuatTuple, b: QuatTuple) -> QuatTuple:
    """Hamilton product ``a·b`` of two tuples (any length-4 sequences of floats).

    Returns
    -------
    tuple
        ``(x, y, z, w)``; the same rounding as :func:`mul` on two ``(4,)`` arrays.
    """
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    )


def conj_tuple(q: QuatTuple) -> QuatTuple:
    """Conjugate ``(-x, -y, -z, w)`` (the inverse of a unit quaternion)."""
    return (-q[0], -q[1], -q[2], q[3])


def rotate_tuple(q: QuatTuple, v: VecTuple) -> VecTuple:
    """Rotate ``v`` by unit quaternion ``q`` (tuples; any length-4 / length-3 sequences).

    Computed as ``v + w·t + u × t`` with ``t = 2·u × v`` (``u`` the vector part); the same
    rounding as :func:`rotate` on two 1-D arrays.
    """
    qx, qy, qz, qw = q
    vx, vy, vz = v
    tx = 2.0 * (qy * vz - qz * vy)
    ty = 2.0 * (qz * vx - qx * vz)
    tz = 2.0 * (qx * vy - qy * vx)
    return (
        vx + qw * tx + (qy * tz - qz * ty),
        vy + qw * ty + (qz * tx - qx * tz),
        vz + qw * tz + (qx * ty - qy * tx),
    )


def rotate_inv_tuple(q: QuatTuple, v: VecTuple) -> VecTuple:
    """Rotate ``v`` by the inverse of unit quaternion ``q`` (tuples)."""
    return rotate_tuple((-q[0], -q[1], -q[2], q[3]), v)


def forward_tuple(q: QuatTuple) -> VecTuple:
    """Where unit quaternion ``q`` turns +Z: the third column of :func:`to_matrix`."""
    x, y, z, w = q
    return (2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y))


def arc_tuple(a: VecTuple, b: VecTuple) -> QuatTuple:
    """Return the smallest rotation turning unit ``a`` onto unit ``b`` (tuples).

    Nearly opposite vectors (``a · b < -0.999``) go through :func:`arc`, which picks a
    perpendicular half-turn axis where they are exactly opposite.
    """
    c = a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    if c < -0.999:
        return as_tuple(arc(np.array(a), np.array(b)))
    x, y, z = a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]
    w = 1.0 + c
    n = math.sqrt(x * x + y * y + z * z + w * w)
    return (x / n, y / n, z / n, w / n)


def slerp_tuple(a: QuatTuple, b: QuatTuple, w: float) -> QuatTuple:
    """Spherical interpolation of unit tuples on the shorter arc.

    Parameters
    ----------
    a, b
        Unit quaternions.
    w
        The weight: ``w <= 0`` returns ``a`` and ``w >= 1`` returns ``b`` as they are.

    Returns
    -------
    tuple
        A unit quaternion in ``a``'s hemisphere (``b`` negated where ``a · b < 0``); nearly
        equal inputs (``|a · b| > 0.9995``) are lerped, and every result is renormalised.
    """
    if w >= 1.0:
        return b
    if w <= 0.0:
        return a
    d = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]
    if d < 0.0:
        b, d = (-b[0], -b[1], -b[2], -b[3]), -d
    out: Any
    if d > 0.9995:
        out = tuple(x + (y - x) * w for x, y in zip(a, b, strict=True))
    else:
        theta = math.acos(min(d, 1.0))
        sa, sb = math.sin((1.0 - w) * theta), math.sin(w * theta)
        out = tuple(x * sa + y * sb for x, y in zip(a, b, strict=True))
    n = math.sqrt(sum(x * x for x in out))
    return (out[0] / n, out[1] / n, out[2] / n, out[3] / n)
