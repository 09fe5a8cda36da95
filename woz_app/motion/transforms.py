"""Single-child transforms of time, space and channels.

Time: :class:`TimeScale`, :class:`TimeWarp`, :class:`TimeOffset`, :class:`SubMotion`;
space: :class:`Scale`, :class:`Reposition`; channels: :class:`Mask`.

All are random access when their child (and signal) is, and pass events on at the time the
child is sampled at.  ``Loop`` is in :mod:`woz_app.motion.loop`.

Constructor keywords (XML attributes map onto them)
---------------------------------------------------
``TimeScale(m, factor=1.0, *, name=None)``
    ``m(factor · t)``; ``factor`` > 0 (a Number); duration ``d / factor``.
``TimeWarp(m, h, *, name=None)``
    ``m(h(t))``; ``h`` a signal (or a number: a frozen frame); duration = ``h``'s duration.
``TimeOffset(m, offset=0.0, *, name=None)``
    ``m(t − offset)``; duration ``max(0, d + offset)``; before ``offset`` the first pose holds.
``SubMotion(m, start=0.0, end=None, *, name=None)``
    ``m(start + t)`` for ``t ∈ [0, end − start]``; ``end`` defaults to ``m``'s duration
    (must then be finite); duration ``end − start``.
``Scale(m, factor=1.0, *, name=None)``
    Rotation angles × ``factor`` (quaternion power; joints and root heading), weights and
    root position × ``factor``.
``Mask(m, joints=(), morphs=(), root=False, exclude=False, *, name=None)``
    Without ``exclude`` only the named joints/morphs (and the root when ``root``) survive;
    with ``exclude`` those are dropped and everything else survives.  Dropped channels
    become undefined (they fall through in combinators).
``Reposition(m, position=(0, 0, 0), heading=0.0, *, maintain_up=True, name=None)``
    Moves the child's root trajectory so it starts at ``position`` facing ``heading``
    (degrees about +Y): ``p'(t) = P + R·(p(t) − p(0))``, ``q'(t) = R·q(t)`` with
    ``R = H · yaw(q(0))⁻¹``.  With ``maintain_up`` the height is the child's own.
    :meth:`Reposition.start_from` sets the start from a pose (root accumulation).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

import numpy as np
import numpy.typing as npt

from woz_app.motion import ops, quat
from woz_app.motion.base import Motion, adopt
from woz_app.motion.errors import MotionError
from woz_app.motion.params import Number, Random
from woz_app.motion.pose import BoolArray, ChannelLayout, FloatArray, Pose
from woz_app.motion.signals import Signal, SignalLike, as_signal

__all__ = ["Mask", "Reposition", "Scale", "SubMotion", "TimeOffset", "TimeScale", "TimeWarp"]


class _Filter(Motion):
    """One child; layout and events pass through."""

    def __init__(
        self, child: Motion, name: str | None, layout: ChannelLayout | None = None
    ) -> None:
        if not isinstance(child, Motion):
            raise MotionError(f"{type(self).__name__}: {child!r} is not a motion")
        self.layout = child.layout if layout is None else layout
        self.child = adopt(child, self.layout)  # a private copy when owned or moved
        self.name = name

    @property
    def children(self) -> Sequence[Motion]:
        """The wrapped motion."""
        return (self.child,)


def _positive(cls: str, what: str, value: Number) -> None:
    if isinstance(value, Random):
        if value.mean <= 0:
            raise MotionError(f"{cls}: {what} must be > 0, got {value}")
    elif not float(value) > 0:
        raise MotionError(f"{cls}: {what} must be > 0, got {value}")


class TimeScale(_Filter):
    """Plays the child ``factor`` times faster (see the module docstring)."""

    def __init__(self, m: Motion, factor: Number = 1.0, *, name: str | None = None) -> None:
        super().__init__(m, name)
        _positive("TimeScale", "factor", factor)
        self.factor = self._number("factor", factor)
        self._params_changed()

    def _params_changed(self) -> None:
        self.factor = max(self.factor, 1e-6)

    @property
    def duration(self) -> float:
        """The child's duration divided by the factor."""
        return self.child.duration / self.factor

    def sample(self, t: float) -> Pose:
        """Return ``m(factor · t)``."""
        if self._plan is not None:
            return self._plan.sample_one(t)
        return self.child.sample(t * self.factor)

    def child_time(self, child: Motion, t: float) -> float:
        """Scaled time."""
        return t * self.factor


