"""Keyframes in a plan: shared key lookups, component-major tables in layout order.

A clip's tracks are sorted into the plan's layout order once and grouped by what they fill
(rotations, morph weights, the root position), their key times and whether they slerp.  Each
group becomes per-segment tables stored **component-major**: the tracks are the last, fastest
axis, so one segment's keys for every track are one contiguous row and the per-frame
arithmetic is a handful of whole-row operations however many tracks there are.

The rows of a step are the characters of a batch, or the ``k`` clips of a blend fused into one
step (:meth:`~woz_app.motion.plan.compiler._Compiler._fused_clips`), or both (``k·B`` rows,
clip-major).  Two table layouts:

* **merged** (every row at the same time: a one-character plan): the rows' tables are joined
  along the track axis, so one lookup picks one contiguous segment row for all of them;
* **stacked** (each row at its own time: a batch): each distinct clip's tables once, picked
  per row by segment.

Per frame a group costs one key lookup (:class:`LookupStep`, shared by every group with the
same key times at the same time register) plus a gather and a slerp or a cubic evaluation.
The arithmetic is the interpreter's (:class:`~woz_app.motion.interp.ClipSampler`), so both
agree to rounding.
"""

from __future__ import annotations

from bisect import bisect_right
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from woz_app.motion.arrays import FloatArray, IndexArray
from woz_app.motion.clip import Track
from woz_app.motion.interp import slerp_tables, slerps, track_part
from woz_app.motion.keyframes import Keyframes
from woz_app.motion.plan.batch import Channels, PoseBatch, neutral_rotations
from woz_app.motion.plan.steps import NotCompilable, Step
from woz_app.motion.pose import ChannelLayout

__all__ = ["MAX_KEY_GROUPS", "KeyframesStep", "LookupStep", "keyframe_groups"]

MAX_KEY_GROUPS = 16
"""A clip whose tracks have more distinct key-time arrays than this is left to the interpreter
(its merged lookup is cheaper there)."""

_ROTATIONS = ("joint", "root_rotation")

SMALL_ANGLE = 0.5
"""Radians; a slerp group whose key-to-key angles are all at most this uses :func:`_small_sin`."""
_POLY_SIN_MIN = 2048
"""Elements from which the polynomial sine beats ``np.sin`` (below, call overhead wins)."""


def _small_sin(x: FloatArray) -> FloatArray:
    """``sin x`` for ``|x| <= 0.5`` by its Taylor polynomial to ``x⁹``.

    The first term left out, ``x¹¹/11!``, is below 1.3e-11 there, so a slerp weight
    ``sin(sθ)/sin θ`` is off by less than 3e-11; with no transcendental call it is about four
    times faster than ``np.sin`` on large batches.
    """
    x2 = x * x
    out: FloatArray = x * (
        1.0 + x2 * (-1.0 / 6.0 + x2 * (1.0 / 120.0 + x2 * (-1.0 / 5040.0 + x2 / 362880.0)))
    )
    return out


class LookupStep(Step):
    """The segment and its parameter for one key-time array.

    One character (a float time): ``(i, s)`` with ``i`` an int and ``s`` a float; a batch:
    ``(idx, s)``, each ``(B,)``.
    """

    __slots__ = ("hi", "inv_h", "inv_h_list", "lo", "src", "starts", "starts_list")

    def __init__(self, src: int, out: int, times: FloatArray) -> None:
        super().__init__(out)
        self.src = src
        self.starts = np.array(times, dtype=np.float64)
        self.lo = float(times[0])
        self.hi = float(times[-1])
        inv_h = np.zeros(len(times))
        inv_h[:-1] = 1.0 / np.diff(times)
        self.inv_h = inv_h
        self.starts_list: list[float] = self.starts.tolist()
        self.inv_h_list: list[float] = inv_h.tolist()

    def run(self, regs: list[Any]) -> None:
        """Clamp the times to the keys, find each segment and the position in it."""
        t = regs[self.src]
        if isinstance(t, float):
            tc = self.lo if t < self.lo else (self.hi if t > self.hi else t)
            i = bisect_right(self.starts_list, tc) - 1
            regs[self.out] = (i, (tc - self.starts_list[i]) * self.inv_h_list[i])
            return
        tc = np.minimum(np.maximum(t, self.lo), self.hi)
        idx = np.searchsorted(self.starts, tc, "right") - 1
        regs[self.out] = (idx, (tc - self.starts[idx]) * self.inv_h[idx])


