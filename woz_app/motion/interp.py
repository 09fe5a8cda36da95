"""Piecewise-polynomial evaluation of keyed tracks, vectorised over many tracks at once.

Every track becomes ``n`` segments, one starting at each key (the last one constant), each a
cubic in the segment parameter ``s ∈ [0, 1]``::

    value(s) = c0 + c1·s + c2·s² + c3·s³

* ``step``: ``c0 = p_i``;
* ``linear``: ``c0 = p_i``, ``c1 = p_{i+1} − p_i``;
* ``cubic``: Hermite through the keys with tangents ``m_i`` (value units per second):
  the explicit ones a track carries (glTF CUBICSPLINE) or the automatic Catmull-Rom ones
  ``m_i = (p_{i+1} − p_{i−1}) / (t_{i+1} − t_{i−1})``, zero at the first and last key (the
  clip eases in and out, as in Piavca).

Quaternion tracks are made hemisphere-consistent (each key on the side of the previous one),
evaluated component-wise and normalised (as glTF does for CUBICSPLINE rotations); this passes
through the keys, is C1 and always unit.  ``linear`` quaternion tracks are slerped instead
(:class:`SlerpSampler`).

A :class:`Locator` finds the segment of every track for one time with a single
``searchsorted`` over all tracks' segment starts, each track offset by ``k · span``.
"""

from __future__ import annotations

from bisect import bisect_right
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from woz_app.motion.clip import Interpolation, Track
from woz_app.motion.pose import FloatArray

IndexArray = npt.NDArray[np.intp]

__all__ = ["Locator", "PolySampler", "SlerpSampler", "hemisphere_aligned", "segment_coefficients"]