class TimeWarp(_Filter):
    """Samples the child at ``h(t)`` (see the module docstring)."""

    def __init__(self, m: Motion, h: SignalLike, *, name: str | None = None) -> None:
        super().__init__(m, name)
        self.h: Signal = as_signal(h)

    @property
    def signals(self) -> Sequence[Signal]:
        """The warp signal."""
        return (self.h,)

    @property
    def duration(self) -> float:
        """The warp signal's duration."""
        return self.h.duration

    def sample(self, t: float) -> Pose:
        """Return ``m(h(t))``."""
        return self.child.sample(self.h.value(t))

    def child_time(self, child: Motion, t: float) -> float:
        """Warped time."""
        return self.h.value(t)


class TimeOffset(_Filter):
    """Starts the child ``offset`` seconds later (see the module docstring)."""

    def __init__(self, m: Motion, offset: Number = 0.0, *, name: str | None = None) -> None:
        super().__init__(m, name)
        self.offset = self._number("offset", offset)

    @property
    def duration(self) -> float:
        """The child's duration plus the offset (never negative)."""
        return max(0.0, self.child.duration + self.offset)

    def sample(self, t: float) -> Pose:
        """Return ``m(t − offset)``."""
        if self._plan is not None:
            return self._plan.sample_one(t)
        return self.child.sample(t - self.offset)

    def child_time(self, child: Motion, t: float) -> float:
        """Shifted time."""
        return t - self.offset


class SubMotion(_Filter):
    """The window ``[start, end]`` of the child, re-based to 0 (see the module docstring)."""

    def __init__(
        self,
        m: Motion,
        start: Number = 0.0,
        end: Number | None = None,
        *,
        name: str | None = None,
    ) -> None:
        super().__init__(m, name)
        if end is None and not math.isfinite(m.duration):
            raise MotionError("SubMotion: 'end' is required for an unbounded motion")
        self.start = self._number("start", start)
        self.end = self._number("end", m.duration if end is None else end)
        if not (0.0 <= self.start <= self.end) or not math.isfinite(self.end):
            raise MotionError(
                f"SubMotion: need 0 <= start <= end < inf, got start={self.start} end={self.end}"
            )

    def _params_changed(self) -> None:
        self.start = max(0.0, self.start)
        self.end = max(self.start, self.end)

    @property
    def duration(self) -> float:
        """``end − start``."""
        return self.end - self.start

    def sample(self, t: float) -> Pose:
        """Return ``m(start + t)`` with ``t`` clamped to the window."""
        if self._plan is not None:
            return self._plan.sample_one(t)
        d = self.end - self.start
        tc = 0.0 if t < 0.0 else (d if t > d else t)
        return self.child.sample(self.start + tc)

    def child_time(self, child: Motion, t: float) -> float:
        """Shifted time."""
        return self.start + t


class Scale(_Filter):
    """Scales rotation angles, weights and root position (see the module docstring)."""

    def __init__(self, m: Motion, factor: Number = 1.0, *, name: str | None = None) -> None:
        super().__init__(m, name)
        self.factor = self._number("factor", factor)

    @property
    def duration(self) -> float:
        """The child's duration."""
        return self.child.duration

    def sample(self, t: float) -> Pose:
        """Return the child's pose scaled by ``factor``."""
        if self._plan is not None:
            return self._plan.sample_one(t)
        return ops.scale(self.child.sample(t), self.factor)