class _Table:
    """One group's table for every row, merged or stacked (see the module docstring).

    Each row's array is ``(n_keys, ..., C)`` with the ``C`` tracks last.  ``at(i)`` (merged)
    gives ``(..., R·C)``; ``rows(idx)`` (stacked) gives ``(R, ..., C)``.
    """

    __slots__ = ("data", "which")

    def __init__(self, arrays: Sequence[FloatArray], merged: bool) -> None:
        if merged:
            self.data: FloatArray = (
                arrays[0] if len(arrays) == 1 else np.concatenate(arrays, axis=-1)
            )
            self.which: IndexArray | None = None
            return
        unique: list[FloatArray] = []
        which: list[int] = []
        for a in arrays:
            k = next((n for n, u in enumerate(unique) if a is u), None)
            if k is None:
                unique.append(a)
                k = len(unique) - 1
            which.append(k)
        self.data = np.stack(unique)
        self.which = None if len(unique) == 1 else np.array(which, dtype=np.intp)

    def at(self, i: int) -> FloatArray:
        """Segment ``i`` of every row, the rows' tracks side by side."""
        out: FloatArray = self.data[i]
        return out

    def rows(self, idx: IndexArray) -> FloatArray:
        """Segment ``idx[r]`` of row ``r``'s table, for every row."""
        if self.which is None:
            shared: FloatArray = self.data[0, idx]
            return shared
        out: FloatArray = self.data[self.which, idx]
        return out


@dataclass
class _Group:
    """Tracks of one field sharing key times (and slerp-ness), with their tables.

    ``field`` is ``"rot"`` (joint rotations, then the root rotation), ``"morph"`` or
    ``"root_position"``; ``columns`` are the tracks' places in that field.
    """

    field: str
    slerp: bool
    lookup: int
    columns: IndexArray
    width: int
    rows: int
    theta: _Table | None = None
    ends: _Table | None = None
    coeffs: _Table | None = None
    small_angles: bool = False  # every segment turns at most SMALL_ANGLE (see _small_sin)

    def evaluate(self, regs: list[Any]) -> FloatArray:
        """Return the group's values: ``(rows, C, width)``, views where possible."""
        idx, s = regs[self.lookup]
        r, width = self.rows, self.width
        if isinstance(s, float):
            return np.ascontiguousarray(self._merged(idx, s).T).reshape(r, -1, width)
        if self.slerp:
            assert self.theta is not None and self.ends is not None
            th = self.theta.rows(idx)  # (R, C)
            e = self.ends.rows(idx)  # (R, 2, 4, C)
            s2 = s[:, None]
            sin = _small_sin if self.small_angles and th.size >= _POLY_SIN_MIN else np.sin
            q = e[:, 0] * sin((1.0 - s2) * th)[:, None] + e[:, 1] * sin(s2 * th)[:, None]
            out: FloatArray = q.transpose(0, 2, 1)
            return out
        assert self.coeffs is not None
        c = self.coeffs.rows(idx)  # (R, 4, width, C)
        s3 = s[:, None, None]  # Horner over every row's segment: c0 + s(c1 + s(c2 + s c3))
        v = (c[:, 0] + s3 * (c[:, 1] + s3 * (c[:, 2] + s3 * c[:, 3]))).reshape(r, width, -1)
        poly: FloatArray = v.transpose(0, 2, 1)
        return poly

    def _merged(self, i: int, s: float) -> FloatArray:
        """Every row at segment ``i``: ``(width, R·C)``."""
        if self.slerp:
            assert self.theta is not None and self.ends is not None
            th = self.theta.at(i)
            e = self.ends.at(i)
            q: FloatArray = e[0] * np.sin((1.0 - s) * th) + e[1] * np.sin(s * th)
            return q
        assert self.coeffs is not None
        c = self.coeffs.at(i)  # (4, width, R·C)
        pw = np.array([1.0, s, s * s, s * s * s])
        v: FloatArray = (pw @ c.reshape(4, -1)).reshape(self.width, -1)
        return v


def _ordered_tracks(node: Keyframes, layout: ChannelLayout) -> list[tuple[str, str, Track]]:
    """List the clip's tracks: joints and morphs in layout order, then the root."""
    clip = node.clip
    out: list[tuple[str, str, Track]] = [
        ("joint", j, clip.rotations[j])
        for j in sorted(clip.rotations, key=lambda n: layout.joint_index[n])
    ]
    if clip.root_rotation is not None:
        out.append(("root_rotation", "", clip.root_rotation))
    out += [
        ("morph", m, clip.weights[m])
        for m in sorted(clip.weights, key=lambda n: layout.morph_index[n])
    ]
    if clip.root_position is not None:
        out.append(("root_position", "", clip.root_position))
    return out


