"""Primitive motions: :class:`Zero` and :class:`Procedural`.

Constructor keywords (XML attributes map onto them)
---------------------------------------------------
``Zero(duration=0.0, *, layout=None, name=None)``
    Neutral on every channel of the layout (identity rotations, zero weights, root at the
    origin with identity heading).  ``duration``: seconds, a Number (``uniform(2, 6)`` is
    re-drawn at each restart, e.g. each loop cycle).  Random access unless the duration is
    random.  Every sample returns the same (immutable) pose object.
``Procedural(fn, *, inputs=None, duration=inf, layout=None, name=None, stateful=False)``
    ``fn(t, values) -> Pose`` where ``values`` maps each name of ``inputs`` (a mapping
    name → number or :class:`~woz_app.motion.signals.Signal`, e.g. an ``Input``) to its
    value at ``t``.  Poses on another layout are re-indexed (by precomputed index arrays).
    Random access unless ``stateful`` or an input is live.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence

from woz_app.motion.base import Motion
from woz_app.motion.errors import MotionError
from woz_app.motion.params import Number, Random
from woz_app.motion.pose import ChannelLayout, Pose
from woz_app.motion.signals import Signal, SignalLike, SignalValue, as_signal

__all__ = ["Procedural", "ProceduralFn", "Zero"]

ProceduralFn = Callable[[float, Mapping[str, SignalValue]], Pose]
"""``fn(t, input_values) -> Pose``."""


class Zero(Motion):
    """The rest pose on every channel, for ``duration`` seconds (see the module docstring)."""

    def __init__(
        self,
        duration: Number = 0.0,
        *,
        layout: ChannelLayout | None = None,
        name: str | None = None,
    ) -> None:
        self.name = name
        self.layout = layout or ChannelLayout.standard()
        if not isinstance(duration, Random) and not float(duration) >= 0.0:
            raise MotionError(f"Zero: duration must be >= 0 seconds, got {duration}")
        self.duration_: float = self._number("duration_", duration)
        self._params_changed()
        self._pose = Pose.neutral(self.layout)

    def _params_changed(self) -> None:
        # a drawn negative duration is clamped (errors are raised at construction only)
        self.duration_ = max(0.0, self.duration_)

    def _layout_changed(self) -> None:
        self._pose = Pose.neutral(self.layout)

    @property
    def duration(self) -> float:
        """The (current) duration in seconds."""
        return self.duration_

    def sample(self, t: float) -> Pose:
        """Return the rest pose (the same object every time)."""
        if self._plan is not None:
            return self._plan.sample_one(t)
        del t
        return self._pose


class Procedural(Motion):
    """A motion computed by a Python function (see the module docstring)."""

    def __init__(
        self,
        fn: ProceduralFn,
        *,
        inputs: Mapping[str, SignalLike] | None = None,
        duration: float = math.inf,
        layout: ChannelLayout | None = None,
        name: str | None = None,
        stateful: bool = False,
    ) -> None:
        if not duration >= 0.0:
            raise MotionError(f"Procedural: duration must be >= 0, got {duration}")
        self.fn = fn
        self.name = name
        self.layout = layout or ChannelLayout.standard()
        self.inputs: dict[str, Signal] = {k: as_signal(v) for k, v in (inputs or {}).items()}
        self._duration = float(duration)
        self._stateful = stateful

    @property
    def signals(self) -> Sequence[Signal]:
        """The input signals."""
        return tuple(self.inputs.values())

    @property
    def random_access(self) -> bool:
        """False when declared stateful or fed by a live input."""
        return not self._stateful and super().random_access

    @property
    def duration(self) -> float:
        """Seconds (default unbounded)."""
        return self._duration

    def sample(self, t: float) -> Pose:
        """Call ``fn(t, values)`` and return its pose on this motion's layout."""
        values = {k: s.sample(t) for k, s in self.inputs.items()}
        pose = self.fn(t, values)
        if pose.layout is not self.layout:
            pose = pose.with_layout(self.layout)
        return pose
