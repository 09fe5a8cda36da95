"""The :class:`Loop` motion: repeats its child, with an optional smoothed wrap.

Constructor keywords (XML attributes map onto them)
---------------------------------------------------
``Loop(m, count=None, smooth=0.0, *, accumulate_root=False, name=None)``
    ``count``: number of cycles (``None``: forever, duration inf); ``smooth``: seconds of
    cross-fade at each wrap (0: a hard wrap).  Cycle ``k + 1`` starts ``s = min(smooth,
    d / 2)`` seconds before cycle ``k`` ends, so the period is ``d − s`` and a counted loop
    lasts ``count·d − (count − 1)·s``.  ``accumulate_root``: each cycle starts from the root
    position and heading where the previous one ended (walking loops).

Two modes, chosen at construction:

* **random access** (the child is random access, has fixed duration, no ``accumulate_root``):
  ``g(t mod period)``, and a smoothed wrap cross-fades the previous cycle's live tail into
  the new cycle (like a ``Sequence`` of copies);
* **live** (otherwise: random parameters, choices, inputs below): at each wrap the child is
  restarted, so its random parameters are re-drawn, and the wrap cross-fades with a
  :class:`~woz_app.motion.transition.Fade`.  Time must move forward.

A child of duration 0 (a static pose) holds; an unbounded child plays once.
"""

from __future__ import annotations

import math

from woz_app.motion import ops
from woz_app.motion.base import Motion
from woz_app.motion.errors import MotionError
from woz_app.motion.pose import Pose
from woz_app.motion.transition import MIN_PERIOD, Switcher

__all__ = ["Loop"]


class Loop(Switcher):
    """Repeats its child (see the module docstring)."""

    def __init__(
        self,
        m: Motion,
        count: int | None = None,
        smooth: float = 0.0,
        *,
        accumulate_root: bool = False,
        name: str | None = None,
    ) -> None:
        if count is not None and (isinstance(count, bool) or int(count) != count or count < 1):
            raise MotionError(f"Loop: count must be a positive whole number, got {count!r}")
        if not (math.isfinite(smooth) and smooth >= 0.0):
            raise MotionError(f"Loop: smooth must be >= 0 seconds, got {smooth}")
        super().__init__([m], smooth, accumulate_root=accumulate_root, name=name)
        self.count = None if count is None else int(count)
        self.smooth = self.blend
        self._k = 0
        self._pure = m.random_access and not accumulate_root

    @property
    def child(self) -> Motion:
        """The repeated motion."""
        return self._slots[0]

    @property
    def cycle(self) -> int:
        """Index of the current cycle (live mode; 0-based)."""
        return self._k

    @property
    def random_access(self) -> bool:
        """True in random-access mode (see the module docstring)."""
        return self._pure

    def _shape(self) -> tuple[float, float]:
        """Return the child's duration and the period (both seconds)."""
        d = self.child.duration
        s = min(self.smooth, 0.5 * d)
        return d, max(d - s, MIN_PERIOD)

    @property
    def duration(self) -> float:
        """``count·d − (count − 1)·s``, or ``inf`` without a count or for an unbounded child."""
        d, period = self._shape()
        if self.count is None or not math.isfinite(d):
            return math.inf
        return (self.count - 1) * period + d

    # ------------------------------------------------------------------ live mode hooks
    def next_index(self) -> int | None:
        """Wrap onto the same child until the count is used up."""
        if self.count is not None and self._k >= self.count - 1:
            return None
        return 0

    def _switched(self, index: int) -> None:
        self._k += 1

    def on_restart(self) -> None:
        """Back to cycle 0."""
        super().on_restart()
        self._k = 0

    def child_time(self, child: Motion, t: float) -> float:
        """Time within the current cycle."""
        if self._pure:
            d, period = self._shape()
            if not math.isfinite(d):
                return t
            return _phase(t, self._cycle_of(t, period), period)
        return super().child_time(child, t)

    def _cycle_of(self, t: float, period: float) -> int:
        # a tolerance of 1e-9 cycles keeps t = k·period in cycle k despite rounding
        k = max(0, math.floor(t / period + 1e-9))
        if self.count is not None:
            k = min(k, self.count - 1)
        return k

    # ------------------------------------------------------------------ sampling
    def sample(self, t: float) -> Pose:
        """Return the pose at ``t`` (see the module docstring for the two modes)."""
        if self._plan is not None:
            return self._plan.sample_one(t)
        if not self._pure:
            return super().sample(t)
        d, period = self._shape()
        child = self.child
        if not math.isfinite(d):
            return child.sample(t)
        k = self._cycle_of(t, period)
        tau = _phase(t, k, period)
        pose = child.sample(tau)
        s = d - period
        if k > 0 and s > 0.0 and tau < s:
            prev = child.sample(tau + period)
            return ops.crossfade(prev, pose, ops.smoothstep(tau / s))
        return pose


def _phase(t: float, cycle: int, period: float) -> float:
    """Time within ``cycle``, snapped to a 1 ns grid.

    ``t - k·period`` carries rounding error that differs between cycles (0.6 − 0.55 and
    1.7 − 3·0.55 differ in the 16th digit); snapping makes every cycle sample the child at the
    same time, so a step key exactly on the phase is seen identically in every cycle.
    """
    return max(0.0, round(t - cycle * period, 9))
