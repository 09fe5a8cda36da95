"""Backchannel nods: :class:`Nod`, small nods while the participant speaks.

A listener nods now and then while the other person speaks, and most often just after the
speaker pauses (Ward & Tsukahara 2000: backchannels follow a short low-pitch region late in an
utterance; with only a speaking detector the pause itself is the cue).  The character does the
same, never while it speaks itself.

When a nod may start
--------------------
Two kinds of opportunity, each taken with its probability (live parameters):

* **random** (``probability``, default 0.4): while the participant speaks (input
  ``participant.speaking`` >= 0.5), opportunities come as a Poisson process in speaking time
  with a mean gap of ``opportunity_s`` (3 s), so about ``probability / opportunity_s`` nods a
  second of speech before the refractory time thins them;
* **pause** (``pause_probability``, default 0.5): once the participant has been silent for
  ``pause_s`` (0.2 s) after at least ``min_speech_s`` (0.7 s) of speech (silences shorter than
  ``pause_s`` do not break a stretch of speech), whether they then resume or stop.  The cue is
  taken only while the silence is at most ``pause_s + grace_s`` old (a coarse frame rate may
  step past it).

An opportunity is lost while the character speaks (input ``character.speaking`` >= 0.5), while
the behaviour is off, while a nod is in progress or when the previous nod started less than
``min_interval_s`` (2 s) ago.  So nods happen only while the participant speaks or within
``pause_s + grace_s`` after they stop, and never start while the character speaks.

The nod
-------
Procedural: a damped pitch oscillation over ``duration_s`` (0.7 s),
``pitch(u) ∝ sin(2πu) · sin(πu) · e^(−4u)`` for ``u = τ / duration_s``, scaled so that its
largest value is the nod's amplitude: the head goes down, comes back past rest by about a fifth
of that, and settles, with zero velocity at both ends.  Pitch is positive *down*
(``docs/conventions.md``) and is shared over ``joints`` (default ``neck head``) in the head-chain
proportions of :data:`~woz_app.motion.lookat.HEAD_CHAIN_SHARES`.  Each nod's amplitude is
``amplitude_deg`` (default 5°) times a uniform draw in [0.8, 1.2].  With a ``clip`` (Ada's
``nod_small``) the clip plays instead, its rotations of ``joints`` only (``amplitude_deg`` is
not used).  When the character starts speaking during a nod, the nod fades out over ``fade_s``
(0.2 s, a smoothstep on the angle).  The pose always defines ``joints`` (identity between nods),
so layer it with ``Add`` on top of idle and gaze motion.

Constructor keywords (XML attributes map onto them)
---------------------------------------------------
``Nod(values=None, *, participant_speaking=None, character_speaking=None, clip=None,
joints=("neck", "head"), duration_s=0.7, opportunity_s=3.0, pause_s=0.2, min_speech_s=0.7,
grace_s=0.3, fade_s=0.2, layout=None, decisions=None, name=None)``

``values``
    Live parameters by name (:attr:`Nod.parameter_specs`): ``probability`` (0–1),
    ``pause_probability`` (0–1), ``min_interval_s`` (0.5–30 s, start to start),
    ``amplitude_deg`` (0–20°) and ``enabled`` (1/0).
``participant_speaking``, ``character_speaking``
    Signals (or numbers) that are >= 0.5 while the participant / the character speaks; in a
    behaviour file the ``participant.speaking`` and ``character.speaking`` inputs unless the
    attributes say otherwise; in Python ``None`` means never.  NaN reads as not speaking.
``clip``
    Optional nod motion with a finite duration of at least 0.1 s, restarted at every nod.
``joints``
    The head-chain joints the nod turns, distinct names from ``upperChest``, ``neck``,
    ``head``.
``duration_s``, ``opportunity_s``, ``pause_s``, ``min_speech_s``, ``grace_s``, ``fade_s``
    Seconds as above, in the ranges of :data:`KEYWORD_RANGES` (duration 0.1–5, opportunity
    0.1–600, pause 0–5, speech before a pause 0–60, grace 0–5, fade 0.01–5); out of range
    raises :class:`~woz_app.motion.errors.MotionError` (the XML tag names the attribute).
``layout``, ``decisions``, ``name``
    The channel layout to build on, the shared decision log and the name (default ``nod``).

Decisions: ``nod`` with ``cause`` (``"random"`` | ``"pause"``) at the nod's start, a sample
time.

Live state
----------
Sampling moves forward in time; a time earlier than the previous sample is clamped to it.  The
speaking inputs are read at sample times only, so pauses are measured to the frame.  Speaking
time between two samples counts only when the participant spoke at both, at most 1 s of it and
16 random opportunities per step (a long jump does not replay them).  While ``enabled`` is 0 no
nod starts (one in progress goes on, faded with the output over 0.3 s).  Every random number
comes from the node's generator, so a seed reproduces every decision.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import ClassVar, Final

import numpy as np

from woz_app.behaviour.automatic import (
    CHARACTER_SPEAKING,
    PARTICIPANT_SPEAKING,
    AutomaticBehaviour,
    DecisionLog,
    ParameterSpec,
)
from woz_app.behaviour.tag_parameters import parameter_attrs, parameter_values
from woz_app.motion import quat
from woz_app.motion.base import Motion, adopt, union_layout
from woz_app.motion.errors import MotionError
from woz_app.motion.lookat import HEAD_CHAIN_SHARES
from woz_app.motion.ops import smoothstep
from woz_app.motion.pose import ChannelLayout, Pose
from woz_app.motion.signals import Const, Signal, SignalLike, as_signal
from woz_app.motion.xmlfile.build import Builder
from woz_app.motion.xmlfile.schema import Attr, Children, Node, SpecError, TagSpec
from woz_app.motion.xmlfile.values import NAMES, NONNEG, NUMBER, POSITIVE

__all__ = ["DAMPING", "KEYWORD_RANGES", "Nod", "nod_shape", "xml_tags"]

DAMPING: Final = 4.0
"""Decay of the procedural nod over its duration (``e^(−4u)``)."""

_STEP_MAX_S: Final = 1.0  # speaking time counted per sample at most
_DEG: Final = math.pi / 180.0


def _raw_shape(u: float) -> float:
    """Return the unscaled nod pitch at ``u`` (see the module docstring)."""
    return math.sin(2.0 * math.pi * u) * math.sin(math.pi * u) * math.exp(-DAMPING * u)


_SHAPE_PEAK: Final = max(_raw_shape(i / 4000) for i in range(4001))


def nod_shape(u: float) -> float:
    """Return the procedural nod's pitch at ``u`` = elapsed / duration (largest value 1).

    0 outside ``(0, 1)``; positive (down) first, then a small negative (up) swing.
    """
    if u <= 0.0 or u >= 1.0:
        return 0.0
    return _raw_shape(u) / _SHAPE_PEAK


KEYWORD_RANGES: Final[Mapping[str, tuple[float, float]]] = MappingProxyType(
    {
        "duration_s": (0.1, 5.0),
        "opportunity_s": (0.1, 600.0),
        "pause_s": (0.0, 5.0),
        "min_speech_s": (0.0, 60.0),
        "grace_s": (0.0, 5.0),
        "fade_s": (0.01, 5.0),
    }
)
"""The accepted range (inclusive, seconds) of each numeric constructor keyword / XML attribute."""

_MAX_PER_SAMPLE: Final = 16  # random opportunities one sample takes at most


def _ranged(name: str, value: float) -> float:
    low, high = KEYWORD_RANGES[name]
    v = float(value)
    if not (math.isfinite(v) and low <= v <= high):
        raise MotionError(f"Nod: {name} must be between {low:g} and {high:g}, got {value}")
    return v


def _speaking_signal(value: SignalLike | None) -> Signal:
    return Const(0.0) if value is None else as_signal(value)


class Nod(AutomaticBehaviour):
    """Backchannel nods while the participant speaks (module docstring)."""

    kind: ClassVar[str] = "nod"
    parameter_specs: ClassVar[Sequence[ParameterSpec]] = (
        ParameterSpec(
            "probability", "chance of a nod per opportunity in speech", 0.0, 1.0, 0.4, "", 0.05
        ),
        ParameterSpec(
            "pause_probability", "chance of a nod at a participant pause", 0.0, 1.0, 0.5, "", 0.05
        ),
        ParameterSpec(
            "min_interval_s", "shortest time between two nods' starts", 0.5, 30.0, 2.0, "s", 0.1
        ),
        ParameterSpec("amplitude_deg", "procedural nod's pitch", 0.0, 20.0, 5.0, "deg", 0.5),
    )
    uses_rng = True

    def __init__(
        self,
        values: Mapping[str, float] | None = None,
        *,
        participant_speaking: SignalLike | None = None,
        character_speaking: SignalLike | None = None,
        clip: Motion | None = None,
        joints: Sequence[str] = ("neck", "head"),
        duration_s: float = 0.7,
        opportunity_s: float = 3.0,
        pause_s: float = 0.2,
        min_speech_s: float = 0.7,
        grace_s: float = 0.3,
        fade_s: float = 0.2,
        layout: ChannelLayout | None = None,
        decisions: DecisionLog | None = None,
        name: str | None = None,
    ) -> None:
        super().__init__(values, decisions=decisions, name=name)
        self.participant_speaking = _speaking_signal(participant_speaking)
        self.character_speaking = _speaking_signal(character_speaking)
        chain = tuple(str(j) for j in joints)
        bad = [j for j in chain if j not in HEAD_CHAIN_SHARES]
        if not chain or bad or len(set(chain)) != len(chain):
            raise MotionError(
                "Nod: joints must be distinct names from upperChest, neck, head; "
                f"got {' '.join(chain) or 'none'}"
            )
        self.joints = tuple(j for j in HEAD_CHAIN_SHARES if j in chain)
        total = sum(HEAD_CHAIN_SHARES[j] for j in self.joints)
        self._shares = np.array([HEAD_CHAIN_SHARES[j] / total for j in self.joints])
        self.clip = clip
        if clip is not None:
            if not (math.isfinite(clip.duration) and clip.duration >= 0.1):
                raise MotionError("Nod: the nod clip must last 0.1 s or more, not forever")
            self.duration_s = float(clip.duration)
        else:
            self.duration_s = _ranged("duration_s", duration_s)
        self.opportunity_s = _ranged("opportunity_s", opportunity_s)
        self.pause_s = _ranged("pause_s", pause_s)
        self.min_speech_s = _ranged("min_speech_s", min_speech_s)
        self.grace_s = _ranged("grace_s", grace_s)
        self.fade_s = _ranged("fade_s", fade_s)
        base = (layout or ChannelLayout.standard()).extended(self.joints)
        self.layout = union_layout([clip], base) if clip is not None else base
        if clip is not None:
            self.clip = adopt(clip, self.layout)  # a private copy when owned or moved
        self._layout_changed()
        self.on_restart()

    # ------------------------------------------------------------------ tree plumbing
    @property
    def children(self) -> Sequence[Motion]:
        """The nod clip, if one was given."""
        return () if self.clip is None else (self.clip,)

    @property
    def signals(self) -> Sequence[Signal]:
        """The participant's and the character's speaking signals."""
        return (self.participant_speaking, self.character_speaking)

    @property
    def duration(self) -> float:
        """Unbounded."""
        return math.inf

    def _layout_changed(self) -> None:
        lay = self.layout
        self._idx = np.array([lay.joint_index[j] for j in self.joints], dtype=np.intp)
        mask = np.zeros(lay.n_joints, dtype=bool)
        mask[self._idx] = True
        mask.setflags(write=False)
        self._joint_mask = mask
        self._morph_mask = np.zeros(lay.n_morphs, dtype=bool)
        self._morph_mask.setflags(write=False)
        self._weights = np.zeros(lay.n_morphs)
        self._weights.setflags(write=False)
        self._template = np.zeros((lay.n_joints, 4))
        self._template[:, 3] = 1.0

    def on_restart(self) -> None:
        """Forget the live state: no nod, no speech heard yet."""
        super().on_restart()
        self._t: float | None = None
        self._start: float | None = None  # the current nod, None: none
        self._last_start = -math.inf
        self._amplitude = 0.0
        self._stop_t: float | None = None  # when the character's speech began to fade it
        self._p_on = False
        self._run_start: float | None = None  # start of the current stretch of speech
        self._silence_start: float | None = None
        self._cue_taken = False
        self._speech = 0.0  # speaking time so far
        self._next_opportunity = float(self.rng.exponential(self.opportunity_s))

    # ------------------------------------------------------------------ decisions
    def _opportunity(self, t: float, cause: str, probability: float, blocked: bool) -> None:
        if blocked or not self.active or self._start is not None:
            return
        if t - self._last_start < self.parameter("min_interval_s"):
            return
        if not float(self.rng.random()) < probability:
            return
        self._start = self._last_start = t
        self._stop_t = None
        self._amplitude = self.parameter("amplitude_deg") * float(self.rng.uniform(0.8, 1.2))
        if self.clip is not None:
            self.clip.restart()
        self.decide(t, "nod", cause=cause)

    def _listen(self, t: float, dt: float, p_on: bool, c_on: bool) -> None:
        """Track the participant's speech and pauses, and take the opportunities."""
        if p_on:
            if not self._p_on and (
                self._run_start is None
                or self._silence_start is None
                or t - self._silence_start >= self.pause_s
            ):
                self._run_start = t  # a new stretch of speech
            self._silence_start = None
            if self._p_on:
                self._speech += min(dt, _STEP_MAX_S)
                if self._next_opportunity < self._speech - _STEP_MAX_S:
                    self._next_opportunity = self._speech
                for _ in range(_MAX_PER_SAMPLE):
                    if self._next_opportunity > self._speech:
                        break
                    self._next_opportunity += float(self.rng.exponential(self.opportunity_s))
                    self._opportunity(t, "random", self.parameter("probability"), c_on)
                else:
                    self._next_opportunity = self._speech + float(
                        self.rng.exponential(self.opportunity_s)
                    )
        else:
            if self._p_on:
                self._silence_start = t
                self._cue_taken = False
            silent = self._silence_start
            if silent is not None and not self._cue_taken and t - silent >= self.pause_s:
                self._cue_taken = True
                run = self._run_start
                if (
                    run is not None
                    and silent - run >= self.min_speech_s
                    and t - silent <= self.pause_s + self.grace_s
                ):
                    self._opportunity(t, "pause", self.parameter("pause_probability"), c_on)
        self._p_on = p_on

    # ------------------------------------------------------------------ sampling
    def _factor(self, t: float, c_on: bool) -> float:
        """How much of the current nod shows at ``t`` (1, fading after speech, 0 when over)."""
        start = self._start
        if start is None:
            return 0.0
        if t - start >= self.duration_s:
            self._start = None
            return 0.0
        if c_on and self._stop_t is None:
            self._stop_t = t
        if self._stop_t is None:
            return 1.0
        x = (t - self._stop_t) / self.fade_s
        if x >= 1.0:
            self._start = None
            return 0.0
        return 1.0 - smoothstep(x)

    def sample(self, t: float) -> Pose:
        """Advance to ``t`` (clamped to the previous sample) and return the nod's rotations."""
        t = float(t)
        prev = self._t
        if prev is not None and t < prev:
            t = prev
        self._t = t
        dt = 0.0 if prev is None else t - prev
        fade = self.enable_weight(t)
        p_on = self.participant_speaking.value(t) >= 0.5
        c_on = self.character_speaking.value(t) >= 0.5
        self._listen(t, dt, p_on, c_on)
        start = self._start
        factor = self._factor(t, c_on) * fade
        rot = self._template.copy()
        if start is not None and factor > 0.0:
            tau = t - start
            if self.clip is None:
                pitch = self._amplitude * nod_shape(tau / self.duration_s) * factor * _DEG
                half = 0.5 * pitch * self._shares
                rot[self._idx, 0] = np.sin(half)
                rot[self._idx, 3] = np.cos(half)
            else:
                pose = self.clip.sample(tau)
                defined = pose.joint_mask[self._idx]
                rows = self._idx[defined]
                if rows.size:
                    q = pose.rotations[rows]
                    rot[rows] = q if factor == 1.0 else quat.power(q, factor)
        return Pose(
            self.layout,
            rot,
            self._joint_mask,
            self._weights,
            self._morph_mask,
            any_joint=True,
            any_morph=False,
        )


