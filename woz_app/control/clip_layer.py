"""Operator clips layered over the running behaviour: :class:`ClipLayer`.

The desk's motion is ``ClipLayer(behaviour)``.  With no clip playing it returns the
behaviour's pose unchanged.  :meth:`ClipLayer.play` makes a clip a
:class:`~woz_app.motion.keyframes.Keyframes` motion that *overrides* the behaviour on the
channels it keys (the behaviour fills every other channel, so blinking and breathing go on
under a wave), and :meth:`ClipLayer.stop` (or the end of a one-shot clip) hands the channels
back to the behaviour.

Every change — clip in, clip out, a new clip replacing the current one, a looping clip
wrapping round — is a cross-fade with the motion package's own
:class:`~woz_app.motion.transition.Fade`: the output at the switch is captured with its
velocity and faded into the new target with a smoothstep weight over :attr:`ClipLayer.blend`
seconds (at most half the clip's length).  Position, rotation and weight are continuous at
every switch, so nothing pops.  A one-shot clip plays to its end, holds its last pose and
fades back into the behaviour from there.

Root motion: a clip's root path starts where the character stands
(:class:`~woz_app.motion.transforms.Reposition`), and where a clip with root channels leaves the
character (a step forward, a turn) it stays: from then on the base's root is carried by that
offset (position on the floor and heading), so the fade back into the behaviour does not
slide the character back to where the step began.

Time only moves forward (the frame loop's animation clock).  ``play``/``stop`` without a time
take effect at the next :meth:`~ClipLayer.sample`, so callers that have no clock (the desk's
widgets) need none.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from woz_app.motion import ClipData, Keyframes, Motion, Pose, Reposition, adopt, quat
from woz_app.motion.ops import override
from woz_app.motion.pose import FloatArray
from woz_app.motion.transition import Fade

__all__ = ["ClipLayer"]

DEFAULT_BLEND_S = 0.3
"""Cross-fade length into and out of a clip, seconds."""


@dataclass(slots=True)
class _Active:
    motion: Reposition
    start: float
    loop: bool
    name: str


@dataclass(slots=True)
class _Request:
    kind: str  # "play" | "stop"
    clip: ClipData | None = None
    loop: bool = False


EndListener = Callable[[str], None]


class ClipLayer(Motion):
    """The behaviour ``base`` with one operator clip at a time layered over it.

    Parameters
    ----------
    base
        The running behaviour (unbounded, sampled every frame at the layer's time).
    blend
        Cross-fade length in seconds (``>= 0``; 0 switches hard).
    clips
        Clips that may be played: the layer's layout includes their channels from the start
        (a clip with new channels grows it when played).
    name
        Motion name.

    Notes
    -----
    Stateful: sample with non-decreasing times.  Events (:meth:`send`) reach ``base``.
    """

    stateful = True

    def __init__(
        self,
        base: Motion,
        blend: float = DEFAULT_BLEND_S,
        *,
        clips: Iterable[ClipData] = (),
        name: str | None = None,
    ) -> None:
        if not (math.isfinite(blend) and blend >= 0.0):
            raise ValueError(f"ClipLayer: blend must be >= 0 seconds, got {blend}")
        self.base = adopt(base, base.layout)  # a private copy when another parent owns it
        self.blend = float(blend)
        self.name = name
        joints = [j for c in clips for j in c.rotations]
        morphs = [m for c in clips for m in c.weights]
        self.layout = base.layout.extended(joints, morphs)
        self._fade = Fade()
        self._active: _Active | None = None
        self._pending: list[_Request] = []
        self._last: tuple[float, Pose] | None = None
        self._listeners: list[EndListener] = []
        self._offset_p: FloatArray = np.zeros(3)
        self._offset_q: FloatArray = quat.identity(1)[0]
        self._offset = False
        self.sample_time: float | None = None
        """The time of the sample in progress or the last one (``None`` before any): when a
        one-shot clip's end listeners are called, the time it ended."""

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
        """Drop the clip, any fade and pending requests."""
        self._active = None
        self._fade.active = False
        self._pending.clear()
        self._last = None
        self.sample_time = None
        self._offset = False
        self._offset_p = np.zeros(3)
        self._offset_q = quat.identity(1)[0]

    def sample(self, t: float) -> Pose:
        """Return the layered pose at ``t`` seconds (performs due requests and clip ends)."""
        if self._last is not None and t < self._last[0]:
            t = self._last[0]
        self.sample_time = t
        base = self._carried(self.base.sample(t))
        for request in self._pending:
            if request.kind == "play" and request.clip is not None:
                base = self._begin(t, base, request.clip, request.loop)
            else:
                self._finish(t, base, notify=False)
        self._pending.clear()
        active = self._active
        if active is not None:
            d = active.motion.duration
            u = t - active.start
            if d > 0.0 and u >= d:
                if active.loop:
                    self._wrap(t, base, active, d)
                else:
                    self._finish(t, base, notify=True)
        out = self._fade.apply(t, self._target(t, base))
        self._last = (t, out)
        return out

    # ------------------------------------------------------------------ commands
    @property
    def playing(self) -> str | None:
        """Name of the clip playing (or asked to play), ``None`` when only the base runs."""
        if self._pending:
            clip = self._pending[-1].clip
            return clip.name if clip is not None else None
        return self._active.name if self._active is not None else None

    @property
    def looping(self) -> bool:
        """Whether the playing clip loops."""
        if self._pending:
            return self._pending[-1].loop
        return self._active.loop if self._active is not None else False

    @property
    def fading(self) -> bool:
        """Whether a cross-fade is in progress."""
        return self._fade.active

    def play(self, clip: ClipData, *, loop: bool = False, t: float | None = None) -> None:
        """Cross-fade into ``clip`` from its start (replacing a clip that plays).

        ``t``: when (layer time); ``None`` = at the next :meth:`sample`.  A looping clip wraps
        with a cross-fade at each end until :meth:`stop`; a one-shot fades back into the base
        after its end.  A clip of duration 0 (a static pose) holds until :meth:`stop`.
        """
        self._pending.append(_Request("play", clip, bool(loop)))
        if t is not None:
            self.sample(t)

    def stop(self, t: float | None = None) -> None:
        """Cross-fade from the clip back into the base (no effect when none plays)."""
        self._pending.append(_Request("stop"))
        if t is not None:
            self.sample(t)

    def set_loop(self, loop: bool) -> None:
        """Make the playing clip loop or, with ``False``, end after its current cycle."""
        for request in self._pending:
            if request.kind == "play":
                request.loop = bool(loop)
        if self._active is not None:
            self._active.loop = bool(loop)

    def add_end_listener(self, listener: EndListener) -> None:
        """Call ``listener(clip_name)`` when a one-shot clip ends by itself."""
        self._listeners.append(listener)

    # ------------------------------------------------------------------ internals
    @property
    def root_offset(self) -> tuple[FloatArray, FloatArray]:
        """``(position (3,), heading quaternion (4,))`` the base's root is carried by."""
        return self._offset_p.copy(), self._offset_q.copy()

    def _carried(self, base: Pose) -> Pose:
        """Return the base pose on this layout, its root carried by the clips' offset."""
        if base.layout is not self.layout:
            base = base.with_layout(self.layout)
        if not self._offset:
            return base
        q = self._offset_q
        rp = self._offset_p + quat.rotate(q, base.root_position)
        rr = quat.mul(q, base.root_rotation)
        return Pose(
            base.layout, base.rotations, base.joint_mask, base.weights, base.morph_mask, rp, rr
        )

    def _keep_root(self, t: float, active: _Active) -> None:
        """Let the base's root continue from where the ending clip leaves the character."""
        clip_pose = active.motion.sample(t - active.start)
        if not clip_pose.has_root:
            return
        raw = self.base.sample(t)
        q = quat.mul(quat.yaw(clip_pose.root_rotation), quat.conj(quat.yaw(raw.root_rotation)))
        p = clip_pose.root_position - quat.rotate(q, raw.root_position)
        p[1] = 0.0  # the height stays the base's own
        self._offset_p, self._offset_q, self._offset = p, q, True

    def _target(self, t: float, base: Pose) -> Pose:
        active = self._active
        if active is None:
            return base
        return override(active.motion.sample(t - active.start), base)

    def _capture(self, t: float, current: Pose, window: float) -> None:
        if window > 0.0:
            self._fade.capture(t, current, window, self._last)
        else:
            self._fade.active = False

    def _window(self, motion: Motion | None) -> float:
        if motion is None:
            return self.blend
        d = motion.duration
        return min(self.blend, 0.5 * d) if math.isfinite(d) and d > 0.0 else self.blend

    def _grow_layout(self, clip: ClipData) -> None:
        """Extend the layout by the clip's channels (call right before a new fade capture)."""
        layout = self.layout.extended(clip.rotations.keys(), clip.weights.keys())
        if layout is self.layout:
            return
        self.layout = layout
        self._fade.active = False  # its arrays are on the old layout; the caller re-captures
        if self._last is not None:
            self._last = (self._last[0], self._last[1].with_layout(layout))
        if self._active is not None:
            self._active.motion.set_layout(layout)

    def _begin(self, t: float, base: Pose, clip: ClipData, loop: bool) -> Pose:
        current = self._fade.apply(t, self._target(t, base))
        if self._active is not None:  # replaced: the base goes on from where this one left
            self._keep_root(t, self._active)
            base = self._carried(self.base.sample(t))
        self._grow_layout(clip)
        current = current.with_layout(self.layout)
        base = base.with_layout(self.layout)
        motion = Reposition(Keyframes(clip, layout=self.layout))
        motion.start_from(current)
        self._capture(t, current, self._window(motion))
        self._active = _Active(motion, t, loop, clip.name)
        return base

    def _finish(self, t: float, base: Pose, *, notify: bool) -> None:
        active = self._active
        if active is None:
            return
        current = self._fade.apply(t, self._target(t, base))
        self._capture(t, current, self._window(active.motion))
        self._active = None
        self._keep_root(t, active)
        if notify:
            for listener in list(self._listeners):
                listener(active.name)

    def _wrap(self, t: float, base: Pose, active: _Active, d: float) -> None:
        current = self._fade.apply(t, self._target(t, base))
        u = t - active.start
        self._keep_root(t, active)
        active.start += d * math.floor(u / d)
        active.motion.start_from(self._carried(self.base.sample(t)))
        self._capture(t, current, self._window(active.motion))
