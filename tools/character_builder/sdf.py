"""Signed distance fields for modelling the bundled character.

Every shape is a function ``(n, 3) points (metres) -> (n,) signed distance`` (negative inside).
Smooth unions (polynomial smooth-min) join body parts without seams; the surfaces are then meshed
by :mod:`tools.character_builder.mesher`.  Distances after smooth operations are approximate,
which is fine: only the zero level set and its gradient are used.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from woz_app.motion.pose import FloatArray

__all__ = [
    "SDF",
    "box",
    "ellipsoid",
    "intersect",
    "round_cone",
    "smax",
    "smooth_subtract",
    "smooth_union",
    "sphere",
    "subtract",
    "torus",
    "transformed",
    "union",
]

SDF = Callable[[FloatArray], FloatArray]
"""A signed distance function of ``(n, 3)`` points in metres."""


def sphere(centre: npt.ArrayLike, radius: float) -> SDF:
    """Return the exact distance to a sphere."""
    c = np.asarray(centre, dtype=np.float64)

    def f(p: FloatArray) -> FloatArray:
        return np.asarray(np.linalg.norm(p - c, axis=1) - radius)

    return f


def ellipsoid(centre: npt.ArrayLike, radii: npt.ArrayLike) -> SDF:
    """Return an ellipsoid (Quilez's bound ``k0 (k0 - 1) / k1``; exact on the axes)."""
    c = np.asarray(centre, dtype=np.float64)
    r = np.asarray(radii, dtype=np.float64)

    def f(p: FloatArray) -> FloatArray:
        q = p - c
        k0 = np.linalg.norm(q / r, axis=1)
        k1 = np.linalg.norm(q / (r * r), axis=1)
        return np.asarray(k0 * (k0 - 1.0) / np.maximum(k1, 1e-12))

    return f


def box(centre: npt.ArrayLike, half: npt.ArrayLike, rounding: float = 0.0) -> SDF:
    """Return an axis-aligned box with half extents ``half`` and rounded edges."""
    c = np.asarray(centre, dtype=np.float64)
    h = np.asarray(half, dtype=np.float64) - rounding

    def f(p: FloatArray) -> FloatArray:
        q = np.abs(p - c) - h
        outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
        inside = np.minimum(q.max(axis=1), 0.0)
        return np.asarray(outside + inside - rounding)

    return f


def round_cone(a: npt.ArrayLike, b: npt.ArrayLike, ra: float, rb: float) -> SDF:
    """Return the exact distance to a capsule from ``a`` (radius ``ra``) to ``b`` (``rb``)."""
    pa_ = np.asarray(a, dtype=np.float64)
    ba = np.asarray(b, dtype=np.float64) - pa_
    l2 = float(ba @ ba)
    rr = ra - rb
    a2 = l2 - rr * rr
    il2 = 1.0 / l2

    def f(p: FloatArray) -> FloatArray:
        pa = p - pa_
        y = pa @ ba
        z = y - l2
        xv = pa * l2 - np.outer(y, ba)
        x2 = np.einsum("ij,ij->i", xv, xv)
        y2 = y * y * l2
        z2 = z * z * l2
        k = np.sign(rr) * rr * rr * x2
        d_mid = (np.sqrt(np.maximum(x2 * a2 * il2, 0.0)) + y * rr) * il2 - ra
        d_b = np.sqrt(x2 + z2) * il2 - rb
        d_a = np.sqrt(x2 + y2) * il2 - ra
        out = np.where(np.sign(y) * a2 * y2 < k, d_a, d_mid)
        return np.asarray(np.where(np.sign(z) * a2 * z2 > k, d_b, out))

    return f


def _smin(a: FloatArray, b: FloatArray, k: float) -> FloatArray:
    if k <= 0.0:
        return np.minimum(a, b)
    h = np.clip(0.5 + 0.5 * (b - a) / k, 0.0, 1.0)
    return np.asarray(b * (1.0 - h) + a * h - k * h * (1.0 - h))


def smax(a: FloatArray, b: FloatArray, k: float) -> FloatArray:
    """Smooth maximum of two distance arrays (a rounded intersection edge of radius ~k)."""
    return np.asarray(-_smin(-a, -b, k))


def torus(centre: npt.ArrayLike, major: float, minor: float) -> SDF:
    """Return a torus about the Y axis through ``centre``."""
    c = np.asarray(centre, dtype=np.float64)

    def f(p: FloatArray) -> FloatArray:
        q = p - c
        ring = np.sqrt(q[:, 0] ** 2 + q[:, 2] ** 2) - major
        return np.asarray(np.sqrt(ring**2 + q[:, 1] ** 2) - minor)

    return f


def union(*shapes: SDF) -> SDF:
    """Return the hard union of shapes."""

    def f(p: FloatArray) -> FloatArray:
        out = shapes[0](p)
        for s in shapes[1:]:
            out = np.minimum(out, s(p))
        return out

    return f


def smooth_union(k: float, *shapes: SDF) -> SDF:
    """Return the smooth union (blend radius ``k`` metres) of shapes, folded left to right."""

    def f(p: FloatArray) -> FloatArray:
        out = shapes[0](p)
        for s in shapes[1:]:
            out = _smin(out, s(p), k)
        return out

    return f


def intersect(*shapes: SDF) -> SDF:
    """Return the hard intersection of shapes."""

    def f(p: FloatArray) -> FloatArray:
        out = shapes[0](p)
        for s in shapes[1:]:
            out = np.maximum(out, s(p))
        return out

    return f


def subtract(a: SDF, b: SDF) -> SDF:
    """Return ``a`` minus ``b`` (hard)."""

    def f(p: FloatArray) -> FloatArray:
        return np.asarray(np.maximum(a(p), -b(p)))

    return f


def smooth_subtract(k: float, a: SDF, b: SDF) -> SDF:
    """Return ``a`` minus ``b`` with a blend radius ``k`` metres."""

    def f(p: FloatArray) -> FloatArray:
        return np.asarray(-_smin(-a(p), b(p), k))

    return f


def transformed(shape: SDF, origin: npt.ArrayLike, matrix: FloatArray) -> SDF:
    """Return ``shape`` evaluated in a rotated frame: ``shape(matrix.T @ (p - origin))``.

    ``matrix`` is a rotation (its columns are the frame's axes in scene space), so distances
    are preserved.
    """
    o = np.asarray(origin, dtype=np.float64)
    m = np.asarray(matrix, dtype=np.float64)

    def f(p: FloatArray) -> FloatArray:
        return shape((p - o) @ m)

    return f