# ---------------------------------------------------------------------- XML tag
_SECONDS: Final = (
    ("duration_s", POSITIVE, "procedural nod's length", 0.7),
    ("opportunity_s", POSITIVE, "mean speaking time between random opportunities", 3.0),
    ("pause_s", NONNEG, "silence that makes a pause cue", 0.2),
    ("min_speech_s", NONNEG, "speech needed before a pause counts", 0.7),
    ("grace_s", NONNEG, "how late after pause_s the cue is still taken", 0.3),
    ("fade_s", POSITIVE, "fade-out when the character starts speaking", 0.2),
)
"""The seconds attributes: name, value kind, doc (its range is added), default."""


def _range(name: str) -> str:
    low, high = KEYWORD_RANGES[name]
    return f"{low:g}–{high:g}"


def _check(node: Node) -> None:
    parameter_values(node, Nod.parameter_specs)
    if node.children and node.has("duration_s"):
        raise SpecError("the nod clip gives the length: leave out duration_s", "duration_s")
    for attr, (low, high) in KEYWORD_RANGES.items():
        value = node.values.get(attr)
        if value is not None and not low <= float(value) <= high:
            raise SpecError(f"must be between {low:g} and {high:g}", attr)
    joints = node.get("joints")
    if joints is not None:
        bad = [j for j in joints if j not in HEAD_CHAIN_SHARES]
        if bad or len(set(joints)) != len(joints):
            raise SpecError("must be distinct names from upperChest, neck, head", "joints")


