"""Vectorised unit-quaternion maths on ``(n, 4)`` arrays in ``(x, y, z, w)`` order.

Every function takes and returns float64 arrays; a single quaternion may be passed as ``(4,)``
and comes back as ``(4,)``.  Functions never modify their inputs.  The hot paths are plain
numpy (a few microseconds for 55 joints); :mod:`scipy.spatial.transform` is used only where
speed does not matter (Euler conversion).

Conventions: ``mul(a, b)`` is the Hamilton product ``a·b`` (apply ``b`` first, then ``a``);
``log`` returns rotation vectors (axis × angle, radians, angle in ``[0, π]``); ``exp`` is its
inverse; ``power(q, s)`` scales the rotation angle by ``s``.
"""

from __future__ import annotations

from typing import Final

import numpy as np
import numpy.typing as npt
from scipy.spatial.transform import Rotation

from woz_app.motion.pose import FloatArray

__all__ = [
    "IDENTITY",
    "align",
    "angle",
    "conj",
    "dot",
    "exp",
    "from_euler",
    "identity",
    "log",
    "mul",
    "nlerp",
    "normalize",
    "power",
    "slerp",
    "to_euler",
    "yaw",
]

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


def identity(n: int) -> FloatArray:
    """Return ``(n, 4)`` identity quaternions."""
    out = np.zeros((n, 4))
    out[:, 3] = 1.0
    return out


def mul(a: FloatArray, b: FloatArray) -> FloatArray:
    """Hamilton product ``a·b`` of ``(n, 4)`` (or broadcastable ``(4,)``) quaternions."""
    if a.ndim == 2 and b.ndim == 2 and a.shape == b.shape:
        out: FloatArray = np.matmul(a[:, _IDX] * _SIGN, b[:, :, None])[:, :, 0]
        return out
    if a.ndim == 1 and b.ndim == 1:
        ax, ay, az, aw = a.tolist()
        bx, by, bz, bw = b.tolist()
        return np.array(
            [
                aw * bx + ax * bw + ay * bz - az * by,
                aw * by - ax * bz + ay * bw + az * bx,
                aw * bz + ax * by - ay * bx + az * bw,
                aw * bw - ax * bx - ay * by - az * bz,
            ]
        )
    a2 = np.broadcast_to(a, np.broadcast_shapes(a.shape, b.shape))
    b2 = np.broadcast_to(b, a2.shape)
    res: FloatArray = np.matmul(a2[:, _IDX] * _SIGN, b2[:, :, None])[:, :, 0]
    return res


def conj(q: FloatArray) -> FloatArray:
    """Conjugate (the inverse of a unit quaternion)."""
    out: FloatArray = q * _CONJ
    return out


def dot(a: FloatArray, b: FloatArray) -> FloatArray:
    """Row-wise 4D dot products ``(n,)`` (``a`` and ``b`` broadcast)."""
    if a.ndim == 2 and b.ndim == 2:
        out: FloatArray = np.einsum("ij,ij->i", a, b)
        return out
    res: FloatArray = np.asarray(np.sum(a * b, axis=-1))
    return res


def normalize(q: FloatArray) -> FloatArray:
    """Scale each row to unit length (a zero row becomes the identity)."""
    if q.ndim == 1:
        one: FloatArray = normalize(q[None])[0]
        return one
    n = np.sqrt(np.einsum("ij,ij->i", q, q))
    bad = n < _EPS
    if bad.any():
        q = q.copy()
        q[bad] = (0.0, 0.0, 0.0, 1.0)
        n = np.where(bad, 1.0, n)
    out: FloatArray = q / n[:, None]
    return out


def align(q: FloatArray, ref: FloatArray) -> FloatArray:
    """Return ``q`` with rows negated where needed so that ``dot(q, ref) >= 0``."""
    d = dot(q, ref)
    if q.ndim == 1:
        return -q if float(d) < 0 else q
    out: FloatArray = np.where((d < 0)[:, None], -q, q)
    return out