def hemisphere_aligned(values: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Return quaternion keys with each one on the side of its predecessor, and the signs."""
    q = values.copy()
    signs = np.ones(len(q))
    for i in range(1, len(q)):
        if float(np.dot(q[i], q[i - 1])) < 0.0:
            q[i] = -q[i]
            signs[i] = -1.0
    return q, signs


def segment_coefficients(
    times: FloatArray,
    values: FloatArray,
    interpolation: Interpolation,
    in_tangents: FloatArray | None = None,
    out_tangents: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Polynomial coefficients of a track.

    Parameters
    ----------
    times
        ``(n,)`` strictly increasing key times in seconds.
    values
        ``(n, k)`` key values (quaternions already hemisphere-aligned).
    interpolation
        The track's interpolation.
    in_tangents, out_tangents
        Optional ``(n, k)`` explicit tangents per second (cubic only).

    Returns
    -------
    inv_h, coeffs
        ``(n,)`` reciprocal segment lengths (0 for the last, constant segment) and
        ``(n, k, 4)`` coefficients ``c0..c3``.
    """
    n, k = values.shape
    coeffs = np.zeros((n, k, 4))
    coeffs[:, :, 0] = values
    inv_h = np.zeros(n)
    if n == 1 or interpolation is Interpolation.STEP:
        return inv_h, coeffs
    h = np.diff(times)
    inv_h[:-1] = 1.0 / h
    p0, p1 = values[:-1], values[1:]
    if interpolation is Interpolation.LINEAR:
        coeffs[:-1, :, 1] = p1 - p0
        return inv_h, coeffs
    if in_tangents is not None and out_tangents is not None:
        m_out, m_in = out_tangents[:-1], in_tangents[1:]
    else:
        m = np.zeros_like(values)
        if n > 2:
            m[1:-1] = (values[2:] - values[:-2]) / (times[2:] - times[:-2])[:, None]
        m_out, m_in = m[:-1], m[1:]
    big_m0 = m_out * h[:, None]
    big_m1 = m_in * h[:, None]
    coeffs[:-1, :, 1] = big_m0
    coeffs[:-1, :, 2] = -3.0 * p0 - 2.0 * big_m0 + 3.0 * p1 - big_m1
    coeffs[:-1, :, 3] = 2.0 * p0 + big_m0 - 2.0 * p1 + big_m1
    return inv_h, coeffs


class Locator:
    """Segment lookup for a group of tracks: ``(idx, s)`` for one time.

    Parameters
    ----------
    times
        Key times of each track (``(n_k,)`` each, strictly increasing, non-negative).
    """

    __slots__ = (
        "_base",
        "_first",
        "_lo_hi",
        "_offsets",
        "_shared",
        "hi",
        "lo",
        "n_tracks",
        "starts",
        "starts_off",
    )

    def __init__(self, times: Sequence[FloatArray]) -> None:
        self.n_tracks = len(times)
        span = max((float(t[-1]) for t in times), default=0.0) + 1.0
        self.lo = np.array([float(t[0]) for t in times])
        self.hi = np.array([float(t[-1]) for t in times])
        self.starts = np.concatenate(times) if times else np.zeros(0)
        self._offsets = np.arange(self.n_tracks) * span
        self.starts_off = (
            np.concatenate([t + i * span for i, t in enumerate(times)]) if times else np.zeros(0)
        )
        # tracks keyed at identical times share one search
        first = times[0] if times else None
        self._shared: bool = first is not None and all(
            t.shape == first.shape and np.array_equal(t, first) for t in times
        )
        self._lo_hi = (float(self.lo[0]), float(self.hi[0])) if self._shared else (0.0, 0.0)
        self._first: list[float] = first.tolist() if first is not None else []
        self._base: IndexArray = np.arange(self.n_tracks) * len(self._first)

    def locate(self, t: float) -> tuple[IndexArray, FloatArray | float]:
        """Return the global segment index per track ``(n_tracks,)`` and the local parameter."""
        if self._shared:
            lo, hi = self._lo_hi
            tc = lo if t < lo else (hi if t > hi else t)
            i = bisect_right(self._first, tc) - 1
            return self._base + i, tc - float(self._first[i])
        tcs = np.minimum(np.maximum(t, self.lo), self.hi)
        idx: IndexArray = np.searchsorted(self.starts_off, tcs + self._offsets, "right") - 1
        return idx, tcs - self.starts[idx]


class PolySampler:
    """Evaluates a group of polynomial tracks of one width at one time.

    Parameters
    ----------
    tracks
        Tracks of equal width; quaternion tracks (``normalize=True``) are hemisphere-aligned.
    normalize
        Normalise each result row (quaternions).
    interpolation
        Override every track's interpolation (``None`` keeps each track's own).
    """

    __slots__ = ("_coeffs", "_inv_h", "_loc", "_normalize", "width")

    def __init__(
        self,
        tracks: Sequence[Track],
        *,
        normalize: bool = False,
        interpolation: Interpolation | None = None,
    ) -> None:
        self._normalize = normalize
        self.width = tracks[0].width if tracks else 1
        inv_hs: list[FloatArray] = []
        coeffs: list[FloatArray] = []
        for tr in tracks:
            values, tin, tout = tr.values, tr.in_tangents, tr.out_tangents
            if normalize:
                values, signs = hemisphere_aligned(values)
                if tin is not None and tout is not None:
                    tin, tout = tin * signs[:, None], tout * signs[:, None]
            ih, c = segment_coefficients(
                tr.times, values, interpolation or tr.interpolation, tin, tout
            )
            inv_hs.append(ih)
            coeffs.append(c)
        self._loc = Locator([tr.times for tr in tracks])
        self._inv_h = np.concatenate(inv_hs) if inv_hs else np.zeros(0)
        self._coeffs = np.concatenate(coeffs) if coeffs else np.zeros((0, self.width, 4))

    def __call__(self, t: float) -> FloatArray:
        """Values ``(n_tracks, width)`` at time ``t`` (clamped to each track's key range)."""
        idx, dt = self._loc.locate(t)
        s = (dt * self._inv_h[idx])[:, None]
        c = self._coeffs[idx]
        out: FloatArray = c[:, :, 0] + s * (c[:, :, 1] + s * (c[:, :, 2] + s * c[:, :, 3]))
        if self._normalize:
            out /= np.sqrt(np.einsum("ij,ij->i", out, out))[:, None]
        return out


class SlerpSampler:
    """Evaluates a group of ``linear`` quaternion tracks by shortest-arc slerp."""

    __slots__ = ("_inv_h", "_inv_sin", "_loc", "_q0", "_q1", "_theta")

    def __init__(self, tracks: Sequence[Track]) -> None:
        q0s: list[FloatArray] = []
        q1s: list[FloatArray] = []
        inv_hs: list[FloatArray] = []
        for tr in tracks:
            q, _ = hemisphere_aligned(tr.values)
            q0s.append(q)
            q1s.append(np.concatenate([q[1:], q[-1:]]))
            ih = np.zeros(len(q))
            ih[:-1] = 1.0 / np.diff(tr.times)
            inv_hs.append(ih)
        self._loc = Locator([tr.times for tr in tracks])
        self._q0 = np.concatenate(q0s) if q0s else np.zeros((0, 4))
        self._q1 = np.concatenate(q1s) if q1s else np.zeros((0, 4))
        self._inv_h = np.concatenate(inv_hs) if inv_hs else np.zeros(0)
        d = np.clip(np.einsum("ij,ij->i", self._q0, self._q1), -1.0, 1.0)
        self._theta = np.arccos(d)
        st = np.sin(self._theta)
        self._inv_sin = np.where(st < 1e-6, 0.0, 1.0 / np.where(st < 1e-6, 1.0, st))

    def __call__(self, t: float) -> FloatArray:
        """Unit quaternions ``(n_tracks, 4)`` at time ``t``."""
        idx, dt = self._loc.locate(t)
        s = dt * self._inv_h[idx]
        th = self._theta[idx]
        inv = self._inv_sin[idx]
        lin = inv == 0.0
        w0 = np.where(lin, 1.0 - s, np.sin((1.0 - s) * th) * inv)
        w1 = np.where(lin, s, np.sin(s * th) * inv)
        out: FloatArray = self._q0[idx] * w0[:, None] + self._q1[idx] * w1[:, None]
        if lin.any():
            out /= np.sqrt(np.einsum("ij,ij->i", out, out))[:, None]
        return out