def _speaking(b: Builder, node: Node, attr: str, default: str) -> Signal:
    if node.has(attr):
        return as_signal(b.signal_like(node, attr))
    return b.input(default, 0.0)


def _build(b: Builder, node: Node, decisions: DecisionLog) -> Motion:
    children = b.children(node)
    joints = node.get("joints")
    return Nod(
        parameter_values(node, Nod.parameter_specs),
        participant_speaking=_speaking(b, node, "participant_speaking", PARTICIPANT_SPEAKING),
        character_speaking=_speaking(b, node, "character_speaking", CHARACTER_SPEAKING),
        clip=children[0] if children else None,
        joints=("neck", "head") if joints is None else tuple(joints),
        layout=b.layout,
        decisions=decisions,
        name=node.name,
        **{name: float(node.get(name)) for name, *_ in _SECONDS},
    )


def xml_tags(decisions: DecisionLog) -> tuple[TagSpec, ...]:
    """Return the ``<Nod>`` tag, whose behaviours record their decisions into ``decisions``."""

    def build(b: Builder, node: Node) -> Motion:
        return _build(b, node, decisions)

    return (
        TagSpec(
            "Nod",
            "motion",
            "automatic",
            "Backchannel nods: while the participant speaks (`participant_speaking`, by "
            "default the `$participant.speaking` input) the character nods at random "
            "opportunities (`probability` each, one per `opportunity_s` of speech on average) "
            "and most often when the participant pauses for `pause_s` after `min_speech_s` of "
            "speech (`pause_probability`), at most one nod per `min_interval_s`, never while "
            "the character speaks (`character_speaking`, default `$character.speaking`); a nod "
            "in progress then fades out over `fade_s`.  The nod is a damped pitch oscillation "
            "of about `amplitude_deg` over `duration_s` on `joints`, or the child clip (its "
            "rotations of `joints`).  It always defines `joints` (rest between nods), so layer "
            "it with `Add` on top of idle and gaze motion.  Each nod is logged as a `nod` "
            "event; the parameters are live (`nod.probability` on the desk).  Live: time only "
            "moves forward.",
            attrs=(
                *parameter_attrs(Nod.parameter_specs),
                Attr(
                    "participant_speaking",
                    NUMBER,
                    "1 while the participant speaks (default $participant.speaking)",
                    signal=True,
                ),
                Attr(
                    "character_speaking",
                    NUMBER,
                    "1 while the character speaks (default $character.speaking)",
                    signal=True,
                ),
                Attr(
                    "joints",
                    NAMES,
                    "head chain, from upperChest neck head (default neck head)",
                    channels="joints",
                ),
                *(
                    Attr(name, kind, f"{doc} ({_range(name)})", default=default, units="s")
                    for name, kind, doc, default in _SECONDS
                ),
            ),
            children=Children(0, 1, doc="optional: a nod clip, played instead"),
            example='<Nod name="nod" probability="0.4" min_interval_s="2"/>',
            build=build,
            check=_check,
        ),
    )