def log(q: FloatArray) -> FloatArray:
    """Rotation vectors ``(n, 3)`` (axis × angle in radians, angle in ``[0, π]``)."""
    if q.ndim == 1:
        one: FloatArray = log(q[None])[0]
        return one
    w = q[:, 3]
    v = q[:, :3] * np.copysign(1.0, w)[:, None]
    s = np.sqrt(np.einsum("ij,ij->i", v, v))
    # angle / |v| = 2·atan2(|v|, |w|) / |v|; the floor only matters for |v| = 0 (then v = 0)
    k = 2.0 * np.arctan2(s, np.abs(w)) / np.maximum(s, 1e-300)
    out: FloatArray = v * k[:, None]
    return out


def exp(r: FloatArray) -> FloatArray:
    """Return unit quaternions from rotation vectors ``(n, 3)``."""
    if r.ndim == 1:
        one: FloatArray = exp(r[None])[0]
        return one
    theta = np.sqrt(np.einsum("ij,ij->i", r, r))
    half = 0.5 * theta
    # sin(θ/2) / θ; the floor only matters for θ = 0 (then r = 0)
    k = np.sin(half) / np.maximum(theta, 1e-300)
    out = np.empty((r.shape[0], 4))
    out[:, :3] = r * k[:, None]
    out[:, 3] = np.cos(half)
    return out


def power(q: FloatArray, s: float | FloatArray) -> FloatArray:
    """``q`` raised to the power ``s``: the same axis, the angle scaled by ``s``."""
    if q.ndim == 1:
        one: FloatArray = power(q[None], s)[0]
        return one
    r = log(q)
    if np.ndim(s) == 0:
        return exp(r * float(s))
    return exp(r * np.asarray(s, dtype=np.float64)[:, None])


def angle(a: FloatArray, b: FloatArray) -> FloatArray:
    """Rotation angle between ``a`` and ``b`` in radians, ``[0, π]``."""
    d = np.minimum(np.abs(dot(a, b)), 1.0)
    out: FloatArray = 2.0 * np.arccos(d)
    return out


def slerp(a: FloatArray, b: FloatArray, w: float | FloatArray) -> FloatArray:
    """Spherical interpolation on the shorter arc: ``w = 0`` gives ``a``, ``w = 1`` gives ``b``.

    ``w`` is a scalar or ``(n,)``.  Nearly equal rows fall back to normalised lerp.
    """
    if a.ndim == 1:
        one: FloatArray = slerp(a[None], b[None], w)[0]
        return one
    d = np.einsum("ij,ij->i", a, b)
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
    """Normalised linear interpolation on the shorter arc (cheaper than :func:`slerp`)."""
    if a.ndim == 1:
        one: FloatArray = nlerp(a[None], b[None], w)[0]
        return one
    d = np.einsum("ij,ij->i", a, b)
    wa = np.asarray(w, dtype=np.float64)
    w1 = np.where(d < 0, -wa, wa)
    r = a * (1.0 - wa if wa.ndim == 0 else (1.0 - wa)[:, None]) + b * w1[:, None]
    return normalize(r)


def yaw(q: FloatArray) -> FloatArray:
    """Return the heading part of ``q``: the rotation about +Y closest to it."""
    if q.ndim == 1:
        one: FloatArray = yaw(q[None])[0]
        return one
    out = np.zeros_like(q)
    out[:, 1] = q[:, 1]
    out[:, 3] = q[:, 3]
    return normalize(out)


def from_euler(euler_deg: npt.ArrayLike) -> FloatArray:
    """Quaternions from intrinsic XYZ Euler angles in degrees (the file convention)."""
    arr = np.asarray(euler_deg, dtype=np.float64)
    out: FloatArray = Rotation.from_euler("XYZ", arr, degrees=True).as_quat()
    return out


def to_euler(q: FloatArray) -> FloatArray:
    """Intrinsic XYZ Euler angles in degrees (for saving files)."""
    out: FloatArray = Rotation.from_quat(q).as_euler("XYZ", degrees=True)
    return out
