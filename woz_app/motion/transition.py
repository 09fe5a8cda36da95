"""The one cross-fade mechanism: smoothstep weights, a captured outgoing side, bounded state.

Two flavours share :func:`woz_app.motion.ops.crossfade` and :func:`~woz_app.motion.ops.smoothstep`:

* **Static junctions** (``Sequence``, the random-access ``Loop``) cross-fade two *live* sides:
  the outgoing child keeps playing its tail while the incoming one starts.
* **Dynamic switches** (``Choice``, ``FSM``, ``RandomChoice``, the stateful ``Loop``) use a
  :class:`Fade`: at the switch the owner's current output (including a fade still in
  progress) is captured together with its velocity (from the previous frame's output) and
  extrapolated with a velocity that decays linearly to zero over the window; the
  incoming child is faded in over it with the smoothstep weight.  Position, rotation and
  weight are continuous at both ends, and velocity is too (the smoothstep has zero slope at
  both ends and the source carries the outgoing velocity).  A new switch during a fade
  captures the blended output, so fades **never nest**: an owner holds exactly one
  :class:`Fade` of fixed size however many switches happen (Piavca baked 20 fps of the
  outgoing motion at every switch for the same reason).

:class:`Switcher` is the base of the dynamic owners: one active child, its start time, the
fade, and the previous output.  Its time must only move forward (sampling earlier than the
last sample is clamped to the current child's start).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Final

import numpy as np

from woz_app.motion import ops, quat
from woz_app.motion.base import Motion, adopt, union_layout
from woz_app.motion.errors import MotionError
from woz_app.motion.pose import FloatArray, Pose
from woz_app.motion.transforms import Reposition

__all__ = ["Fade", "Switcher"]

MAX_ANGULAR_SPEED: Final = 20.0
"""rad/s; captured angular velocities are clamped to this (a pop must not fling a joint)."""
MAX_SPEED: Final = 5.0
"""Units per second; captured linear and weight velocities are clamped to this."""
VELOCITY_GAP: Final = 0.25
"""Seconds; a previous output older than this gives no velocity (zero is assumed)."""
VELOCITY_MIN_GAP: Final = 1e-3
"""Seconds; a previous output closer than this gives no velocity either: the difference of two
samples a few ulps apart in time is rounding noise, and divided by that gap it would be a
full-speed spin in a random direction."""
MIN_PERIOD: Final = 1e-3
"""Seconds; the shortest time a child plays before an automatic switch."""


def _clamp_rows(v: FloatArray, limit: float) -> FloatArray:
    n = np.sqrt(np.einsum("ij,ij->i", v, v)) if v.ndim == 2 else np.abs(v)
    over = n > limit
    if not over.any():
        return v
    k = np.where(over, limit / np.where(over, n, 1.0), 1.0)
    out: FloatArray = v * (k[:, None] if v.ndim == 2 else k)
    return out


class Fade:
    """The captured outgoing side of a dynamic cross-fade (fixed-size state)."""

    __slots__ = (
        "_omega",
        "_root_omega",
        "_root_v",
        "_source",
        "_w_hi",
        "_w_lo",
        "_w_v",
        "active",
        "start",
        "window",
    )

    def __init__(self) -> None:
        self.active = False
        self.start = 0.0
        self.window = 0.0
        self._source: Pose | None = None
        self._omega: FloatArray | None = None
        self._w_v: FloatArray | None = None
        self._w_lo: FloatArray | None = None
        self._w_hi: FloatArray | None = None
        self._root_v: FloatArray | None = None
        self._root_omega: FloatArray | None = None

    def capture(
        self,
        t: float,
        source: Pose,
        window: float,
        previous: tuple[float, Pose] | None = None,
    ) -> None:
        """Start a fade at time ``t`` from ``source`` over ``window`` seconds.

        ``previous`` is an earlier output ``(time, pose)`` of the same owner; when it is at
        most :data:`VELOCITY_GAP` old its difference to ``source`` gives the velocity.
        """
        self.active = window > 0.0
        self.start = t
        self.window = window
        self._source = source
        self._omega = self._w_v = self._root_v = self._root_omega = None
        if previous is None or not self.active:
            return
        t0, p0 = previous
        dt = t - t0
        if not (VELOCITY_MIN_GAP <= dt <= VELOCITY_GAP) or p0.layout != source.layout:
            return
        if source.joint_mask.any():
            rel = quat.mul(source.rotations, quat.conj(p0.rotations))
            self._omega = _clamp_rows(quat.log(rel) / dt, MAX_ANGULAR_SPEED)
        if source.morph_mask.any():
            self._w_v = _clamp_rows((source.weights - p0.weights) / dt, MAX_SPEED)
            self._w_lo = np.minimum(source.weights, 0.0)
            self._w_hi = np.maximum(source.weights, 1.0)
        rp, rp0 = source.defined_root_position, p0.defined_root_position
        if rp is not None and rp0 is not None:
            self._root_v = _clamp_rows((rp - rp0)[None] / dt, MAX_SPEED)[0]
        rr, rr0 = source.defined_root_rotation, p0.defined_root_rotation
        if rr is not None and rr0 is not None:
            rel = quat.mul(rr, quat.conj(rr0))
            self._root_omega = _clamp_rows(quat.log(rel)[None] / dt, MAX_ANGULAR_SPEED)[0]

    def source(self, t: float) -> Pose:
        """Return the extrapolated outgoing pose at time ``t`` (the captured one at the start)."""
        src = self._source
        assert src is not None
        tau = min(max(t - self.start, 0.0), self.window)
        g = tau - tau * tau / (2.0 * self.window)  # velocity decays linearly to 0
        if g <= 0.0 or (
            self._omega is None
            and self._w_v is None
            and self._root_v is None
            and self._root_omega is None
        ):
            return src
        rot = src.rotations
        if self._omega is not None:
            rot = quat.mul(quat.exp(self._omega * g), rot)
        w = src.weights
        if self._w_v is not None:
            w = np.clip(w + self._w_v * g, self._w_lo, self._w_hi)
        rp = src.defined_root_position
        if self._root_v is not None and rp is not None:
            rp = rp + self._root_v * g
        rr = src.defined_root_rotation
        if self._root_omega is not None and rr is not None:
            rr = quat.mul(quat.exp(self._root_omega * g), rr)
        return Pose(src.layout, rot, src.joint_mask, w, src.morph_mask, rp, rr)

    def apply(self, t: float, target: Pose) -> Pose:
        """Return the cross-fade from the source into ``target`` at time ``t``.

        Past the window the fade deactivates itself and ``target`` is returned unchanged.
        """
        if not self.active:
            return target
        x = (t - self.start) / self.window
        if x >= 1.0:
            self.active = False
            self._source = None
            return target
        return ops.crossfade(self.source(t), target, ops.smoothstep(x))


class Switcher(Motion):
    """Base of motions that switch between children with a :class:`Fade` (module docstring).

    Parameters
    ----------
    children
        The child motions (aligned on one layout).
    blend
        Fade length in seconds (0: hard switches).  A switch into a child of duration
        ``d > 0`` fades over ``min(blend, d / 2)``; into a static (``d = 0``) or unbounded
        child over ``blend``.  An automatic switch at a child's end starts that long before
        the end.
    accumulate_root
        Wrap each child in :class:`~woz_app.motion.transforms.Reposition` and start it from
        the root position and heading at the switch.
    name
        Motion name.
    """

    stateful = True

    def __init__(
        self,
        children: Sequence[Motion],
        blend: float,
        *,
        accumulate_root: bool = False,
        name: str | None = None,
    ) -> None:
        if not children:
            raise MotionError(f"{type(self).__name__}: needs at least one child motion")
        for c in children:
            if not isinstance(c, Motion):
                raise MotionError(f"{type(self).__name__}: {c!r} is not a motion")
        if not (math.isfinite(blend) and blend >= 0.0):
            raise MotionError(f"{type(self).__name__}: blend must be >= 0 seconds, got {blend}")
        self.name = name
        self.blend = float(blend)
        self.accumulate_root = bool(accumulate_root)
        self.layout = layout = union_layout(children)
        slots: list[Motion] = []
        for c in children:
            kid = adopt(c, layout)  # a private copy when owned elsewhere or moved
            if accumulate_root:
                kid._owned = False  # handed on to the Reposition that wraps it
                kid = adopt(Reposition(kid), layout)
            slots.append(kid)
        self._slots: tuple[Motion, ...] = tuple(slots)
        self._fade = Fade()
        self._index = 0
        self._start = 0.0
        self._end: float | None = None  # cached _end_time(), reset at every switch/restart
        self._last: tuple[float, Pose] | None = None

    # ------------------------------------------------------------------ hooks
    def initial_index(self) -> int:
        """Index of the child active after a restart."""
        return 0

    def next_index(self) -> int | None:
        """Index to switch to when the active child ends (``None``: hold its last pose)."""
        return None

    # ------------------------------------------------------------------ state
    @property
    def children(self) -> Sequence[Motion]:
        """The child motions (wrapped in ``Reposition`` with ``accumulate_root``)."""
        return self._slots

    @property
    def active_index(self) -> int:
        """Index of the active child."""
        return self._index

    @property
    def fading(self) -> bool:
        """Whether a cross-fade is in progress."""
        return self._fade.active

    def on_restart(self) -> None:
        """Back to the initial child at local time 0, no fade."""
        self._index = self.initial_index()
        self._start = 0.0
        self._end = None
        self._fade.active = False
        self._last = None

    def child_time(self, child: Motion, t: float) -> float:
        """Map to the active child's time since its start; others get the owner's time."""
        return t - self._start if child is self._slots[self._index] else t

    def _window(self, incoming: Motion) -> float:
        d = incoming.duration
        return min(self.blend, 0.5 * d) if math.isfinite(d) and d > 0.0 else self.blend

    def _end_time(self) -> float:
        """When the active child's automatic switch starts (``inf`` if never).

        Children of zero or unbounded duration never end (a static pose holds).
        """
        d = self._slots[self._index].duration
        if not (math.isfinite(d) and d > 0.0):
            return math.inf
        nxt = self.next_index()
        if nxt is None:
            return math.inf
        lead = min(self.blend, 0.5 * d, self._window(self._slots[nxt]))
        return self._start + max(d - lead, MIN_PERIOD)

    def _compose(self, t: float) -> Pose:
        tau = t - self._start
        out = self._slots[self._index].sample(tau if tau > 0.0 else 0.0)
        if self._fade.active:
            out = self._fade.apply(t, out)
        return out

    def switch(self, t: float, index: int) -> None:
        """Cross-fade into child ``index`` from its start at time ``t`` (restarting it)."""
        if self._last is not None and t < self._last[0]:
            t = self._last[0]
        src = self._compose(t)
        previous = self._last
        self._index = index
        self._start = t
        child = self._slots[index]
        child.restart()
        if isinstance(child, Reposition):
            child.start_from(src)
        window = self._window(child)
        if window > 0.0:
            self._fade.capture(t, src, window, previous)
        else:
            self._fade.active = False
        self._last = (t, src)
        self._switched(index)
        self._end = None

    def _switched(self, index: int) -> None:
        """React to a switch into ``index`` (hook)."""

    def sample(self, t: float) -> Pose:
        """Return the output at ``t``, performing the automatic switches due by then."""
        end = self._end
        if end is None:
            end = self._end = self._end_time()
        guard = 0
        while t >= end and guard < 10_000:
            nxt = self.next_index()
            assert nxt is not None
            self.switch(end, nxt)
            end = self._end = self._end_time()
            guard += 1
        out = self._compose(t)
        if self._last is None or t > self._last[0]:
            self._last = (t, out)
        return out
