"""The :class:`Sequence` motion: children one after another, optionally cross-faded.

Constructor keywords (XML attributes map onto them)
---------------------------------------------------
``Sequence(children, blend=0.0, *, name=None)``
    ``children``: at least one motion; ``blend``: seconds (>= 0).  With ``blend > 0`` each
    junction cross-fades over ``b = min(blend, d_i / 2, d_{i+1} / 2)`` with the smoothstep
    weight and the next child starts ``b`` seconds before the previous one ends; so the
    duration is ``Σ d_i − Σ b`` (``Σ d − (n − 1)·blend`` when every child lasts at least
    ``2·blend``).  Both sides of a junction play live (:func:`woz_app.motion.ops.crossfade`),
    so a Sequence is random access when its children are.  An unbounded child ends the
    sequence (later children never play).  Child durations are re-read at each restart
    (random durations re-drawn by an enclosing ``Loop``).

Timeline of ``Sequence([a, b], blend=0.2)`` with ``d_a = 1``, ``d_b = 0.5``::

    t    0 ........ 0.8 ... 1.0 ........ 1.3
    a    |==========|~~~~~~~|                 (a plays 0..1)
    b               |~~~~~~~|===========|     (b plays 0.8..1.3)
    out  a          fade a→b             b    duration 1.3
"""

from __future__ import annotations

import math
from bisect import bisect_right
from collections.abc import Sequence as SequenceT

from woz_app.motion import ops
from woz_app.motion.base import Motion, adopt_all
from woz_app.motion.errors import MotionError
from woz_app.motion.pose import Pose

__all__ = ["Sequence"]


class Sequence(Motion):
    """Children in order with cross-faded junctions (see the module docstring)."""

    def __init__(
        self, children: SequenceT[Motion], blend: float = 0.0, *, name: str | None = None
    ) -> None:
        if not children:
            raise MotionError("Sequence: needs at least one child motion")
        for c in children:
            if not isinstance(c, Motion):
                raise MotionError(f"Sequence: {c!r} is not a motion")
        if not (math.isfinite(blend) and blend >= 0.0):
            raise MotionError(f"Sequence: blend must be >= 0 seconds, got {blend}")
        self.blend = float(blend)
        self.name = name
        self._children: tuple[Motion, ...]
        self._children, self.layout = adopt_all(children)
        self._schedule()

    def _schedule(self) -> None:
        """Compute each child's start time and each junction's blend from the durations."""
        starts = [0.0]
        blends: list[float] = []
        kids = self._children
        self._n_active = len(kids)
        for i in range(len(kids) - 1):
            d, d_next = kids[i].duration, kids[i + 1].duration
            if not math.isfinite(d):
                self._n_active = i + 1
                break
            b = min(self.blend, 0.5 * d, 0.5 * d_next)
            blends.append(b)
            starts.append(starts[-1] + d - b)
        self._starts = starts
        self._blends = blends
        last = kids[self._n_active - 1].duration
        self._duration = starts[-1] + last

    def on_restart(self) -> None:
        """Re-plan: the children's durations may have been re-drawn."""
        self._schedule()

    @property
    def children(self) -> SequenceT[Motion]:
        """The children in playing order."""
        return self._children

    @property
    def duration(self) -> float:
        """``Σ d_i − Σ b_junction`` (``inf`` with an unbounded child)."""
        return self._duration

    @property
    def starts(self) -> tuple[float, ...]:
        """Start time of each playing child, seconds."""
        return tuple(self._starts)

    def _index(self, t: float) -> int:
        return max(0, bisect_right(self._starts, t) - 1)

    def sample(self, t: float) -> Pose:
        """Return the active child's pose, cross-faded near junctions."""
        starts = self._starts
        i = self._index(t)
        kids = self._children
        pose = kids[i].sample(t - starts[i])
        if i > 0:
            b = self._blends[i - 1]
            tau = t - starts[i]
            if b > 0.0 and tau < b:
                prev = kids[i - 1].sample(t - starts[i - 1])
                return ops.crossfade(prev, pose, ops.smoothstep(tau / b))
        return pose

    def child_time(self, child: Motion, t: float) -> float:
        """Time relative to the child's own start (the first occurrence)."""
        for c, s in zip(self._children, self._starts, strict=False):
            if c is child:
                return t - s
        return t
