"""The :class:`MotionGraph` motion: clips joined at low-distance transition points.

Construction (after Kovar et al. and Piavca's motion-graph builder) samples every clip at
``rate`` Hz and compares every frame of every clip with every frame of every clip (itself
included): the distance of frames ``i`` and ``j`` is the RMS, over the joints the clips define,
of the geodesic joint-angle difference (the norm of ``log(qᵢ⁻¹·qⱼ)``), averaged over a window of
``window`` seconds centred on the two frames, in **degrees**.  Local minima of that distance
below ``threshold`` are the transitions (within one clip, pairs closer than ``min_gap``
seconds are not); of minima closer than ``min_gap`` in both times only the best is kept.  A
transition from clip A at time ``s`` to clip B at time ``d`` cross-fades (smoothstep,
``blend`` seconds) from A continuing after ``s`` into B starting at ``d``.

Playing: the graph walks from the start of the first clip.  At each transition point the walk
either continues in the current clip or takes one of the transitions from there:

* ``mode="random"``: uniformly among those options, from the motion's seeded generator;
* ``mode="event"``: it stays in the current clip (taking transitions back into the same clip
  when at the end) until an event names a clip; then it follows the fewest-transition route
  there.

In both modes an event naming a clip (its ``name``) routes the walk there.  With
``accumulate_root`` (default) a clip entered by a transition continues from where the root is
and the way it faces (heading about +Y; the height is the clip's own), so walking clips really
travel.  At a clip's end
with no transition to take, the walk cross-fades into the start of a clip (the routed one, or in
random mode a random one, in event mode the same one).  Only one cross-fade runs at a time
(no transition point is used within ``blend`` s of entering a clip), so the work per sample is
bounded: at most two clip samples and one cross-fade.  Duration: ``inf``.  Stateful: time must
move forward; sampling earlier than the last sample restarts the walk.

Constructor keywords (XML attributes map onto them)
---------------------------------------------------
``MotionGraph(clips, *, threshold=10.0, blend=0.3, mode="random", window=0.2, rate=20.0,
min_gap=0.5, accumulate_root=True, joint_weights=None, transitions=None, layout=None,
name=None)``
    ``clips``: named motions (finite durations ≥ ``blend``) or ClipData; ``threshold``: degrees;
    ``blend``, ``window``, ``min_gap``: seconds; ``rate``: Hz; ``joint_weights``: joint name →
    weight in the distance (default 1 each); ``transitions``: precomputed
    :func:`find_transitions` of the same clips (copies of one graph share the analysis).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import ClassVar, Literal

import numpy as np
import numpy.typing as npt
from scipy.ndimage import minimum_filter

from woz_app.motion import ops, quat
from woz_app.motion.arrays import IntArray
from woz_app.motion.base import Motion, adopt_all
from woz_app.motion.clip import ClipData
from woz_app.motion.errors import MotionError
from woz_app.motion.keyframes import Keyframes
from woz_app.motion.pca import sample_frames
from woz_app.motion.pose import BoolArray, ChannelLayout, FloatArray, Pose

__all__ = ["MotionGraph", "Transition", "find_transitions"]

GraphMode = Literal["random", "event"]


@dataclass(frozen=True)
class Transition:
    """A transition from ``source`` clip at ``source_time`` to ``target`` at ``target_time``.

    Attributes
    ----------
    source, target
        Clip indices.
    source_time, target_time
        Seconds in each clip.
    distance
        The windowed pose distance in degrees (RMS joint angle).
    """

    source: int
    source_time: float
    target: int
    target_time: float
    distance: float


def _frame_distances(
    ra: FloatArray, rb: FloatArray, joints: npt.NDArray[np.intp], weights: FloatArray
) -> FloatArray:
    """Weighted mean squared joint angle (rad²) between every frame of ``ra`` and ``rb``."""
    out = np.zeros((ra.shape[0], rb.shape[0]))
    for j, w in zip(joints, weights, strict=True):
        dots = np.abs(ra[:, j] @ rb[:, j].T)
        ang = 2.0 * np.arccos(np.clip(dots, 0.0, 1.0))
        out += w * ang * ang
    result: FloatArray = out / max(float(weights.sum()), 1e-12)
    return result


class _Distances:
    """The windowed distances of two clips' frames, computed a band of rows at a time.

    ``rows(w0, w1)`` is rows ``w0:w1`` of the ``(n, m)`` matrix whose entry ``(i, j)`` is the
    mean of the frame distances along the diagonal window of ``2·half + 1`` frames centred on
    ``(i, j)``, ``inf`` where the window is incomplete.  Memory is that of the band.
    """

    def __init__(
        self,
        ra: FloatArray,
        rb: FloatArray,
        joints: npt.NDArray[np.intp],
        weights: FloatArray,
        half: int,
    ) -> None:
        self.ra, self.rb, self.joints, self.weights, self.half = ra, rb, joints, weights, half
        self.n, self.m = ra.shape[0], rb.shape[0]

    def rows(self, w0: int, w1: int) -> FloatArray:
        n, m, half = self.n, self.m, self.half
        out = np.full((w1 - w0, m), np.inf)
        lo, hi = max(w0, half), min(w1, n - half)
        if hi <= lo or m <= 2 * half:
            return out
        d2 = _frame_distances(self.ra[lo - half : hi + half], self.rb, self.joints, self.weights)
        acc = np.zeros((hi - lo, m - 2 * half))
        for k in range(2 * half + 1):
            acc += d2[k : k + hi - lo, k : k + m - 2 * half]
        out[lo - w0 : hi - w0, half : m - half] = acc / (2 * half + 1)
        return out


_BAND_CELLS = 2_000_000
"""Matrix entries computed at once (a band of rows): bounds the memory of the analysis."""


def _minima(
    dist: _Distances,
    limit: float,
    keep: Callable[[IntArray, IntArray], BoolArray],
    band_cells: int = _BAND_CELLS,
) -> tuple[IntArray, FloatArray]:
    """Flat indices ``i·m + j`` (ascending) and values of the local minima ``<= limit``.

    A local minimum is no larger than any of its 8 neighbours (a flat valley: all of it);
    ``keep(i, j)`` filters them, a band of about ``band_cells`` entries at a time, before
    they are stored.
    """
    n, m = dist.n, dist.m
    band = max(1, band_cells // max(m, 1))
    flats: list[IntArray] = []
    values: list[FloatArray] = []
    for r0 in range(0, n, band):
        r1 = min(n, r0 + band)
        w0, w1 = max(0, r0 - 1), min(n, r1 + 1)  # one row either side for the 3×3 minimum
        d = dist.rows(w0, w1)
        core = d[r0 - w0 : r1 - w0]
        low = minimum_filter(d, size=3, mode="nearest")[r0 - w0 : r1 - w0]
        ii, jj = np.nonzero((core == low) & (core <= limit))
        ii = ii.astype(np.int64) + r0
        jj = jj.astype(np.int64)
        ok = keep(ii, jj)
        ii, jj = ii[ok], jj[ok]
        flats.append(ii * m + jj)
        values.append(d[ii - w0, jj])
    return np.concatenate(flats), np.concatenate(values)


def _pair_filter(
    rate: float, blend: float, end_a: float, end_b: float, min_gap: float | None
) -> Callable[[IntArray, IntArray], BoolArray]:
    """Return ``keep(i, j)``: frames a blend fits after, not closer than ``min_gap`` (if given)."""

    def keep(i: IntArray, j: IntArray) -> BoolArray:
        s, t = i / rate, j / rate
        ok: BoolArray = (s + blend <= end_a + 1e-9) & (t + blend <= end_b + 1e-9)
        if min_gap is not None:
            ok &= ~(np.abs(s - t) < min_gap)
        return ok

    return keep


def _gap_frames(min_gap: float, rate: float) -> int:
    """Return the largest frame offset ``k`` with ``k < min_gap · rate`` (``-1``: none)."""
    return math.ceil(min_gap * rate - 1e-9) - 1


def _suppress(order: IntArray, m: int, n: int, gap: int) -> list[int]:
    """Greedy non-minimum suppression: the kept positions of ``order`` (best first).

    ``order`` holds flat indices ``i·m + j`` of candidates, best first.  A candidate is kept
    unless a kept one lies within ``gap`` frames of it in both ``i`` and ``j``.  A boolean
    grid marks the suppressed entries, so each candidate costs O(1): candidates are looked
    up a chunk at a time and only those still free are visited one by one.
    """
    if gap < 0:
        return list(range(order.size))
    suppressed = np.zeros((n, m), dtype=np.bool_)
    flat_view = suppressed.reshape(-1)
    marked = flat_view.data  # a memoryview: fast scalar reads of the grid
    kept: list[int] = []
    chunk = 4096
    for start in range(0, order.size, chunk):
        block = order[start : start + chunk]
        free = np.flatnonzero(~flat_view[block])
        for k, f in zip(free.tolist(), block[free].tolist(), strict=True):
            if marked[f]:
                continue
            i, j = divmod(f, m)
            kept.append(start + k)
            suppressed[max(0, i - gap) : i + gap + 1, max(0, j - gap) : j + gap + 1] = True
    return kept


def find_transitions(
    clips: Sequence[Motion],
    *,
    threshold: float = 10.0,
    window: float = 0.2,
    rate: float = 20.0,
    min_gap: float = 0.5,
    blend: float = 0.3,
    joint_weights: Mapping[str, float] | None = None,
) -> list[Transition]:
    """Return the transitions between ``clips`` (see the module docstring), sorted by source.

    ``joint_weights`` (joint name → weight ≥ 0, default 1 for every joint) weights each joint's
    squared angle in the distance, e.g. more for the hips and spine than for the fingers.

    Of local minima closer than ``min_gap`` (fewer than ``min_gap · rate`` frames) in both
    clip times only the best is kept, greedily from the lowest distance (ties: earlier source
    frame, then earlier target frame); a flat valley gives transitions ``min_gap`` apart.
    Cost: memory of a band of the distance matrix plus the minima, time ``O(F² · joints)``
    for the distances of ``F`` frames and ``O(k log k)`` for ``k`` minima.
    """
    layout, rots, _, jmask, _ = sample_frames(clips, rate)
    joints = np.flatnonzero(jmask)
    weights = np.ones(joints.size)
    if joint_weights is not None:
        for k in range(joints.size):
            weights[k] = float(joint_weights.get(layout.joints[int(joints[k])], 1.0))
        if np.any(weights < 0):
            raise MotionError("MotionGraph: joint weights must be >= 0")
    keep = weights > 0
    joints, weights = joints[keep], weights[keep]
    if joints.size == 0:
        raise MotionError("MotionGraph: the clips define no joint rotations to compare")
    half = max(0, round(window * rate / 2.0))
    limit = math.radians(threshold) ** 2
    gap = _gap_frames(min_gap, rate)
    found: list[Transition] = []
    for a, ra in enumerate(rots):
        for b, rb in enumerate(rots):
            m = rb.shape[0]
            in_pair = _pair_filter(
                rate, blend, clips[a].duration, clips[b].duration, min_gap if a == b else None
            )
            flat, value = _minima(_Distances(ra, rb, joints, weights, half), limit, in_pair)
            best = np.argsort(value, kind="stable")  # ties keep i, then j, ascending
            ordered = flat[best]
            kept = np.asarray(_suppress(ordered, m, ra.shape[0], gap), dtype=np.int64)
            at = ordered[kept]
            degrees = np.degrees(np.sqrt(value[best[kept]]))
            found.extend(
                Transition(a, i / rate, b, j / rate, dist)
                for i, j, dist in zip(
                    (at // m).tolist(), (at % m).tolist(), degrees.tolist(), strict=True
                )
            )
    found.sort(key=lambda tr: (tr.source, tr.source_time, tr.target, tr.target_time))
    return found


_Placement = tuple[FloatArray, FloatArray]
"""``(offset, heading)``: a root path moved by ``p ↦ offset + heading·p``, ``q ↦ heading·q``."""


def _placement(old: Pose, new: Pose) -> _Placement:
    """Return the placement putting ``new``'s root where ``old``'s is, facing its heading.

    The height stays the new clip's own (the offset has no vertical part).
    """
    heading = quat.mul(quat.yaw(old.root_rotation), quat.conj(quat.yaw(new.root_rotation)))
    offset = old.root_position - quat.rotate(heading, new.root_position)
    offset[1] = 0.0
    return offset, heading


def _place(pose: Pose, placement: _Placement | None) -> Pose:
    if placement is None or not pose.has_root:
        return pose
    offset, heading = placement
    rp = pose.defined_root_position
    rr = pose.defined_root_rotation
    return Pose(
        pose.layout,
        pose.rotations,
        pose.joint_mask,
        pose.weights,
        pose.morph_mask,
        None if rp is None else offset + quat.rotate(heading, rp),
        None if rr is None else quat.mul(heading, rr),
    )


class MotionGraph(Motion):
    """Clips joined at transition points, walked at random or by events (module docstring)."""

    uses_rng: ClassVar[bool] = True
    stateful: ClassVar[bool] = True

    def __init__(
        self,
        clips: Sequence[Motion | ClipData],
        *,
        threshold: float = 10.0,
        blend: float = 0.3,
        mode: GraphMode | str = "random",
        window: float = 0.2,
        rate: float = 20.0,
        min_gap: float = 0.5,
        accumulate_root: bool = True,
        joint_weights: Mapping[str, float] | None = None,
        transitions: Sequence[Transition] | None = None,
        layout: ChannelLayout | None = None,
        name: str | None = None,
    ) -> None:
        motions = [c if isinstance(c, Motion) else Keyframes(c) for c in clips]
        if not motions:
            raise MotionError("MotionGraph: needs at least one clip")
        if mode not in ("random", "event"):
            raise MotionError(f"MotionGraph: mode must be 'random' or 'event', got {mode!r}")
        if not blend >= 0 or not threshold > 0 or not rate > 0 or not window >= 0:
            raise MotionError("MotionGraph: blend/window >= 0, threshold and rate > 0 needed")
        for m in motions:
            if not math.isfinite(m.duration) or m.duration < blend:
                raise MotionError(
                    f"MotionGraph: clip {m!r} needs a finite duration of at least blend={blend} s"
                )
        self.name = name
        self.mode: GraphMode = "random" if mode == "random" else "event"
        self.blend = float(blend)
        self.accumulate_root = bool(accumulate_root)
        self.clips: tuple[Motion, ...]
        self.clips, self.layout = adopt_all(motions, layout)
        self.transitions: tuple[Transition, ...] = (
            tuple(transitions)
            if transitions is not None
            else tuple(
                find_transitions(
                    self.clips,
                    threshold=threshold,
                    window=window,
                    rate=rate,
                    min_gap=min_gap,
                    blend=blend,
                    joint_weights=joint_weights,
                )
            )
        )
        self._by_source: list[list[Transition]] = [[] for _ in motions]
        for tr in self.transitions:
            self._by_source[tr.source].append(tr)
        self._points = [self._groups(c) for c in range(len(motions))]
        self._names = {m.name: i for i, m in enumerate(motions) if m.name}
        self._hops = self._routes()
        self.on_restart()

    # ------------------------------------------------------------------ structure
    @property
    def children(self) -> Sequence[Motion]:
        """The clips."""
        return self.clips

    @property
    def duration(self) -> float:
        """Unbounded."""
        return math.inf

    def _routes(self) -> list[list[int]]:
        """``hops[a][b]``: the next clip on a fewest-transition route from a to b (-1: none)."""
        n = len(self.clips)
        succ = [sorted({tr.target for tr in self._by_source[a]}) for a in range(n)]
        hops = [[-1] * n for _ in range(n)]
        for a in range(n):
            first: dict[int, int] = {a: a}
            queue = deque([a])
            while queue:
                c = queue.popleft()
                for nxt in succ[c]:
                    if nxt not in first:
                        first[nxt] = nxt if c == a else first[c]
                        queue.append(nxt)
            for b, via in first.items():
                hops[a][b] = via
        return hops

    # ------------------------------------------------------------------ live state
    def on_restart(self) -> None:
        """Start again at the beginning of the first clip."""
        self._clip = 0
        self._offset = 0.0  # clip time at _entered
        self._entered = 0.0  # graph time the current clip was entered
        self._settled = 0.0  # clip time before which no transition is taken (fade running)
        # (clip, clip time, graph time, root placement) of the clip fading out
        self._fade: tuple[int, float, float, _Placement | None] | None = None
        self._root: _Placement | None = None  # where the current clip's root path is moved
        self._target: int | None = None
        self._last_t = 0.0

    def handle_event(self, event: str, t: float) -> None:
        """Route the walk to the clip an event names."""
        del t
        idx = self._names.get(event)
        if idx is not None and idx != self._clip:
            self._target = idx

    @property
    def current_clip(self) -> int:
        """Index of the clip playing now."""
        return self._clip

    def _next_point(self) -> tuple[float, list[Transition]]:
        """Graph time of the next decision point and the transitions available there."""
        for tr_group_time, group in self._points[self._clip]:
            if tr_group_time > self._offset + 1e-9 and tr_group_time >= self._settled - 1e-9:
                return self._entered + tr_group_time - self._offset, group
        end = self.clips[self._clip].duration
        return self._entered + end - self._offset, []

    def _groups(self, clip: int) -> list[tuple[float, list[Transition]]]:
        groups: list[tuple[float, list[Transition]]] = []
        for tr in self._by_source[clip]:
            if groups and abs(groups[-1][0] - tr.source_time) < 1e-9:
                groups[-1][1].append(tr)
            else:
                groups.append((tr.source_time, [tr]))
        return groups

    def _decide(self, at: float, options: list[Transition]) -> None:
        clip_time = self._offset + at - self._entered
        at_end = clip_time >= self.clips[self._clip].duration - 1e-9
        choice: Transition | None = None
        if self._target is not None:
            via = self._hops[self._clip][self._target]
            toward = [tr for tr in options if tr.target == via]
            if toward:
                choice = toward[0]
            elif at_end:
                self._jump(at, via if via >= 0 else self._target, 0.0)
                return
        elif self.mode == "random":
            count = len(options) + (0 if at_end else 1)
            k = int(self.rng.integers(count)) if count > 1 else 0
            if k < len(options):
                choice = options[k]
            elif at_end:
                self._jump(at, int(self.rng.integers(len(self.clips))), 0.0)
                return
        else:
            same = [tr for tr in options if tr.target == self._clip]
            if at_end:
                choice = same[0] if same else None
                if choice is None:
                    self._jump(at, self._clip, 0.0)
                    return
        if choice is not None:
            self._jump(at, choice.target, choice.target_time)
        else:
            # continue in this clip: advance past this point
            self._offset = clip_time
            self._entered = at

    def _jump(self, at: float, clip: int, clip_time: float) -> None:
        old_time = self._offset + at - self._entered
        old_root = self._root
        if self.accumulate_root:
            old = _place(self.clips[self._clip].sample(old_time), old_root)
            new = self.clips[clip].sample(clip_time)
            if old.has_root and new.has_root:
                self._root = _placement(old, new)
        self._fade = (self._clip, old_time, at, old_root) if self.blend > 0 else None
        self._clip = clip
        self._offset = clip_time
        self._entered = at
        self._settled = clip_time + self.blend
        if self._target == clip:
            self._target = None

    def _advance(self, t: float) -> None:
        if t < self._last_t - 1e-12:
            self.restart()
        self._last_t = t
        for _ in range(10_000):
            when, options = self._next_point()
            if when > t:
                break
            self._decide(when, options)
        if self._fade is not None and t - self._fade[2] >= self.blend:
            self._fade = None

    def sample(self, t: float) -> Pose:
        """Return the pose at graph time ``t`` (advances the walk up to ``t``)."""
        self._advance(t)
        pose = _place(self.clips[self._clip].sample(self._offset + t - self._entered), self._root)
        if self._fade is not None:
            clip, clip_time, started, placement = self._fade
            old = _place(self.clips[clip].sample(clip_time + t - started), placement)
            w = ops.smoothstep((t - started) / self.blend)
            pose = ops.crossfade(old, pose, w)
        return pose