def _track_shape(kind: str, name: str, track: Track) -> tuple[object, ...]:
    """Summarise what must agree between rows for one track to share a step."""
    return (kind, name, track.times.tobytes(), track.interpolation, track.in_tangents is None)


def _field(kind: str) -> str:
    return "rot" if kind in _ROTATIONS else kind


def keyframe_groups(node: Keyframes) -> int:
    """Count the distinct (field, key times, slerp) groups of the node's tracks."""
    keys = {
        (_field(kind), tr.times.tobytes(), slerps(tr, kind in _ROTATIONS, node.interpolation))
        for kind, _, tr in _ordered_tracks(node, node.layout)
    }
    return len(keys)


def _same_tracks(a: list[tuple[str, str, Track]], b: list[tuple[str, str, Track]]) -> bool:
    """Whether two clips' tracks hold the same keys (so their tables can be shared)."""
    for (_, _, ta), (_, _, tb) in zip(a, b, strict=True):
        if ta is tb:
            continue
        if not np.array_equal(ta.values, tb.values):
            return False
        for x, y in ((ta.in_tangents, tb.in_tangents), (ta.out_tangents, tb.out_tangents)):
            if x is None or y is None:
                if x is not y:
                    return False
            elif not np.array_equal(x, y):
                return False
    return True


def _slerp_tables_cm(keys: list[FloatArray]) -> tuple[FloatArray, FloatArray]:
    """θ ``(n, C)`` and ``[q0, q1] / sin θ`` component-major ``(n, 2, 4, C)``."""
    q0, q1, theta, inv_sin = slerp_tables(keys)  # (n, C, 4), (n, C, 4), (n, C), (n, C)
    ends = np.stack([q0 * inv_sin[..., None], q1 * inv_sin[..., None]], axis=1)  # (n, 2, C, 4)
    return theta, np.ascontiguousarray(ends.transpose(0, 1, 3, 2))


def _coeffs_cm(parts: list[FloatArray]) -> FloatArray:
    """Polynomial coefficients ``(n, 4, width, C)`` from each track's ``(n, 4, width)``."""
    return np.ascontiguousarray(np.stack(parts, axis=-1))