class Mask(_Filter):
    """Keeps (or drops, with ``exclude``) the named channels (see the module docstring)."""

    def __init__(
        self,
        m: Motion,
        joints: Iterable[str] = (),
        morphs: Iterable[str] = (),
        root: bool = False,
        exclude: bool = False,
        *,
        name: str | None = None,
    ) -> None:
        self.joints: tuple[str, ...] = tuple(dict.fromkeys(joints))
        self.morphs: tuple[str, ...] = tuple(dict.fromkeys(morphs))
        self.root = bool(root)
        self.exclude = bool(exclude)
        self.keep_root = self.root != self.exclude
        if not isinstance(m, Motion):
            raise MotionError(f"Mask: {m!r} is not a motion")
        super().__init__(m, name, m.layout.extended(self.joints, self.morphs))
        self._layout_changed()

    def _layout_changed(self) -> None:
        lay = self.layout.extended(self.joints, self.morphs)
        if lay is not self.layout:
            raise MotionError("Mask: layout lacks the masked names")
        kj = np.zeros(lay.n_joints, dtype=bool)
        kj[[lay.joint_index[j] for j in self.joints]] = True
        km = np.zeros(lay.n_morphs, dtype=bool)
        km[[lay.morph_index[n] for n in self.morphs]] = True
        if self.exclude:
            kj, km = ~kj, ~km
        self._keep_j: BoolArray = kj
        self._keep_m: BoolArray = km
        self._cache_j: tuple[BoolArray | None, BoolArray, bool] = (None, kj, False)
        self._cache_m: tuple[BoolArray | None, BoolArray, bool] = (None, km, False)

    @property
    def duration(self) -> float:
        """The child's duration."""
        return self.child.duration

    def sample(self, t: float) -> Pose:
        """Return the child's pose restricted to the kept channels."""
        if self._plan is not None:
            return self._plan.sample_one(t)
        p = self.child.sample(t)
        src, jm, changed = self._cache_j
        if src is not p.joint_mask:
            jm = p.joint_mask & self._keep_j
            changed = not np.array_equal(jm, p.joint_mask)
            jm.setflags(write=False)
            self._cache_j = (p.joint_mask, jm, changed)
        rot = p.rotations
        if changed:
            rot = rot.copy()
            rot[~jm] = quat.IDENTITY
        msrc, mm, mchanged = self._cache_m
        if msrc is not p.morph_mask:
            mm = p.morph_mask & self._keep_m
            mchanged = not np.array_equal(mm, p.morph_mask)
            mm.setflags(write=False)
            self._cache_m = (p.morph_mask, mm, mchanged)
        w = p.weights
        if mchanged:
            w = np.where(mm, w, 0.0)
        if self.keep_root:
            rp, rr = p.defined_root_position, p.defined_root_rotation
        else:
            rp = rr = None
        return Pose(self.layout, rot, jm, w, mm, rp, rr)


class Reposition(_Filter):
    """Moves the child's root path to start at a given place and heading (module docstring)."""

    def __init__(
        self,
        m: Motion,
        position: npt.ArrayLike = (0.0, 0.0, 0.0),
        heading: float = 0.0,
        *,
        maintain_up: bool = True,
        name: str | None = None,
    ) -> None:
        super().__init__(m, name)
        self.maintain_up = bool(maintain_up)
        self.position = np.asarray(position, dtype=np.float64).reshape(3)
        half = math.radians(float(heading)) / 2.0
        self.heading_quat = np.array([0.0, math.sin(half), 0.0, math.cos(half)])
        self._start_p: FloatArray | None = None
        self._r: FloatArray = self.heading_quat

    def start_from(self, pose: Pose) -> None:
        """Start at ``pose``'s root position and heading (about +Y)."""
        self.position = np.array(pose.root_position, dtype=np.float64)
        self.heading_quat = quat.yaw(np.asarray(pose.root_rotation))
        self._start_p = None

    def _child_start(self) -> None:
        p0 = self.child.sample(0.0)
        self._start_p = np.array(p0.root_position)
        start_yaw_inv = quat.conj(quat.yaw(np.asarray(p0.root_rotation)))
        self._r = quat.mul(self.heading_quat, start_yaw_inv)

    def on_restart(self) -> None:
        """Re-read the child's start (its random parameters may have changed)."""
        self._start_p = None

    @property
    def duration(self) -> float:
        """The child's duration."""
        return self.child.duration

    def sample(self, t: float) -> Pose:
        """Return the child's pose with its root moved (joints and morphs unchanged)."""
        p = self.child.sample(t)
        if not p.has_root:
            return p
        if self._start_p is None:
            self._child_start()
        assert self._start_p is not None
        r = self._r
        rp = self.position + quat.rotate(r, p.root_position - self._start_p)
        if self.maintain_up:
            rp[1] = p.root_position[1]
        rr = quat.mul(r, p.root_rotation)
        return Pose(self.layout, p.rotations, p.joint_mask, p.weights, p.morph_mask, rp, rr)
