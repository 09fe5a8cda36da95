"""Automatic smiling: :class:`Smile`, occasional smiles with an envelope in and out.

Now and then the character smiles: the ``happy`` morph (or another) rises with a smoothstep
over ``attack_s``, holds, and falls with a smoothstep over ``release_s``.  While the character
speaks (input ``character.speaking`` = 1) no smile starts and a smile in progress releases from
wherever it is, when ``suppress_while_speaking`` says so (the default: most characters'
``happy`` expression fights the visemes for the mouth).  The output is the one morph weight,
so the motion layers over idle motion with ``Add``.

Timing
------
Smiles are rare, independent events: the pause from the end of one smile to the start of the
next is ``min_interval_s`` + Exponential(mean m), with m chosen so that the mean start-to-start
interval is ``60 / rate_per_min`` seconds given the mean smile length (``attack_s + hold_s +
release_s``); m is kept at 0.5 s when the smiles are too long for the rate, which is then not
reached.  A smile due while the character speaks is skipped (no decision) and a new interval
starts then, so speech lowers the rate.  A change of ``rate_per_min`` (or of the envelope)
rescales the remaining wait to the new mean; ``rate_per_min=0`` stops smiling until it is
raised again.

Each smile varies: its peak weight is ``intensity · (1 + variation · N(0, 1))`` and its hold
``hold_s · (1 + variation · N(0, 1))``, both clamped (weight to 0..1, hold to >= 0).

Constructor keywords (XML attributes map onto them)
---------------------------------------------------
``Smile(values=None, *, morph="happy", speaking=None, suppress_while_speaking=True,
variation=0.2, min_interval_s=2.0, layout=None, decisions=None, name=None)``

``values``
    Live parameters by name (:attr:`Smile.parameter_specs`): ``rate_per_min`` (0–10, default
    2.5 smiles a minute), ``intensity`` (0–1, default 0.6: the mean peak weight),
    ``attack_s`` (0.05–5, default 0.5), ``hold_s`` (0–30, default 1.5), ``release_s`` (0.05–5,
    default 0.8) and ``enabled`` (1/0).  A change of the envelope applies from the next smile.
``morph``
    The smile morph (default ``happy``).
``speaking``
    A signal (or number) that is >= 0.5 while the character speaks: in a behaviour file the
    ``character.speaking`` input unless the ``speaking`` attribute says otherwise; in Python
    ``None`` means never.  A NaN reads as not speaking.
``suppress_while_speaking``
    Whether speech stops smiles (default true).  When false ``speaking`` is not read.
``variation``
    Relative standard deviation (0–1) of each smile's peak weight and hold.
``min_interval_s``
    Seconds (0–600) without a smile between two smiles.
``layout``, ``decisions``, ``name``
    The channel layout to build on, the shared decision log and the name (default ``smile``).

Decisions: ``smile`` with ``weight`` (the peak) and ``duration_s`` (attack + hold + release as
planned) at the smile's start, a sample time.

Live state
----------
Sampling moves forward in time; a time earlier than the previous sample is clamped to it.  The
first sample after construction or :meth:`restart` starts the interval; a forward jump longer
than 30 s starts a fresh interval instead of replaying the smiles it skipped.  While
``enabled`` is 0 no smile starts (one in progress goes on, faded with the output over 0.3 s).
Every random number comes from the node's generator, so a seed reproduces every decision.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import ClassVar, Final

import numpy as np

from woz_app.behaviour.automatic import (
    CHARACTER_SPEAKING,
    ENABLED,
    AutomaticBehaviour,
    DecisionLog,
    ParameterSpec,
)
from woz_app.behaviour.tag_parameters import parameter_attrs, parameter_values
from woz_app.motion.base import Motion
from woz_app.motion.errors import MotionError
from woz_app.motion.ops import smoothstep
from woz_app.motion.pose import ChannelLayout, Pose
from woz_app.motion.signals import Const, Signal, SignalLike, as_signal
from woz_app.motion.xmlfile.build import Builder
from woz_app.motion.xmlfile.schema import Attr, Node, SpecError, TagSpec
from woz_app.motion.xmlfile.values import BOOL, NAME, NONNEG, NUMBER

__all__ = ["KEYWORD_RANGES", "Smile", "xml_tags"]

_CATCH_UP_S: Final = 30.0  # longer forward jumps restart the interval
_MIN_WAIT_S: Final = 0.5  # floor of the exponential part's mean


KEYWORD_RANGES: Final[Mapping[str, tuple[float, float]]] = MappingProxyType(
    {"variation": (0.0, 1.0), "min_interval_s": (0.0, 600.0)}
)
"""The accepted range (inclusive) of each numeric constructor keyword / XML attribute."""


def _ranged(name: str, value: float) -> float:
    low, high = KEYWORD_RANGES[name]
    v = float(value)
    if not (math.isfinite(v) and low <= v <= high):
        raise MotionError(f"Smile: {name} must be between {low:g} and {high:g}, got {value}")
    return v


class Smile(AutomaticBehaviour):
    """Occasional smiles, released while the character speaks (module docstring)."""

    kind: ClassVar[str] = "smile"
    parameter_specs: ClassVar[Sequence[ParameterSpec]] = (
        ParameterSpec("rate_per_min", "smiles per minute", 0.0, 10.0, 2.5, "/min", 0.5),
        ParameterSpec("intensity", "mean peak weight of a smile", 0.0, 1.0, 0.6, "", 0.05),
        ParameterSpec("attack_s", "a smile's rise", 0.05, 5.0, 0.5, "s", 0.1),
        ParameterSpec("hold_s", "a smile's mean hold at its peak", 0.0, 30.0, 1.5, "s", 0.1),
        ParameterSpec("release_s", "a smile's fall", 0.05, 5.0, 0.8, "s", 0.1),
    )
    uses_rng = True

    def __init__(
        self,
        values: Mapping[str, float] | None = None,
        *,
        morph: str = "happy",
        speaking: SignalLike | None = None,
        suppress_while_speaking: bool = True,
        variation: float = 0.2,
        min_interval_s: float = 2.0,
        layout: ChannelLayout | None = None,
        decisions: DecisionLog | None = None,
        name: str | None = None,
    ) -> None:
        super().__init__(values, decisions=decisions, name=name)
        if not str(morph):
            raise MotionError("Smile: morph must be a name")
        self.morph = str(morph)
        self.speaking: Signal = Const(0.0) if speaking is None else as_signal(speaking)
        self.suppress_while_speaking = bool(suppress_while_speaking)
        self.variation = _ranged("variation", variation)
        self.min_interval_s = _ranged("min_interval_s", min_interval_s)
        self.layout = (layout or ChannelLayout.standard()).extended((), (self.morph,))
        self._layout_changed()
        self.on_restart()

    # ------------------------------------------------------------------ tree plumbing
    @property
    def signals(self) -> Sequence[Signal]:
        """The speaking signal."""
        return (self.speaking,)

    @property
    def duration(self) -> float:
        """Unbounded."""
        return math.inf

    def _layout_changed(self) -> None:
        lay = self.layout
        self._idx = lay.morph_index[self.morph]
        mask = np.zeros(lay.n_morphs, dtype=bool)
        mask[self._idx] = True
        mask.setflags(write=False)
        self._morph_mask = mask
        self._joint_mask = np.zeros(lay.n_joints, dtype=bool)
        self._joint_mask.setflags(write=False)
        rot = np.zeros((lay.n_joints, 4))
        rot[:, 3] = 1.0
        rot.setflags(write=False)
        self._rotations = rot

    def on_restart(self) -> None:
        """Forget the live state: no smile, the next sample starts a fresh interval."""
        super().on_restart()
        self._t: float | None = None
        self._start: float | None = None  # the current smile, None: none
        self._peak = 0.0
        self._attack = 1.0
        self._release = 1.0
        self._release_t = 0.0  # when the release starts
        self._release_from = 0.0  # the weight it starts from
        self._free_at = -math.inf  # earliest start of the next smile
        self._next: float | None = None
        self._wait_from = 0.0
        self._wait = 0.0
        self._wait_mean = 1.0

    # ------------------------------------------------------------------ timing
    def mean_wait_s(self) -> float:
        """Mean of the exponential part of the interval (seconds; inf at rate 0)."""
        rate = self.parameter("rate_per_min")
        if rate <= 0.0:
            return math.inf
        length = self.parameter("attack_s") + self.parameter("hold_s")
        length += self.parameter("release_s")
        return max(_MIN_WAIT_S, 60.0 / rate - length - self.min_interval_s)

    def _schedule(self, start: float) -> None:
        self._wait_mean = self.mean_wait_s()
        if math.isinf(self._wait_mean):
            self._wait = math.inf
        else:
            self._wait = float(self.rng.exponential(self._wait_mean))
        self._wait_from = start
        self._next = start + self._wait

    def _parameter_changed(self, name: str) -> None:
        if name == ENABLED or name == "intensity" or self._next is None or self._t is None:
            return
        new_mean = self.mean_wait_s()
        if math.isinf(self._wait_mean) or math.isinf(new_mean):
            if new_mean != self._wait_mean:
                self._schedule(max(self._t, self._free_at))
            return
        elapsed = max(0.0, self._t - self._wait_from)
        remaining = self._wait - elapsed
        if remaining > 0.0:
            self._wait = elapsed + remaining * new_mean / self._wait_mean
            self._next = self._wait_from + self._wait
        self._wait_mean = new_mean

    def _speaks(self, t: float) -> bool:
        return self.suppress_while_speaking and self.speaking.value(t) >= 0.5

    def _begin(self, t: float) -> None:
        rng = self.rng
        v = self.variation
        peak = self.parameter("intensity") * (1.0 + v * float(rng.standard_normal()))
        hold = self.parameter("hold_s") * (1.0 + v * float(rng.standard_normal()))
        self._peak = min(1.0, max(0.0, peak))
        self._attack = self.parameter("attack_s")
        self._release = self.parameter("release_s")
        hold = max(0.0, hold)
        self._start = t
        self._release_t = t + self._attack + hold
        self._release_from = self._peak
        self._free_at = self._release_t + self._release + self.min_interval_s
        self.decide(t, "smile", weight=self._peak, duration_s=self._attack + hold + self._release)
        self._schedule(self._free_at)

    def _envelope(self, t: float) -> float:
        if self._start is None:
            return 0.0
        if t >= self._release_t:
            x = (t - self._release_t) / self._release
            if x >= 1.0:
                self._start = None
                return 0.0
            return self._release_from * (1.0 - smoothstep(x))
        return self._peak * smoothstep((t - self._start) / self._attack)

    # ------------------------------------------------------------------ sampling
    def sample(self, t: float) -> Pose:
        """Advance to ``t`` (clamped to the previous sample) and return the smile weight."""
        t = float(t)
        prev = self._t
        if prev is not None and t < prev:
            t = prev
        self._t = t
        fade = self.enable_weight(t)
        speaking = self._speaks(t)
        if speaking and self._start is not None and t < self._release_t:
            # speech starts: release from the weight reached so far
            self._release_from = self._envelope(t)
            self._release_t = t
            self._free_at = t + self._release + self.min_interval_s
        if self.active:
            if self._next is None:
                self._schedule(max(t, self._free_at))
            assert self._next is not None
            if self._next < t - _CATCH_UP_S:
                self._schedule(max(t, self._free_at))
            if self._next <= t:
                if speaking:
                    self._schedule(max(t, self._free_at))  # skipped: speech goes on
                elif t >= self._free_at:
                    self._begin(t)
        else:
            self._next = None
        weights = np.zeros(self.layout.n_morphs)
        weights[self._idx] = self._envelope(t) * fade
        return Pose(
            self.layout,
            self._rotations,
            self._joint_mask,
            weights,
            self._morph_mask,
            any_joint=False,
            any_morph=True,
        )


# ---------------------------------------------------------------------- XML tag
def _check(node: Node) -> None:
    parameter_values(node, Smile.parameter_specs)
    for attr, (low, high) in KEYWORD_RANGES.items():
        value = node.values.get(attr)
        if value is not None and not low <= float(value) <= high:
            raise SpecError(f"must be between {low:g} and {high:g}", attr)
    if not node.get("suppress_while_speaking") and node.has("speaking"):
        raise SpecError("speaking is only read with suppress_while_speaking", "speaking")


def _build(b: Builder, node: Node, decisions: DecisionLog) -> Motion:
    suppress = bool(node.get("suppress_while_speaking"))
    speaking: Signal | None = None
    if suppress:
        speaking = (
            as_signal(b.signal_like(node, "speaking"))
            if node.has("speaking")
            else b.input(CHARACTER_SPEAKING, 0.0)
        )
    return Smile(
        parameter_values(node, Smile.parameter_specs),
        morph=str(node.get("morph")),
        speaking=speaking,
        suppress_while_speaking=suppress,
        variation=float(node.get("variation")),
        min_interval_s=float(node.get("min_interval_s")),
        layout=b.layout,
        decisions=decisions,
        name=node.name,
    )


def xml_tags(decisions: DecisionLog) -> tuple[TagSpec, ...]:
    """Return the ``<Smile>`` tag, whose behaviours record their decisions into ``decisions``."""

    def build(b: Builder, node: Node) -> Motion:
        return _build(b, node, decisions)

    return (
        TagSpec(
            "Smile",
            "motion",
            "automatic",
            "Occasional smiles: `rate_per_min` a minute on average, each rising over "
            "`attack_s`, holding about `hold_s` and falling over `release_s` (smoothsteps) on "
            "the `morph` expression, with a peak near `intensity`.  While the character speaks "
            "(`speaking`, by default the `$character.speaking` input) no smile starts and one "
            "in progress releases, unless `suppress_while_speaking` is false.  It defines only "
            "its morph, so layer it with `Add` over idle motion.  Each smile is logged as a "
            "`smile` event; the parameters are live (`smile.rate_per_min` on the desk).  Live: "
            "time only moves forward.",
            attrs=(
                *parameter_attrs(Smile.parameter_specs),
                Attr("morph", NAME, "the smile expression", default="happy", channels="morphs"),
                Attr(
                    "speaking",
                    NUMBER,
                    "1 while the character speaks (default $character.speaking)",
                    signal=True,
                ),
                Attr(
                    "suppress_while_speaking",
                    BOOL,
                    "speech stops smiles",
                    default=True,
                ),
                Attr(
                    "variation",
                    NONNEG,
                    "relative spread of each smile's peak and hold (0–1)",
                    default=0.2,
                ),
                Attr(
                    "min_interval_s",
                    NONNEG,
                    "shortest time without a smile between two (0–600)",
                    default=2.0,
                    units="s",
                ),
            ),
            example='<Smile name="smile" rate_per_min="2" intensity="0.5"/>',
            build=build,
            check=_check,
        ),
    )
