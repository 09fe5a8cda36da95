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
    if a.ndim == 1 and b.ndim == 1:
        return mul(a[None], b[None])[0]
    a2 = np.broadcast_to(a, np.broadcast_shapes(a.shape, b.shape))
    b2 = np.broadcast_to(b, a2.shape)
    out: FloatArray = np.matmul(a2[:, _IDX] * _SIGN, b2[:, :, None])[:, :, 0]
    return out


def conj(q: FloatArray) -> FloatArray:
    """Conjugate (the inverse of a unit quaternion)."""
    out: FloatArray = q * _CONJ
    return out


def dot(a: FloatArray, b: FloatArray) -> FloatArray:
    """Row-wise 4D dot products ``(n,)``."""
    if a.ndim == 1:
        return np.asarray(np.dot(a, b))
    out: FloatArray = np.einsum("ij,ij->i", a, b)
    return out


def normalize(q: FloatArray) -> FloatArray:
    """Scale each row to unit length (a zero row becomes the identity)."""
    if q.ndim == 1:
        return normalize(q[None])[0]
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
        return log(q[None])[0]
    w = q[:, 3]
    v = np.where((w < 0)[:, None], -q[:, :3], q[:, :3])
    aw = np.abs(w)
    s = np.sqrt(np.einsum("ij,ij->i", v, v))
    half = np.arctan2(s, aw)
    # angle / sin(half) = 2 * half / s, with the limit 2 / aw as s -> 0
    small = s < 1e-8
    k = np.where(small, 2.0 / np.maximum(aw, _EPS), 2.0 * half / np.where(small, 1.0, s))
    out: FloatArray = v * k[:, None]
    return out


def exp(r: FloatArray) -> FloatArray:
    """Unit quaternions from rotation vectors ``(n, 3)``."""
    if r.ndim == 1:
        return exp(r[None])[0]
    theta = np.sqrt(np.einsum("ij,ij->i", r, r))
    half = 0.5 * theta
    small = theta < 1e-8
    # sin(half) / theta, with the limit 0.5 - theta^2 / 48
    k = np.where(small, 0.5 - theta * theta / 48.0, np.sin(half) / np.where(small, 1.0, theta))
    out = np.empty((r.shape[0], 4))
    out[:, :3] = r * k[:, None]
    out[:, 3] = np.cos(half)
    return out


def power(q: FloatArray, s: float | FloatArray) -> FloatArray:
    """``q`` raised to the power ``s``: the same axis, the angle scaled by ``s``."""
    if q.ndim == 1:
        return power(q[None], s)[0]
    r = log(q)
    if np.ndim(s) == 0:
        return exp(r * float(s))  # type: ignore[arg-type]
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
        return slerp(a[None], b[None], w)[0]
    d = np.einsum("ij,ij->i", a, b)
    neg = d < 0
    d = np.abs(d)
    theta = np.arccos(np.minimum(d, 1.0))
    st = np.sin(theta)
    small = st < 1e-6
    st_safe = np.where(small, 1.0, st)
    wa = np.asarray(w, dtype=np.float64)
    w0 = np.where(small, 1.0 - wa, np.sin((1.0 - wa) * theta) / st_safe)
    w1 = np.where(small, wa, np.sin(wa * theta) / st_safe)
    w1 = np.where(neg, -w1, w1)
    out: FloatArray = a * w0[:, None] + b * w1[:, None]
    if small.any():
        out = normalize(out)
    return out


def nlerp(a: FloatArray, b: FloatArray, w: float | FloatArray) -> FloatArray:
    """Normalised linear interpolation on the shorter arc (cheaper than :func:`slerp`)."""
    if a.ndim == 1:
        return nlerp(a[None], b[None], w)[0]
    d = np.einsum("ij,ij->i", a, b)
    wa = np.asarray(w, dtype=np.float64)
    w1 = np.where(d < 0, -wa, wa)
    r = a * (1.0 - wa if wa.ndim == 0 else (1.0 - wa)[:, None]) + b * w1[:, None]
    return normalize(r)


def yaw(q: FloatArray) -> FloatArray:
    """The heading part of ``q``: the rotation about +Y closest to it (``(4,)`` or ``(n, 4)``)."""
    if q.ndim == 1:
        return yaw(q[None])[0]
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
