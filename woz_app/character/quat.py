"""Small vectorised quaternion and transform helpers (``(x, y, z, w)``, scalar last).

Everything works on stacks: a quaternion array has shape ``(..., 4)``, a matrix array
``(..., 4, 4)``.  These are the hot-path helpers of skeleton evaluation; they avoid scipy's
per-call overhead.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from woz_app.motion.arrays import FloatArray, IntArray

__all__ = [
    "FloatArray",
    "IntArray",
    "compose_trs",
    "decompose_matrix",
    "quat_conj",
    "quat_mul",
    "quat_normalize",
    "quat_to_matrix3",
    "rotation_of",
]


def quat_mul(a: FloatArray, b: FloatArray) -> FloatArray:
    """Return the Hamilton products ``a · b`` of two broadcastable quaternion stacks."""
    ax, ay, az, aw = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bx, by, bz, bw = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    return np.stack(
        (
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ),
        axis=-1,
    )


def quat_conj(q: FloatArray) -> FloatArray:
    """Return the conjugates (inverses of unit quaternions)."""
    out = q.copy()
    out[..., :3] *= -1.0
    return out


def quat_normalize(q: FloatArray) -> FloatArray:
    """Return unit quaternions; a zero quaternion becomes the identity."""
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    out = np.where(n > 1e-12, q / np.where(n > 1e-12, n, 1.0), 0.0)
    bad = n[..., 0] <= 1e-12
    if np.any(bad):
        out[bad, 3] = 1.0
    return out


def quat_to_matrix3(q: FloatArray) -> FloatArray:
    """Return the ``(..., 3, 3)`` rotation matrices of unit quaternions ``(..., 4)``."""
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    wx, wy, wz = w * x, w * y, w * z
    m = np.empty((*q.shape[:-1], 3, 3))
    m[..., 0, 0] = 1 - 2 * (yy + zz)
    m[..., 0, 1] = 2 * (xy - wz)
    m[..., 0, 2] = 2 * (xz + wy)
    m[..., 1, 0] = 2 * (xy + wz)
    m[..., 1, 1] = 1 - 2 * (xx + zz)
    m[..., 1, 2] = 2 * (yz - wx)
    m[..., 2, 0] = 2 * (xz - wy)
    m[..., 2, 1] = 2 * (yz + wx)
    m[..., 2, 2] = 1 - 2 * (xx + yy)
    return m


def compose_trs(t: FloatArray, r: FloatArray, s: FloatArray) -> FloatArray:
    """Return the ``(..., 4, 4)`` matrices ``T · R · S`` (glTF node order)."""
    m = np.zeros((*t.shape[:-1], 4, 4))
    m[..., :3, :3] = quat_to_matrix3(r) * s[..., None, :]
    m[..., :3, 3] = t
    m[..., 3, 3] = 1.0
    return m


def rotation_of(m: FloatArray) -> FloatArray:
    """Return the rotation parts ``(..., 4)`` of affine matrices ``(..., 4, 4)``.

    Scale is removed by normalising the columns (exact for rotation · scale with positive
    scales; for shear the result is the nearest rotation of the normalised columns).  A
    reflection (negative determinant) is turned into a rotation by flipping the X column.
    A degenerate matrix (a zero scale flattens it) gives the nearest rotation of its
    non-zero part (the identity for a zero matrix); a non-finite one gives the identity.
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
    """Split an affine ``(4, 4)`` matrix into translation, rotation ``(x, y, z, w)``, scale.

    A negative determinant is carried by a negative X scale.
    """
    t = np.array(m[:3, 3], dtype=np.float64)
    a = np.array(m[:3, :3], dtype=np.float64)
    s = np.linalg.norm(a, axis=0)
    if np.linalg.det(a) < 0:
        s[0] = -s[0]
    q = rotation_of(np.asarray(m, dtype=np.float64))
    return t, q, s
