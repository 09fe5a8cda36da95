"""Automatic blinking: :class:`Blink`, random blinks at a conversational rate and at gaze shifts.

Both lids close together (the ``blink`` morph, or ``blinkLeft`` + ``blinkRight`` on a character
that only has those) at random intervals, sometimes twice in a row, and also when the gaze makes
a large shift (people blink with most large gaze shifts).  The output is the lid morph weights
only, so the motion layers over idle motion with ``Add`` or ``Override`` (``Override`` also
silences blinks the idle clip may carry).

Rate and intervals
------------------
``rate_per_min`` is the number of **lid closures** per minute (a double blink counts twice, as an
observer counting blinks would): 26 /min by default, the mean Bentivoglio et al. (1997) measured
in conversation; Doughty (2001) gives 10.5–32.5 /min as the conversational range.  The time from
the end of one blink (the second closure of a double blink) to the start of the next is

    ``min_interval_s`` + Gamma(shape ``interval_shape``, mean m)

with m chosen so that the mean start-to-start interval is ``60 · (1 + double_probability) /
rate_per_min`` seconds.  This is our modelling choice: inter-blink intervals are positive and
right-skewed, with very short ones rare; a gamma of shape 2 (coefficient of variation ≈ 0.7)
shifted by a minimum gap has that form, unlike the uniform periods of SmartBody (4–8 s) or
TalkingHead (1–8 s).  ``interval_shape=1`` gives a shifted exponential (memoryless) process.
When the blink itself lasts longer than the rate allows, m is kept at 0.05 s and the rate is not
reached.  Every blink (a random one or one at a gaze shift) restarts the interval, so frequent
gaze shifts raise the rate only a little.  A change of ``rate_per_min`` or
``double_probability`` takes effect at once: the remaining wait is rescaled to the new mean.

Blink at gaze shifts
--------------------
The :class:`~woz_app.behaviour.automatic.DecisionLog` shared with the gaze behaviour is read at
every sample: when its newest ``gaze`` decision has not been seen yet, takes effect at or before
the sample time, is less than 0.5 s old and has ``|amplitude_deg| >= gaze_shift_deg``, a blink
starts at the decision's time (not earlier than the previous sample, so the lids never jump),
with ``cause="gaze_shift"``, unless a blink is in progress or ended less than
``min_interval_s`` ago.  Gaze decisions already in the log when the behaviour (re)starts are
ignored.

Constructor keywords (XML attributes map onto them)
---------------------------------------------------
``Blink(values=None, *, morphs=("blink",), clip=None, close_s=0.06, hold_s=0.05, open_s=0.12,
min_interval_s=0.3, interval_shape=2.0, layout=None, decisions=None, name=None)``

``values``
    Live parameters by name (see :attr:`Blink.parameter_specs`): ``rate_per_min`` (1–60,
    default 26, closures per minute), ``double_probability`` (0–1, default 0.1: the share of
    blinks that are double), ``gaze_shift_deg`` (0–180°, default 25: the smallest gaze shift
    that brings a blink; 0 = every gaze decision with an amplitude) and ``enabled`` (1/0).
``morphs``
    The lid morphs, all driven with the same weight: ``("blink",)`` or
    ``("blinkLeft", "blinkRight")``; at least one, no duplicates.
``clip``
    Optional motion played for one closure instead of the procedural shape (Ada's ``blink``
    clip), from its time 0 to its duration (finite, at least 0.02 s); only its weights of
    ``morphs`` are used.  It should start and end with the lids open.  It is restarted at every
    closure.
``close_s``, ``hold_s``, ``open_s``
    The procedural closure in seconds: the lids close with a smoothstep over ``close_s``
    (0.01–1), stay shut ``hold_s`` (0–2) and open with a smoothstep over ``open_s`` (0.01–1);
    the defaults follow TalkingHead's 50 ms close / 100 ms open with a shorter hold, the lids
    closing faster than they open, as people's do.  The weight is continuous with zero slope at
    both ends.  Ignored with ``clip``.
``min_interval_s``
    Seconds (0–0.99) the lids stay open at least between two blinks (also the refractory time
    for gaze-shift blinks).  A double blink's two closures are 0.04 s apart.
``interval_shape``
    Shape of the gamma part of the interval (0.5–50, default 2).
``layout``
    The channel layout to build on (default the standard one; the morphs are added).
``decisions``, ``name``
    The shared decision log and the behaviour's name (default ``blink``).

Out-of-range keywords raise :class:`~woz_app.motion.errors.MotionError` (the XML tag names
the attribute); the ranges are :data:`KEYWORD_RANGES`.  One sample starts at most 16 random
blinks (a long step); beyond that the interval restarts.

Decisions: ``blink`` with ``double`` (bool) and ``cause`` (``"random"`` | ``"gaze_shift"``) at
the time the first closure starts.

Live state
----------
Sampling moves forward in time; a time earlier than the previous sample is clamped to it (the
same pose again, no new decisions).  The first sample after construction or :meth:`restart`
starts the interval.  A forward jump longer than 5 s does not replay the blinks it skipped: the
interval starts again at the new time.  While ``enabled`` is 0 no blink starts (a closure in
progress finishes, fading with the output over 0.3 s); switching on starts a fresh interval.
Every random number comes from the node's generator, so a seed reproduces every decision.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import Any, ClassVar, Final

import numpy as np

from woz_app.behaviour.automatic import (
    AutomaticBehaviour,
    Decision,
    DecisionLog,
    ParameterSpec,
)
from woz_app.behaviour.tag_parameters import parameter_attrs, parameter_values
from woz_app.motion.base import Motion, adopt, union_layout
from woz_app.motion.errors import MotionError
from woz_app.motion.ops import smoothstep
from woz_app.motion.pose import ChannelLayout, Pose
from woz_app.motion.xmlfile.build import Builder
from woz_app.motion.xmlfile.schema import Attr, Children, Node, SpecError, TagSpec
from woz_app.motion.xmlfile.values import NAMES, NONNEG, POSITIVE

__all__ = ["DOUBLE_GAP_S", "KEYWORD_RANGES", "Blink", "xml_tags"]

DOUBLE_GAP_S: Final = 0.04
"""Seconds between the two closures of a double blink (lids open)."""

_GAZE_STALE_S: Final = 0.5  # a gaze decision older than this is too late for a blink
_CATCH_UP_S: Final = 5.0  # longer forward jumps restart the interval instead of replaying it
_MIN_WAIT_S: Final = 0.05  # floor of the gamma part's mean


KEYWORD_RANGES: Final[Mapping[str, tuple[float, float]]] = MappingProxyType(
    {
        "close_s": (0.01, 1.0),
        "hold_s": (0.0, 2.0),
        "open_s": (0.01, 1.0),
        "min_interval_s": (0.0, 0.99),
        "interval_shape": (0.5, 50.0),
    }
)
"""The accepted range (inclusive) of each numeric constructor keyword / XML attribute."""

_MAX_PER_SAMPLE: Final = 16  # blinks started by one sample at most (then the interval restarts)


def _ranged(name: str, value: float) -> float:
    low, high = KEYWORD_RANGES[name]
    v = float(value)
    if not (math.isfinite(v) and low <= v <= high):
        raise MotionError(f"Blink: {name} must be between {low:g} and {high:g}, got {value}")
    return v


class Blink(AutomaticBehaviour):
    """Random blinks at a conversational rate and at large gaze shifts (module docstring)."""

    kind: ClassVar[str] = "blink"
    parameter_specs: ClassVar[Sequence[ParameterSpec]] = (
        ParameterSpec(
            "rate_per_min",
            "lid closures per minute (conversation ≈ 26, Bentivoglio 1997)",
            1.0,
            60.0,
            26.0,
            "/min",
            1.0,
        ),
        ParameterSpec(
            "double_probability", "share of blinks that are double", 0.0, 1.0, 0.1, "", 0.05
        ),
        ParameterSpec(
            "gaze_shift_deg", "smallest gaze shift that brings a blink", 0.0, 180.0, 25.0, "deg", 1
        ),
    )
    uses_rng = True

    def __init__(
        self,
        values: Mapping[str, float] | None = None,
        *,
        morphs: Sequence[str] = ("blink",),
        clip: Motion | None = None,
        close_s: float = 0.06,
        hold_s: float = 0.05,
        open_s: float = 0.12,
        min_interval_s: float = 0.3,
        interval_shape: float = 2.0,
        layout: ChannelLayout | None = None,
        decisions: DecisionLog | None = None,
        name: str | None = None,
    ) -> None:
        super().__init__(values, decisions=decisions, name=name)
        names = tuple(str(m) for m in morphs)
        if not names or len(set(names)) != len(names):
            raise MotionError(
                f"Blink: morphs must be one or more distinct names, got {' '.join(names) or 'none'}"
            )
        self.morphs = names
        self.close_s = _ranged("close_s", close_s)
        self.hold_s = _ranged("hold_s", hold_s)
        self.open_s = _ranged("open_s", open_s)
        self.min_interval_s = _ranged("min_interval_s", min_interval_s)
        self.interval_shape = _ranged("interval_shape", interval_shape)
        self.clip = clip
        if clip is not None:
            if not (math.isfinite(clip.duration) and clip.duration >= 0.02):
                raise MotionError("Blink: the blink clip must last 0.02 s or more, not forever")
            self.closure_s = float(clip.duration)
        else:
            self.closure_s = self.close_s + self.hold_s + self.open_s
        base = (layout or ChannelLayout.standard()).extended((), names)
        self.layout = union_layout([clip], base) if clip is not None else base
        if clip is not None:
            self.clip = adopt(clip, self.layout)  # a private copy when owned or moved
        self._layout_changed()
        self.on_restart()

    # ------------------------------------------------------------------ tree plumbing
    @property
    def children(self) -> Sequence[Motion]:
        """The blink clip, if one was given."""
        return () if self.clip is None else (self.clip,)

    @property
    def duration(self) -> float:
        """Unbounded."""
        return math.inf

    def _layout_changed(self) -> None:
        lay = self.layout
        self._idx = np.array([lay.morph_index[m] for m in self.morphs], dtype=np.intp)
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
        """Forget the live state: the next sample starts a fresh interval."""
        super().on_restart()
        self._t: float | None = None  # time of the latest sample
        self._start: float | None = None  # start of the latest blink
        self._double = False
        self._free_at = -math.inf  # earliest start of the next blink
        self._next: float | None = None  # start of the next random blink
        self._wait_from = 0.0  # the gamma wait runs from here ...
        self._wait = 0.0  # ... for this long
        self._wait_mean = 1.0  # the mean it was drawn with
        self._gaze_seen: Decision | None = self.decisions.latest("gaze")

    # ------------------------------------------------------------------ timing
    @property
    def event_s(self) -> float:
        """Seconds one blink lasts: one closure, or two and the gap for a double blink."""
        return self.closure_s * (2.0 if self._double else 1.0) + (
            DOUBLE_GAP_S if self._double else 0.0
        )

    def mean_wait_s(self) -> float:
        """Mean of the gamma part of the interval for the current parameters (seconds)."""
        p = self.parameter("double_probability")
        rate = self.parameter("rate_per_min")
        mean_event = self.closure_s + p * (self.closure_s + DOUBLE_GAP_S)
        mean_interval = 60.0 * (1.0 + p) / rate
        return max(_MIN_WAIT_S, mean_interval - mean_event - self.min_interval_s)

    def _schedule(self, start: float) -> None:
        self._wait_mean = self.mean_wait_s()
        shape = self.interval_shape
        self._wait = float(self.rng.gamma(shape, self._wait_mean / shape))
        self._wait_from = start
        self._next = start + self._wait

    def _parameter_changed(self, name: str) -> None:
        if name not in ("rate_per_min", "double_probability"):
            return
        if self._next is None or self._t is None:
            return
        new_mean = self.mean_wait_s()
        elapsed = max(0.0, self._t - self._wait_from)
        remaining = self._wait - elapsed
        if remaining > 0.0:
            self._wait = elapsed + remaining * new_mean / self._wait_mean
            self._next = self._wait_from + self._wait
        self._wait_mean = new_mean

    def _begin(self, t0: float, cause: str) -> None:
        self._double = bool(self.rng.random() < self.parameter("double_probability"))
        self._start = t0
        self._free_at = t0 + self.event_s + self.min_interval_s
        if self.clip is not None:
            self.clip.restart()
        self.decide(t0, "blink", double=self._double, cause=cause)
        self._schedule(self._free_at)

    def _check_gaze(self, t: float, prev: float) -> None:
        latest = self.decisions.latest("gaze")
        if latest is None or latest is self._gaze_seen or latest.t > t:
            return  # nothing new (a decision taking effect later waits for its time)
        self._gaze_seen = latest
        amplitude = latest.fields.get("amplitude_deg")
        if isinstance(amplitude, bool) or not isinstance(amplitude, float | int):
            return
        if not abs(float(amplitude)) >= self.parameter("gaze_shift_deg"):
            return  # (NaN amplitudes land here too)
        if not self.active or latest.t < t - _GAZE_STALE_S:
            return
        t0 = max(latest.t, prev)
        if t0 < self._free_at:
            return  # a blink is in progress or just happened
        self._begin(t0, "gaze_shift")

    # ------------------------------------------------------------------ sampling
    def _closure(self, tau: float) -> float:
        if tau <= 0.0 or tau >= self.closure_s:
            return 0.0
        if tau < self.close_s:
            return smoothstep(tau / self.close_s)
        tau -= self.close_s
        if tau <= self.hold_s:
            return 1.0
        return 1.0 - smoothstep((tau - self.hold_s) / self.open_s)

    def _lids(self, t: float) -> np.ndarray[Any, np.dtype[np.float64]] | float:
        """Lid weight(s) at ``t`` of the latest blink (a float, or per morph with a clip)."""
        if self._start is None:
            return 0.0
        tau = t - self._start
        if self._double and tau >= self.closure_s + DOUBLE_GAP_S:
            tau -= self.closure_s + DOUBLE_GAP_S
        if tau <= 0.0 or tau >= self.closure_s:
            return 0.0
        if self.clip is None:
            return self._closure(tau)
        pose = self.clip.sample(tau)
        out: np.ndarray[Any, np.dtype[np.float64]] = np.where(
            pose.morph_mask[self._idx], pose.weights[self._idx], 0.0
        )
        return out

    def sample(self, t: float) -> Pose:
        """Advance to ``t`` (clamped to the previous sample) and return the lid weights."""
        t = float(t)
        prev = self._t
        if prev is not None and t < prev:
            t = prev
        self._t = t
        fade = self.enable_weight(t)
        if self.active:
            if self._next is None:
                self._schedule(max(t, self._free_at))
            self._check_gaze(t, t if prev is None else prev)
            assert self._next is not None
            if self._next < t - _CATCH_UP_S:
                self._schedule(max(t, self._free_at))
            for _ in range(_MAX_PER_SAMPLE):
                if self._next > t:
                    break
                self._begin(self._next, "random")
            else:
                self._schedule(max(t, self._free_at))
        else:
            self._next = None
            latest = self.decisions.latest("gaze")
            if latest is not None and latest.t <= t:
                self._gaze_seen = latest
        weights = np.zeros(self.layout.n_morphs)
        lids = self._lids(t)
        weights[self._idx] = lids * fade if fade != 1.0 else lids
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
_SHAPE_ATTRS: Final = ("close_s", "hold_s", "open_s")


def _check(node: Node) -> None:
    parameter_values(node, Blink.parameter_specs)
    if node.children:
        for attr in _SHAPE_ATTRS:
            if node.has(attr):
                raise SpecError("the blink clip gives the shape: leave out " + attr, attr)
    for attr, (low, high) in KEYWORD_RANGES.items():
        value = node.values.get(attr)
        if value is not None and not low <= float(value) <= high:
            raise SpecError(f"must be between {low:g} and {high:g}", attr)


def _build(b: Builder, node: Node, decisions: DecisionLog) -> Motion:
    children = b.children(node)
    morphs = node.get("morphs")
    return Blink(
        parameter_values(node, Blink.parameter_specs),
        morphs=("blink",) if morphs is None else tuple(morphs),
        clip=children[0] if children else None,
        close_s=float(node.get("close_s")),
        hold_s=float(node.get("hold_s")),
        open_s=float(node.get("open_s")),
        min_interval_s=float(node.get("min_interval_s")),
        interval_shape=float(node.get("interval_shape")),
        layout=b.layout,
        decisions=decisions,
        name=node.name,
    )


def xml_tags(decisions: DecisionLog) -> tuple[TagSpec, ...]:
    """Return the ``<Blink>`` tag, whose behaviours record their decisions into ``decisions``."""

    def build(b: Builder, node: Node) -> Motion:
        return _build(b, node, decisions)

    return (
        TagSpec(
            "Blink",
            "motion",
            "automatic",
            "Automatic blinking: both lids (`morphs`, default `blink`; "
            '`morphs="blinkLeft blinkRight"` for separate lids) close at random intervals, '
            "`rate_per_min` closures a minute (26 in conversation, Bentivoglio 1997), sometimes "
            "twice in a row (`double_probability`), and at every gaze shift of at least "
            "`gaze_shift_deg` that the `<Gaze>` behaviour decides.  The lids stay open at least "
            "`min_interval_s`; the rest of the interval is gamma distributed "
            "(`interval_shape`).  A closure is procedural (`close_s`, `hold_s`, `open_s`) or "
            "the child clip.  It defines only the lid morphs, so layer it with `Add` or "
            "`Override` over idle motion.  Each blink is logged as a `blink` event; the "
            "parameters are live (`blink.rate_per_min` on the desk).  Live: time only moves "
            "forward.",
            attrs=(
                *parameter_attrs(Blink.parameter_specs),
                Attr(
                    "morphs",
                    NAMES,
                    "lid morphs, all driven alike (default blink)",
                    channels="morphs",
                ),
                Attr("close_s", POSITIVE, "lids closing, smoothstep (0.01–1)", 0.06, units="s"),
                Attr("hold_s", NONNEG, "lids shut (0–2)", default=0.05, units="s"),
                Attr("open_s", POSITIVE, "lids opening, smoothstep (0.01–1)", 0.12, units="s"),
                Attr(
                    "min_interval_s",
                    NONNEG,
                    "shortest open time between blinks (0–0.99)",
                    default=0.3,
                    units="s",
                ),
                Attr(
                    "interval_shape",
                    POSITIVE,
                    "gamma shape of the random part of the interval (0.5–50; 1: exponential)",
                    default=2.0,
                ),
            ),
            children=Children(0, 1, doc="optional: a clip of one closure, used instead"),
            example='<Blink name="blink" rate_per_min="20" double_probability="0.1"/>',
            build=build,
            check=_check,
        ),
    )
