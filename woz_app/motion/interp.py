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
(:class:`ClipSampler`).
"""

from __future__ import annotations

from bisect import bisect_right
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from woz_app.motion.clip import Interpolation, Track
from woz_app.motion.pose import FloatArray

__all__ = [
    "ClipSampler",
    "hemisphere_aligned",
    "segment_coefficients",
    "slerp_tables",
    "slerps",
    "track_part",
]


def hemisphere_aligned(values: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Return quaternion keys with each one on the side of its predecessor, and the signs."""
    signs = np.ones(len(values))
    if len(values) > 1:
        d = np.einsum("ij,ij->i", values[1:], values[:-1])
        signs[1:] = np.cumprod(np.where(d < 0.0, -1.0, 1.0))
    return values * signs[:, None], signs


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


def slerps(track: Track, is_quat: bool, interpolation: Interpolation | None) -> bool:
    """Whether a track is slerped: a ``linear`` rotation track with two or more keys."""
    interp = interpolation or track.interpolation
    return is_quat and interp is Interpolation.LINEAR and len(track.times) > 1


def track_part(
    track: Track, is_quat: bool, interpolation: Interpolation | None
) -> tuple[bool, FloatArray]:
    """Prepare one track for grouped evaluation.

    Returns whether the track is slerped (a ``linear`` rotation track with two or more keys)
    and its part: the hemisphere-aligned ``(n, 4)`` keys for a slerped track, else the
    ``(n, 4, width)`` polynomial coefficients ``c0..c3`` per segment.
    """
    interp = interpolation or track.interpolation
    slerp = slerps(track, is_quat, interpolation)
    values, tin, tout = track.values, track.in_tangents, track.out_tangents
    if is_quat:
        values, signs = hemisphere_aligned(values)
        if tin is not None and tout is not None:
            tin, tout = tin * signs[:, None], tout * signs[:, None]
    if slerp:
        return True, values
    _, c = segment_coefficients(track.times, values, interp, tin, tout)
    return False, c.transpose(0, 2, 1)