class KeyframesStep(Step):
    """Samples ``Keyframes`` nodes, one per row (see the module docstring).

    Parameters
    ----------
    nodes
        One clip per row; all with the same channels, key times and interpolation.
    layout
        The plan's layout.
    out
        The output register.
    lookup
        Gives the lookup register of a key-time array (shared across the plan).
    merged
        Whether every row is sampled at the same time (a float time register).
    """

    __slots__ = (
        "batch",
        "groups",
        "has_rp",
        "has_rr",
        "j_idx",
        "m_idx",
        "n_joint_tracks",
        "n_joints",
        "n_morphs",
        "n_rot",
        "structure",
    )

    def __init__(
        self,
        nodes: Sequence[Keyframes],
        layout: ChannelLayout,
        out: int,
        lookup: Callable[[FloatArray], int],
        *,
        merged: bool,
    ) -> None:
        super().__init__(out)
        per_node = [_ordered_tracks(n, layout) for n in nodes]
        first = per_node[0]
        shape = [_track_shape(k, n, tr) for k, n, tr in first]
        for other in per_node[1:]:
            if [_track_shape(k, n, tr) for k, n, tr in other] != shape:
                raise NotCompilable("clips with different channels, key times or interpolation")
        if any(n.interpolation is not nodes[0].interpolation for n in nodes):
            raise NotCompilable("clips with different interpolation")
        self.structure = tuple((k, n, hash(tr.times.tobytes())) for k, n, tr in first)
        self.batch = len(nodes)
        self.n_joints = layout.n_joints
        self.n_morphs = layout.n_morphs
        joints = [n for k, n, _ in first if k == "joint"]
        morphs = [n for k, n, _ in first if k == "morph"]
        self.has_rr = any(k == "root_rotation" for k, _, _ in first)
        self.has_rp = any(k == "root_position" for k, _, _ in first)
        self.n_joint_tracks = len(joints)
        self.n_rot = len(joints) + int(self.has_rr)
        j_idx = np.array([layout.joint_index[j] for j in joints], dtype=np.intp)
        m_idx = np.array([layout.morph_index[m] for m in morphs], dtype=np.intp)
        self.j_idx: IndexArray | None = (
            None if np.array_equal(j_idx, np.arange(layout.n_joints)) else j_idx
        )
        self.m_idx: IndexArray | None = (
            None if np.array_equal(m_idx, np.arange(layout.n_morphs)) else m_idx
        )
        self.groups = self._build_groups(nodes, per_node, lookup, merged)

    def _build_groups(
        self,
        nodes: Sequence[Keyframes],
        per_node: list[list[tuple[str, str, Track]]],
        lookup: Callable[[FloatArray], int],
        merged: bool,
    ) -> list[_Group]:
        # each distinct clip's tracks are prepared once; equal clips share one preparation
        parts: list[list[tuple[bool, FloatArray]]] = []
        firsts: list[int] = []
        for row, tracks in enumerate(per_node):
            same = next((r for r in firsts if _same_tracks(tracks, per_node[r])), None)
            if same is not None:
                parts.append(parts[same])
                continue
            firsts.append(row)
            interp = nodes[0].interpolation
            parts.append([track_part(tr, k in _ROTATIONS, interp) for k, _, tr in tracks])
        first = per_node[0]
        place = {"rot": 0, "morph": 0, "root_position": 0}
        order: dict[tuple[str, bytes, bool], list[tuple[int, int]]] = {}
        for k, (kind, _, tr) in enumerate(first):
            field = _field(kind)
            order.setdefault((field, tr.times.tobytes(), parts[0][k][0]), []).append(
                (k, place[field])
            )
            place[field] += 1
        groups: list[_Group] = []
        distinct = {id(p): p for p in parts}
        for (field, _, slerp), members in order.items():
            times = first[members[0][0]][2].times
            width = first[members[0][0]][2].width
            columns = np.array([c for _, c in members], dtype=np.intp)
            group = _Group(field, slerp, lookup(times), columns, width, len(nodes))
            if slerp:
                tables = {
                    key: _slerp_tables_cm([p[k][1] for k, _ in members])
                    for key, p in distinct.items()
                }
                group.theta = _Table([tables[id(p)][0] for p in parts], merged)
                group.small_angles = all(
                    float(tb[0].max()) <= SMALL_ANGLE for tb in tables.values()
                )
                group.ends = _Table([tables[id(p)][1] for p in parts], merged)
            else:
                coeffs = {
                    key: _coeffs_cm([p[k][1] for k, _ in members]) for key, p in distinct.items()
                }
                group.coeffs = _Table([coeffs[id(p)] for p in parts], merged)
            groups.append(group)
        return groups

    def channels(self, layout: ChannelLayout) -> Channels:
        """Return the channels every frame of these clips defines."""
        jm = np.zeros(layout.n_joints, dtype=bool)
        mm = np.zeros(layout.n_morphs, dtype=bool)
        jm[slice(None) if self.j_idx is None else self.j_idx] = True
        mm[slice(None) if self.m_idx is None else self.m_idx] = True
        return Channels.of(jm, mm, self.has_rp, self.has_rr)

    def _field(self, field: str, width: int, values: list[tuple[_Group, FloatArray]]) -> FloatArray:
        """Join a field's groups: ``(rows, n_tracks, width)`` in track order."""
        if len(values) == 1:  # one group holds every track of the field, in order
            return values[0][1]
        n = int(max(int(g.columns.max()) for g, _ in values)) + 1
        out = np.empty((self.batch, n, width))
        for g, v in values:
            out[:, g.columns] = v
        return out

    def run(self, regs: list[Any]) -> None:
        """Evaluate every group, normalise polynomial rotations, place them in layout order."""
        b = self.batch
        by_field: dict[str, list[tuple[_Group, FloatArray]]] = {}
        for g in self.groups:
            v = g.evaluate(regs)
            if g.field == "rot" and not g.slerp:
                v = v / np.sqrt(np.vecdot(v, v))[..., None]
            by_field.setdefault(g.field, []).append((g, v))
        nj = self.n_joint_tracks
        root_rot = None
        rot: FloatArray
        if "rot" in by_field:
            q = self._field("rot", 4, by_field["rot"])
            if self.has_rr:
                root_rot = q[:, nj]
            if self.j_idx is None:
                rot = q[:, :nj] if self.has_rr else q
            else:
                rot = neutral_rotations(b, self.n_joints)
                if nj:
                    rot[:, self.j_idx] = q[:, :nj]
        else:
            rot = neutral_rotations(b, self.n_joints)
        if "morph" in by_field:
            w = self._field("morph", 1, by_field["morph"])[..., 0]
            if self.m_idx is None:
                weights = w
            else:
                weights = np.zeros((b, self.n_morphs))
                weights[:, self.m_idx] = w
        else:
            weights = np.zeros((b, self.n_morphs))
        root_pos = (
            self._field("root_position", 3, by_field["root_position"])[:, 0]
            if ("root_position" in by_field)
            else None
        )
        regs[self.out] = PoseBatch(rot, weights, root_pos, root_rot)
