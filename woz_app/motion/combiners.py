"""Combiners: :class:`Add`, :class:`Subtract`, :class:`Blend`, :class:`MultiBlend`, ``Override``.

Each combinator aligns its children on one layout (the union) when it is built, storing a
private copy of a child another parent owns or that lies on another layout
(:func:`~woz_app.motion.base.adopt`): the child given is never changed.  The duration
is the longest child's; a shorter child holds its last pose.  Random access when every child
and weight signal is.  The pose arithmetic and the channel fall-through rules are in
:mod:`woz_app.motion.ops`.

Constructor keywords (XML attributes map onto them)
---------------------------------------------------
``Add(*children, name=None)``
    Layering: ``q_1 · q_2 · …`` (later children apply first, in the parent frame of the
    earlier), weights and root positions add.  At least one child.
``Subtract(a, b, *, name=None)``
    ``a − b``: rotations ``q_a · q_b⁻¹``, weights and positions subtract.
``Blend(a, b, weight=0.5, *, name=None)``
    ``weight`` (number, distribution or signal, clamped to ``[0, 1]``) is the weight of
    ``b``: ``weight = 0`` gives ``a``, ``1`` gives ``b``; rotations slerp, others lerp.
``MultiBlend(children, weights=None, *, name=None)``
    Per-child weights (numbers, distributions or signals; default all 1), normalised per
    channel among the children defining it; quaternions hemisphere-aligned and nlerped.
``Override(*children, name=None)``
    The first child wins on every channel it defines, the next fills the rest, and so on.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from woz_app.motion import ops
from woz_app.motion.base import Motion, adopt_all
from woz_app.motion.errors import MotionError
from woz_app.motion.params import Random
from woz_app.motion.pose import Pose
from woz_app.motion.signals import Signal, SignalLike, as_signal

__all__ = ["Add", "Blend", "MultiBlend", "Override", "Subtract"]


class _Combiner(Motion):
    """Shared plumbing: children on one layout, duration = the longest child."""

    def __init__(self, children: Sequence[Motion], name: str | None, minimum: int) -> None:
        if len(children) < minimum:
            raise MotionError(
                f"{type(self).__name__}: needs at least {minimum} child motion(s), "
                f"got {len(children)}"
            )
        for c in children:
            if not isinstance(c, Motion):
                raise MotionError(f"{type(self).__name__}: {c!r} is not a motion")
        self.name = name
        self._children: tuple[Motion, ...]
        self._children, self.layout = adopt_all(children)

    @property
    def children(self) -> Sequence[Motion]:
        """The operands, in order."""
        return self._children

    @property
    def duration(self) -> float:
        """The longest child's duration."""
        return max(c.duration for c in self._children)


class Add(_Combiner):
    """Additive layering (see the module docstring)."""

    def __init__(self, *children: Motion, name: str | None = None) -> None:
        super().__init__(children, name, 1)

    def sample(self, t: float) -> Pose:
        """Return ``c_1(t) + c_2(t) + …``."""
        if self._plan is not None:
            return self._plan.sample_one(t)
        kids = self._children
        pose = kids[0].sample(t)
        for c in kids[1:]:
            pose = ops.add(pose, c.sample(t))
        return pose


class Subtract(_Combiner):
    """Offset of the first child from the second (see the module docstring)."""

    def __init__(self, a: Motion, b: Motion, *, name: str | None = None) -> None:
        super().__init__((a, b), name, 2)

    def sample(self, t: float) -> Pose:
        """Return ``a(t) − b(t)``."""
        if self._plan is not None:
            return self._plan.sample_one(t)
        a, b = self._children
        return ops.subtract(a.sample(t), b.sample(t))


class Override(_Combiner):
    """Priority layering by defined channels (see the module docstring)."""

    def __init__(self, *children: Motion, name: str | None = None) -> None:
        super().__init__(children, name, 1)

    def sample(self, t: float) -> Pose:
        """Return the first child's channels, filled in by the later children."""
        if self._plan is not None:
            return self._plan.sample_one(t)
        kids = self._children
        pose = kids[-1].sample(t)
        for c in reversed(kids[:-1]):
            pose = ops.override(c.sample(t), pose)
        return pose


class Blend(_Combiner):
    """Two-way blend, ``weight`` of the second child (see the module docstring)."""

    def __init__(
        self,
        a: Motion,
        b: Motion,
        weight: SignalLike | Random = 0.5,
        *,
        name: str | None = None,
    ) -> None:
        super().__init__((a, b), name, 2)
        self.weight: Signal = as_signal(weight)

    @property
    def signals(self) -> Sequence[Signal]:
        """The weight signal."""
        return (self.weight,)

    def sample(self, t: float) -> Pose:
        """Return ``blend(a(t), b(t), clamp(weight(t), 0, 1))``."""
        if self._plan is not None:
            return self._plan.sample_one(t)
        a, b = self._children
        c = self.weight.constant
        w = self.weight.value(t) if c is None else c
        w = 0.0 if w < 0.0 else (1.0 if w > 1.0 else w)
        return ops.blend(a.sample(t), b.sample(t), w)


class MultiBlend(_Combiner):
    """Normalised weighted blend of N children (see the module docstring)."""

    def __init__(
        self,
        children: Sequence[Motion],
        weights: Sequence[SignalLike | Random] | None = None,
        *,
        name: str | None = None,
    ) -> None:
        super().__init__(children, name, 1)
        ws = [1.0] * len(children) if weights is None else list(weights)
        if len(ws) != len(children):
            raise MotionError(f"MultiBlend: {len(children)} children but {len(ws)} weights")
        self.weights: tuple[Signal, ...] = tuple(as_signal(w) for w in ws)

    @property
    def signals(self) -> Sequence[Signal]:
        """The weight signals, one per child."""
        return self.weights

    def sample(self, t: float) -> Pose:
        """Return the normalised weighted blend of the children at ``t``."""
        if self._plan is not None:
            return self._plan.sample_one(t)
        poses = [c.sample(t) for c in self._children]
        if len(poses) == 1:
            return poses[0]
        w = np.array([s.value(t) for s in self.weights])
        return ops.multiblend(poses, w)
