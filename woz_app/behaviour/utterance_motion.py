"""One multimodal utterance as a motion of its own time: lips, gestures and an expression.

The time ``u`` of an :class:`UtteranceMotion` is *seconds of its audio heard* (the audio
engine's clip time, DESIGN §5: the stream is the master clock), so sampling it at the clip time
keeps the lips on the sound however long it plays.  At ``u`` the motion layers three things
over a base pose (:meth:`UtteranceMotion.apply`); every other channel is the base's, so blinking
and breathing go on under speech::

    mouth        the viseme cues → the character's mouth morphs (VisemeMap); adjacent cues
                 cross-fade (smoothstep) over ``crossfade_s`` centred on their boundary; the
                 mouth morphs are the utterance's from the onset (eased in over crossfade_s)
                 and are handed back to the base over ``mouth_release_s`` after the audio.
    gestures     clips started at seconds from the onset (word marks already resolved, see
                 woz_app.behaviour.gesture_time); each blends in and out over its keyed
                 channels with a smoothstep window of min(gesture_blend_s, length / 2).
                 Root channels of a gesture clip are ignored: an utterance does not walk.
    expression   weight × smoothstep(u / attack) × (1 − smoothstep((u − D) / release)), D the
                 audio's duration; it raises the base's own weight b of that morph to
                 b + e·(1 − b), so an expression the behaviour already shows is not doubled.

At ``u = 0`` and from :attr:`UtteranceMotion.duration` on, :meth:`~UtteranceMotion.apply`
returns the base's values on every channel (nothing pops when the layer switches it in and
out).  Attack and release times shorter than ``crossfade_s`` are taken as ``crossfade_s``.

:meth:`UtteranceMotion.sample` is the utterance over the rest pose (``Pose.neutral``): the motion
is random access and holds no state.

>>> from woz_app.behaviour.viseme_map import VisemeMap
>>> mouth = VisemeMap.from_table({"aa": {"aa": 1.0}, "PP": {"lipsClosed": 1.0}})
>>> cues = [MouthCue("sil", 0.0, 0.1), MouthCue("aa", 0.1, 0.3), MouthCue("sil", 0.3, 0.5)]
>>> m = UtteranceMotion(cues, 0.5, mouth)
>>> round(m.sample(0.2).weight("aa"), 3), round(m.sample(0.05).weight("aa"), 3)
(1.0, 0.0)
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from woz_app.behaviour.utterance_library import Expression
from woz_app.behaviour.viseme_map import VisemeMap
from woz_app.errors import WozError
from woz_app.motion import ClipData, Keyframes, Motion, Pose, quat
from woz_app.motion.arrays import IntArray
from woz_app.motion.ops import smoothstep
from woz_app.motion.pose import BoolArray, ChannelLayout, FloatArray

__all__ = [
    "DEFAULT_CROSSFADE_S",
    "DEFAULT_GESTURE_BLEND_S",
    "DEFAULT_MOUTH_RELEASE_S",
    "MouthCue",
    "TimedGesture",
    "UtteranceError",
    "UtteranceMotion",
]

DEFAULT_CROSSFADE_S = 1.0 / 60.0
"""Cross-fade between adjacent viseme cues (s): about one frame at 60 Hz."""
DEFAULT_MOUTH_RELEASE_S = 0.1
"""How long the mouth takes to return to the base after the audio (s)."""
DEFAULT_GESTURE_BLEND_S = 0.25
"""Blend into and out of a gesture clip (s; at most half the clip)."""


class UtteranceError(WozError, ValueError):
    """An utterance motion cannot be built (bad cues, times or a viseme name)."""


@dataclass(frozen=True, slots=True)
class MouthCue:
    """Viseme ``viseme`` (an Oculus name, e.g. ``"PP"``) shown from ``start`` to ``end`` s."""

    viseme: str
    start: float
    end: float


@dataclass(frozen=True, slots=True)
class TimedGesture:
    """Gesture ``clip`` started ``start`` seconds after the audio onset."""

    clip: ClipData
    start: float


@dataclass(slots=True)
class _Gesture:
    name: str
    start: float
    length: float
    blend: float
    motion: Keyframes
    joints: IntArray
    morphs: IntArray


def _ease_in(x: float, width: float) -> float:
    return smoothstep(x / width) if width > 0.0 else (1.0 if x >= 0.0 else 0.0)


class UtteranceMotion(Motion):
    """An utterance's lips, gestures and expression as a function of its audio time.

    Parameters
    ----------
    cues
        Contiguous viseme cues from 0 (a lip-sync track's ``visemes``), in time order.  Empty:
        the mouth stays at rest (all mouth morphs 0) while the audio plays.
    audio_duration_s
        Length of the audio (s, ≥ 0); the mouth and the expression's release follow it.
    visemes
        The character's viseme → mouth-morph map.
    gestures
        Gesture clips with their start times (s from the onset, clipped to ≥ 0).
    expression
        The expression held while it speaks, or ``None``.
    layout
        Channel layout of the poses (default: the standard layout extended with every channel
        named here); :meth:`apply` takes base poses on this layout.
    crossfade_s, mouth_release_s, gesture_blend_s
        See the module docstring (s, ≥ 0).
    name
        Motion name (the utterance's id).

    Raises
    ------
    UtteranceError
        Cues out of order, overlapping or with an unknown viseme name; a time that is
        negative or not finite.
    """

    def __init__(
        self,
        cues: Sequence[MouthCue],
        audio_duration_s: float,
        visemes: VisemeMap,
        *,
        gestures: Sequence[TimedGesture] = (),
        expression: Expression | None = None,
        layout: ChannelLayout | None = None,
        crossfade_s: float = DEFAULT_CROSSFADE_S,
        mouth_release_s: float = DEFAULT_MOUTH_RELEASE_S,
        gesture_blend_s: float = DEFAULT_GESTURE_BLEND_S,
        name: str | None = None,
    ) -> None:
        for what, value in (
            ("audio_duration_s", audio_duration_s),
            ("crossfade_s", crossfade_s),
            ("mouth_release_s", mouth_release_s),
            ("gesture_blend_s", gesture_blend_s),
        ):
            if not (math.isfinite(value) and value >= 0.0):
                raise UtteranceError(f"utterance {name or ''}: {what} must be ≥ 0 s, not {value}")
        self.name = name
        self.visemes = visemes
        self.audio_duration_s = float(audio_duration_s)
        self.crossfade_s = float(crossfade_s)
        self.mouth_release_s = max(float(mouth_release_s), self.crossfade_s)
        self.expression = expression
        joints = [j for g in gestures for j in g.clip.rotations]
        morphs = [*visemes.morphs, *(m for g in gestures for m in g.clip.weights)]
        if expression is not None:
            morphs.append(expression.name)
        self.layout = (layout or ChannelLayout.standard()).extended(joints, morphs)
        self._starts, self._ends, self._rows, self._half = self._mouth_table(cues, visemes)
        self._gesture_specs = tuple(gestures)
        self._gesture_blend_s = float(gesture_blend_s)
        self._gestures: list[_Gesture] = []
        self._layout_changed()

    # ------------------------------------------------------------------ construction
    def _mouth_table(
        self, cues: Sequence[MouthCue], visemes: VisemeMap
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        starts = np.array([float(c.start) for c in cues])
        ends = np.array([float(c.end) for c in cues])
        if len(cues):
            if not (np.isfinite(starts).all() and np.isfinite(ends).all()) or starts[0] < 0:
                raise UtteranceError(f"utterance {self.name or ''}: cue times must be finite ≥ 0")
            if np.any(ends < starts) or np.any(starts[1:] < ends[:-1] - 1e-6):
                raise UtteranceError(
                    f"utterance {self.name or ''}: viseme cues must be ordered and not overlap"
                )
        try:
            rows = np.array([visemes.row(c.viseme) for c in cues]).reshape(
                len(cues), len(visemes.morphs)
            )
        except KeyError as exc:
            raise UtteranceError(
                f"utterance {self.name or ''}: unknown viseme {exc.args[0]!r}"
            ) from None
        if len(cues) > 1:  # a boundary is where the next cue starts (tracks allow 1 ms gaps)
            ends[:-1] = starts[1:]
        # half-width of the cross-fade at boundary k (between cue k-1 and cue k)
        lengths = ends - starts
        half = np.zeros(len(cues) + 1)
        if len(cues) > 1:
            half[1:-1] = np.minimum(
                0.5 * self.crossfade_s, 0.5 * np.minimum(lengths[:-1], lengths[1:])
            )
        return starts, ends, rows, half

    def _layout_changed(self) -> None:
        lay = self.layout
        self._mouth_idx: IntArray = np.array(
            [lay.morph_index[m] for m in self.visemes.morphs], dtype=np.intp
        )
        self._expr_idx = (
            lay.morph_index[self.expression.name] if self.expression is not None else -1
        )
        self._gestures = []
        for spec in self._gesture_specs:
            clip = spec.clip
            if clip.root_position is not None or clip.root_rotation is not None:
                clip = ClipData(
                    name=clip.name,
                    rotations=clip.rotations,
                    weights=clip.weights,
                    duration=clip.duration,
                )
            length = clip.length
            self._gestures.append(
                _Gesture(
                    name=clip.name,
                    start=max(0.0, float(spec.start)),
                    length=length,
                    blend=min(self._gesture_blend_s, 0.5 * length),
                    motion=Keyframes(clip, layout=lay),
                    joints=np.array([lay.joint_index[j] for j in clip.rotations], dtype=np.intp),
                    morphs=np.array([lay.morph_index[m] for m in clip.weights], dtype=np.intp),
                )
            )
        jm = np.zeros(lay.n_joints, dtype=bool)
        mm = np.zeros(lay.n_morphs, dtype=bool)
        mm[self._mouth_idx] = True
        if self._expr_idx >= 0:
            mm[self._expr_idx] = True
        for g in self._gestures:
            jm[g.joints] = True
            mm[g.morphs] = True
        jm.setflags(write=False)
        mm.setflags(write=False)
        self._owned_joints: BoolArray = jm
        self._owned_morphs: BoolArray = mm

    # ------------------------------------------------------------------ Motion
    @property
    def duration(self) -> float:
        """When the last of mouth, expression and gestures is back at the base (s)."""
        end = self.audio_duration_s + self.mouth_release_s
        if self.expression is not None:
            end = max(end, self.audio_duration_s + self._release_s)
        for g in self._gestures:
            end = max(end, g.start + g.length)
        return end

    def sample(self, t: float) -> Pose:
        """Return the utterance at audio time ``t`` over the rest pose (:meth:`apply`)."""
        return self.apply(Pose.neutral(self.layout), t)

    # ------------------------------------------------------------------ parts
    @property
    def owned_joints(self) -> BoolArray:
        """``(n_joints,)`` the joints some gesture keys (read-only)."""
        return self._owned_joints

    @property
    def owned_morphs(self) -> BoolArray:
        """``(n_morphs,)`` mouth morphs, the expression and gesture morphs (read-only)."""
        return self._owned_morphs

    @property
    def gesture_starts(self) -> tuple[tuple[str, float], ...]:
        """``(clip name, start s)`` of each gesture, in the order given."""
        return tuple((g.name, g.start) for g in self._gestures)

    @property
    def _attack_s(self) -> float:
        e = self.expression
        return max(e.attack, self.crossfade_s) if e is not None else self.crossfade_s

    @property
    def _release_s(self) -> float:
        e = self.expression
        return max(e.release, self.crossfade_s) if e is not None else self.crossfade_s

    def mouth(self, u: float) -> FloatArray:
        """Return the mouth-morph weights of the cues at ``u`` (before the hand-over weight).

        Rows of adjacent cues cross-fade with a smoothstep centred on their boundary; before
        the first cue and after the last the nearest cue holds (rest, for a track that
        starts and ends with ``sil``).  No cues: all zeros.
        """
        n = len(self._starts)
        if n == 0:
            return np.zeros(len(self.visemes.morphs))
        k = int(np.searchsorted(self._starts, u, side="right")) - 1
        k = min(max(k, 0), n - 1)
        row: FloatArray = self._rows[k]
        h = self._half[k]
        if h > 0.0 and u - self._starts[k] < h:  # just after the boundary with cue k-1
            w = smoothstep((u - self._starts[k] + h) / (2.0 * h))
            mixed: FloatArray = self._rows[k - 1] + w * (row - self._rows[k - 1])
            return mixed
        h = self._half[k + 1]
        if h > 0.0 and self._ends[k] - u < h:  # just before the boundary with cue k+1
            w = smoothstep((u - self._ends[k] + h) / (2.0 * h))
            mixed = row + w * (self._rows[k + 1] - row)
            return mixed
        return row

    def mouth_weight(self, u: float) -> float:
        """How much the mouth morphs are the utterance's (0 at the onset and after release)."""
        if u <= 0.0:
            return 0.0
        d = self.audio_duration_s
        if u <= d:
            return _ease_in(u, self.crossfade_s)
        return _ease_in(u, self.crossfade_s) * (1.0 - smoothstep((u - d) / self.mouth_release_s))

    def expression_weight(self, u: float) -> float:
        """Return the expression's weight at ``u`` (0 without an expression)."""
        e = self.expression
        if e is None or u <= 0.0:
            return 0.0
        rise = smoothstep(u / self._attack_s)
        fall = 1.0 - smoothstep((u - self.audio_duration_s) / self._release_s)
        return float(e.weight) * rise * fall

    def gesture_weight(self, index: int, u: float) -> float:
        """Blend weight of gesture ``index`` at ``u`` (0 outside its clip)."""
        g = self._gestures[index]
        x = u - g.start
        if x <= 0.0 or x >= g.length:
            return 0.0
        if g.blend <= 0.0:
            return 1.0
        return smoothstep(x / g.blend) * smoothstep((g.length - x) / g.blend)

    # ------------------------------------------------------------------ layering
    def apply(self, base: Pose, u: float) -> Pose:
        """Return ``base`` with this utterance at audio time ``u`` layered over it.

        ``base`` must be on :attr:`layout`.  The result is ``base`` itself when nothing of
        the utterance shows at ``u`` (before the onset, after :attr:`duration`).
        """
        rot = base.rotations
        jm = base.joint_mask
        w = base.weights
        mm = base.morph_mask
        copied_j = copied_m = False
        for i, g in enumerate(self._gestures):
            gw = self.gesture_weight(i, u)
            if gw <= 0.0:
                continue
            pose = g.motion.sample(u - g.start)
            if len(g.joints):
                if not copied_j:
                    rot, jm, copied_j = rot.copy(), jm.copy(), True
                rot[g.joints] = quat.slerp(rot[g.joints], pose.rotations[g.joints], gw)
                jm[g.joints] = True
            if len(g.morphs):
                if not copied_m:
                    w, mm, copied_m = w.copy(), mm.copy(), True
                w[g.morphs] += gw * (pose.weights[g.morphs] - w[g.morphs])
                mm[g.morphs] = True
        mw = self.mouth_weight(u)
        if mw > 0.0 and len(self._mouth_idx):
            if not copied_m:
                w, mm, copied_m = w.copy(), mm.copy(), True
            idx = self._mouth_idx
            w[idx] += mw * (self.mouth(u) - w[idx])
            mm[idx] = True
        ew = self.expression_weight(u)
        if ew > 0.0:
            if not copied_m:
                w, mm, copied_m = w.copy(), mm.copy(), True
            i = self._expr_idx
            w[i] += ew * (1.0 - w[i])
            mm[i] = True
        if not (copied_j or copied_m):
            return base
        return Pose(
            self.layout,
            rot,
            jm,
            w,
            mm,
            base.defined_root_position,
            base.defined_root_rotation,
        )
