"""Utterances layered over the running behaviour, on the audio's clock: :class:`UtteranceLayer`.

The desk's motion tree is ``ClipLayer(UtteranceLayer(behaviour))``.  With no utterance the
layer returns the behaviour's pose unchanged.  :meth:`UtteranceLayer.begin` takes an
:class:`~woz_app.behaviour.utterance_motion.UtteranceMotion` and a *clock*: a function from the
layer's time ``t`` (the frame loop's animation clock, which is also the audio engine's clock)
to the utterance's audio time ``u`` — the seconds of its audio heard by ``t``, or ``None``
while its first sample has not been heard.  Each :meth:`~UtteranceLayer.sample` asks the clock
for ``u`` and layers the utterance at ``u`` over the base, so the lips follow the samples
heard, not the frames drawn.  When ``u`` reaches the motion's duration the utterance is over
and the layer hands every channel back to the base (the motion returns the base's values
there, so nothing pops).

Switching — :meth:`~UtteranceLayer.interrupt`, or a :meth:`~UtteranceLayer.begin` while another
utterance shows — is one cross-fade with the motion package's
:class:`~woz_app.motion.transition.Fade`: the output at the switch is captured with its
velocity and faded into the new target (the base, or the base under the next utterance) with
a smoothstep over ``fade_s``.  Only the channels the utterances own (mouth, expression,
gesture channels) fade; every other channel is the live base's all along, so a blink during
the fade is not damped.

Requests without a time (``t=None``) take effect at the next :meth:`~UtteranceLayer.sample`,
so callers without a clock (widgets, the controller on a key press) need none.  The layer is
stateful: sample it with non-decreasing times (an earlier time is clamped); sampling twice at
the same time gives the same pose.  Pure: nothing here reads a clock.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from woz_app.behaviour.utterance_library import Expression
from woz_app.behaviour.utterance_motion import MouthCue, TimedGesture, UtteranceMotion
from woz_app.behaviour.viseme_map import VisemeMap
from woz_app.motion import ClipData, Motion, Pose
from woz_app.motion.base import wrap
from woz_app.motion.pose import BoolArray
from woz_app.motion.transition import Fade

__all__ = ["DEFAULT_FADE_S", "PANIC_FADE_S", "UtteranceClock", "UtteranceLayer"]

DEFAULT_FADE_S = 0.2
"""Cross-fade of an interrupt or a switch between utterances (s)."""
PANIC_FADE_S = 0.1
"""The quickest return to rest (s): the motion cannot jump, even on a panic stop."""

UtteranceClock = Callable[[float], float | None]
"""Layer time (s) → the utterance's audio time heard (s), ``None`` before its onset."""


@dataclass(slots=True)
class _Active:
    motion: UtteranceMotion
    clock: UtteranceClock


@dataclass(slots=True)
class _Request:
    motion: UtteranceMotion | None  # None: interrupt
    clock: UtteranceClock | None
    fade_s: float