def slerp_tables(
    keys: Sequence[FloatArray],
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Per-segment slerp tables of rotation tracks sharing key times.

    ``keys``: each track's hemisphere-aligned ``(n, 4)`` keys.  Returns ``q0``, ``q1``
    (``(n, tracks, 4)``: each segment's start and end key; the last segment is constant),
    ``theta`` (``(n, tracks)`` radians, at least 1e-9 so that ``sin(sθ)/sin θ → s`` for equal
    keys without a branch) and ``1 / sin θ``.
    """
    q0 = np.stack(keys, axis=1)
    q1 = np.concatenate([q0[1:], q0[-1:]])
    d = np.clip(np.einsum("ntj,ntj->nt", q0, q1), -1.0, 1.0)
    theta = np.maximum(np.arccos(d), 1e-9)
    return q0, q1, theta, 1.0 / np.sin(theta)


class _Group:
    """Tracks sharing one key-time array: one ``bisect`` and one small matrix product."""

    __slots__ = ("coeffs", "hi", "inv_h", "inv_sin", "lo", "q0", "q1", "slerp", "starts", "theta")

    def __init__(self, times: FloatArray, slerp: bool) -> None:
        self.starts: list[float] = times.tolist()
        self.lo: float = self.starts[0]
        self.hi: float = self.starts[-1]
        inv_h = np.zeros(len(times))
        inv_h[:-1] = 1.0 / np.diff(times)
        self.inv_h: list[float] = inv_h.tolist()
        self.slerp = slerp
        self.coeffs = np.zeros((len(times), 4, 0))
        self.q0 = self.q1 = np.zeros((len(times), 0, 4))
        self.theta = self.inv_sin = np.zeros((len(times), 0))

    def locate(self, t: float) -> tuple[int, float]:
        tc = self.lo if t < self.lo else (self.hi if t > self.hi else t)
        i = bisect_right(self.starts, tc) - 1
        return i, (tc - self.starts[i]) * self.inv_h[i]


class _MultiGroup:
    """Polynomial tracks of one width with *different* key times: one ``searchsorted``."""

    __slots__ = (
        "coeffs",
        "hi",
        "inv_h",
        "last",
        "lo",
        "offsets",
        "starts",
        "starts_off",
        "width",
    )

    def __init__(self, times: list[FloatArray], coeffs: list[FloatArray], width: int) -> None:
        span = max(float(t[-1]) for t in times) + 1.0
        self.width = width
        self.lo = np.array([float(t[0]) for t in times])
        self.hi = np.array([float(t[-1]) for t in times])
        self.offsets = np.arange(len(times)) * span
        self.starts = np.concatenate(times)
        self.last = np.cumsum([len(t) for t in times]) - 1
        self.starts_off = np.concatenate([t + k * span for k, t in enumerate(times)])
        inv = []
        for t in times:
            ih = np.zeros(len(t))
            ih[:-1] = 1.0 / np.diff(t)
            inv.append(ih)
        self.inv_h = np.concatenate(inv)
        self.coeffs = np.concatenate(coeffs)  # (total keys, 4, width)

    def __call__(self, t: float) -> FloatArray:
        tc = np.minimum(np.maximum(t, self.lo), self.hi)
        idx = np.searchsorted(self.starts_off, tc + self.offsets, "right") - 1
        # the offsets cost a few ulps: correct a key time landed on from the wrong side
        idx -= self.starts[idx] > tc
        nxt = np.minimum(idx + 1, self.last)
        idx = np.where((nxt > idx) & (self.starts[nxt] <= tc), nxt, idx)
        s = (tc - self.starts[idx]) * self.inv_h[idx]
        c = self.coeffs[idx]
        out: FloatArray = c[:, 0] + s[:, None] * (
            c[:, 1] + s[:, None] * (c[:, 2] + s[:, None] * c[:, 3])
        )
        return out.reshape(-1)


class ClipSampler:
    """Evaluates many tracks at one time into one flat vector (track order, components).

    Tracks keyed at identical times form a group evaluated together: a ``bisect`` for the
    segment, then ``[1, s, s², s³] · C`` for polynomial tracks, or a vectorised slerp for
    ``linear`` quaternion tracks.  Cost is independent of the number of keys.

    Parameters
    ----------
    tracks
        The tracks, in output order.
    is_quat
        Per track: whether it holds rotations (hemisphere-aligned; ``linear`` ones slerp).
        Polynomial rotation results are *not* normalised here (the caller normalises rows).
    interpolation
        Override for every track's interpolation (``None`` keeps each track's own).
    """

    def __init__(
        self,
        tracks: Sequence[Track],
        is_quat: Sequence[bool],
        interpolation: Interpolation | None = None,
    ) -> None:
        offsets = np.cumsum([0] + [tr.width for tr in tracks])
        self.size = int(offsets[-1])
        groups: dict[tuple[bytes, bool], tuple[_Group, list[FloatArray], list[int]]] = {}
        for k, (tr, q) in enumerate(zip(tracks, is_quat, strict=True)):
            slerp, part = track_part(tr, q, interpolation)
            key = (tr.times.tobytes(), slerp)
            if key not in groups:
                groups[key] = (_Group(tr.times, slerp), [], [])
            group, parts, positions = groups[key]
            parts.append(part)
            positions.extend(range(int(offsets[k]), int(offsets[k + 1])))
        self._groups: list[tuple[_Group, slice | npt.NDArray[np.intp]]] = []
        self._multi: list[tuple[_MultiGroup, npt.NDArray[np.intp]]] = []
        poly = [k for k, (g, _, _) in groups.items() if not g.slerp]
        if len(poly) > 3:
            # many distinct key-time arrays: merge them per width into vectorised lookups
            by_width: dict[int, tuple[list[FloatArray], list[FloatArray], list[int]]] = {}
            for key in poly:
                group, parts, positions = groups.pop(key)
                times = np.array(group.starts)
                for c in parts:
                    w = c.shape[2]
                    entry = by_width.setdefault(w, ([], [], []))
                    entry[0].append(times)
                    entry[1].append(c)
                entry_pos = positions
                n_done = 0
                for c in parts:
                    w = c.shape[2]
                    by_width[w][2].extend(entry_pos[n_done : n_done + w])
                    n_done += w
            for w, (times_l, coeff_l, pos_l) in by_width.items():
                self._multi.append(
                    (_MultiGroup(times_l, coeff_l, w), np.array(pos_l, dtype=np.intp))
                )
        for group, parts, positions in groups.values():
            if group.slerp:
                group.q0, group.q1, group.theta, group.inv_sin = slerp_tables(parts)
            else:
                group.coeffs = np.ascontiguousarray(np.concatenate(parts, axis=2))
            pos = np.array(positions, dtype=np.intp)
            contiguous = bool(np.all(np.diff(pos) == 1)) if pos.size > 1 else True
            where: slice | npt.NDArray[np.intp] = (
                slice(int(pos[0]), int(pos[-1]) + 1) if contiguous and pos.size else pos
            )
            self._groups.append((group, where))
        self._pw = np.empty(4)

    @property
    def n_groups(self) -> int:
        """Number of distinct key-time groups (each costs one lookup per sample)."""
        return len(self._groups) + len(self._multi)

    def __call__(self, t: float) -> FloatArray:
        """Return the flat ``(size,)`` vector of every track's components at time ``t``."""
        out = np.empty(self.size)
        pw = self._pw
        for g, where in self._groups:
            i, s = g.locate(t)
            if g.slerp:
                th = g.theta[i]
                inv = g.inv_sin[i]
                w0 = np.sin((1.0 - s) * th) * inv
                w1 = np.sin(s * th) * inv
                out[where] = (g.q0[i] * w0[:, None] + g.q1[i] * w1[:, None]).reshape(-1)
            else:
                pw[0] = 1.0
                pw[1] = s
                pw[2] = s * s
                pw[3] = s * s * s
                out[where] = pw @ g.coeffs[i]
        for mg, pos in self._multi:
            out[pos] = mg(t)
        return out