class UtteranceLayer(Motion):
    """The behaviour ``base`` with at most one utterance at a time layered over it.

    Parameters
    ----------
    base
        The running behaviour (moved onto this layer's layout, as combinators do).
    visemes
        The character's viseme → mouth-morph map (used by :meth:`timeline`).
    morphs
        Further morph names utterances may drive (the character's expressions): the layout
        holds them from the start, so that layers above need not grow.
    clips
        Gesture clips utterances may use (their channels join the layout).
    fade_s
        Default cross-fade of an interrupt or switch (s, > 0).
    name
        Motion name (default: the base's, as the layer is transparent when idle).
    """

    stateful = True

    def __init__(
        self,
        base: Motion,
        visemes: VisemeMap,
        *,
        morphs: Iterable[str] = (),
        clips: Iterable[ClipData] = (),
        fade_s: float = DEFAULT_FADE_S,
        name: str | None = None,
    ) -> None:
        if not (math.isfinite(fade_s) and fade_s > 0.0):
            raise ValueError(f"UtteranceLayer: fade_s must be > 0 seconds, got {fade_s}")
        clip_list = list(clips)
        self.visemes = visemes
        self.fade_s = float(fade_s)
        self.name = name if name is not None else base.name
        self.layout = base.layout.extended(
            [j for c in clip_list for j in c.rotations],
            [*visemes.morphs, *morphs, *(m for c in clip_list for m in c.weights)],
        )
        self.base = wrap(base, self.layout)  # it stands for the base: moved, copied if owned
        self._fade = Fade()
        self._fade_joints: BoolArray = np.zeros(self.layout.n_joints, dtype=bool)
        self._fade_morphs: BoolArray = np.zeros(self.layout.n_morphs, dtype=bool)
        self._active: _Active | None = None
        self._pending: list[_Request] = []
        self._last: tuple[float, Pose] | None = None

    # ------------------------------------------------------------------ Motion
    @property
    def duration(self) -> float:
        """The base's duration (normally unbounded)."""
        return self.base.duration

    @property
    def children(self) -> Sequence[Motion]:
        """The base behaviour (events and restarts reach it)."""
        return (self.base,)

    def on_restart(self) -> None:
        """Drop the utterance, any fade and pending requests."""
        self._active = None
        self._fade.active = False
        self._pending.clear()
        self._last = None

    def _base_pose(self, t: float) -> Pose:
        pose = self.base.sample(t)
        return pose if pose.layout is self.layout else pose.with_layout(self.layout)

    def sample(self, t: float) -> Pose:
        """Return the layered pose at ``t`` seconds (performs due requests and ends)."""
        if self._last is not None and t < self._last[0]:
            t = self._last[0]
        base = self._base_pose(t)
        for request in self._pending:
            self._switch(t, base, request)
        self._pending.clear()
        target = self._target(t, base)
        out = self._faded(t, target)
        self._last = (t, out)
        return out

    # ------------------------------------------------------------------ commands
    @property
    def playing(self) -> UtteranceMotion | None:
        """The utterance showing (or asked to show), ``None`` when only the base runs."""
        if self._pending:
            return self._pending[-1].motion
        return self._active.motion if self._active is not None else None

    @property
    def fading(self) -> bool:
        """Whether a cross-fade is in progress."""
        return self._fade.active

    def timeline(
        self,
        cues: Sequence[MouthCue],
        audio_duration_s: float,
        *,
        gestures: Sequence[TimedGesture] = (),
        expression: Expression | None = None,
        name: str | None = None,
    ) -> UtteranceMotion:
        """Build an utterance motion on this layer's layout with its viseme map."""
        motion = UtteranceMotion(
            cues,
            audio_duration_s,
            self.visemes,
            gestures=gestures,
            expression=expression,
            layout=self.layout,
            name=name,
        )
        if motion.layout is not self.layout:
            raise ValueError(
                f"utterance {name or ''}: it names channels this layer was not built with "
                "(give the layer the character's morphs and clips)"
            )
        return motion

    def begin(
        self,
        motion: UtteranceMotion,
        clock: UtteranceClock,
        t: float | None = None,
        *,
        fade_s: float | None = None,
    ) -> None:
        """Show ``motion`` at the audio time ``clock(t)`` from now on (replacing any other).

        ``motion`` must be on this layer's layout (:meth:`timeline`).  A switch from another
        utterance cross-fades over ``fade_s`` (default :attr:`fade_s`).
        """
        if motion.layout is not self.layout:
            raise ValueError("UtteranceLayer.begin: the motion is not on this layer's layout")
        self._request(_Request(motion, clock, self._fade_len(fade_s)), t)

    def interrupt(self, t: float | None = None, *, fade_s: float | None = None) -> None:
        """Fade the utterance out into the base over ``fade_s`` (nothing when none shows)."""
        self._request(_Request(None, None, self._fade_len(fade_s)), t)

    def _fade_len(self, fade_s: float | None) -> float:
        value = self.fade_s if fade_s is None else float(fade_s)
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f"UtteranceLayer: a fade must be > 0 seconds, got {value}")
        return value

    def _request(self, request: _Request, t: float | None) -> None:
        self._pending.append(request)
        if t is not None:
            self.sample(t)

    # ------------------------------------------------------------------ internals
    def _target(self, t: float, base: Pose) -> Pose:
        active = self._active
        if active is None:
            return base
        u = active.clock(t)
        if u is None:
            return base
        if u >= active.motion.duration:
            self._active = None
            return base
        return active.motion.apply(base, u)

    def _faded(self, t: float, target: Pose) -> Pose:
        if not self._fade.active:
            return target
        faded = self._fade.apply(t, target)
        if faded is target:
            return target
        jm, mm = self._fade_joints, self._fade_morphs
        return Pose(
            self.layout,
            np.where(jm[:, None], faded.rotations, target.rotations),
            faded.joint_mask,
            np.where(mm, faded.weights, target.weights),
            faded.morph_mask,
            target.defined_root_position,
            target.defined_root_rotation,
        )

    def _switch(self, t: float, base: Pose, request: _Request) -> None:
        outgoing = self._active
        if outgoing is None and request.motion is None:
            return
        current = self._faded(t, self._target(t, base))
        joints = self._fade_joints if self._fade.active else np.zeros_like(self._fade_joints)
        morphs = self._fade_morphs if self._fade.active else np.zeros_like(self._fade_morphs)
        for motion in (outgoing.motion if outgoing is not None else None, request.motion):
            if motion is not None:
                joints = joints | motion.owned_joints
                morphs = morphs | motion.owned_morphs
        self._fade_joints, self._fade_morphs = joints, morphs
        if outgoing is not None or self._fade.active:
            self._fade.capture(t, current, request.fade_s, self._last)
        if request.motion is None or request.clock is None:
            self._active = None
        else:
            self._active = _Active(request.motion, request.clock)
