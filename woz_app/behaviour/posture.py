"""Posture: shift between standing postures, mirroring the participant's shifts after a delay.

:class:`Posture` is a small state machine over a ``neutral`` stance and the posture clips it
is given (Ada's ``posture_weight_left``, ``posture_weight_right``, ``posture_hands_clasped``):

* **Mimicry.**  A participant posture shift (the input ``participant.posture_shift`` is a
  *count*; a new shift is the count going up) makes the character shift too, after a delay
  drawn uniformly from ``[delay_min_s, delay_max_s]`` (1–4 s by default; head-movement
  mimicry at a 4 s delay went unnoticed and made an agent more persuasive, Bailenson & Yee
  2005, ``reference/peers.md`` §7(c); Piavca's ``PositionShiftResponse`` did this with a
  refractory period, ``reference/piavca.md`` §4.3).  One response per burst: a participant
  shift seen while a response is pending is ignored.
* **Refractory period.**  No shift starts less than ``refractory_s`` after the previous one.
  A response that would fall inside it is postponed to its end, or dropped when that is later
  than ``delay_max_s`` after the participant's shift (so every response keeps the delay
  window).
* **Spontaneous shifts** at a mean rate of ``spontaneous_per_min``: after each shift the next
  spontaneous one comes ``refractory_s`` plus an exponential wait of mean
  ``60 / spontaneous_per_min − refractory_s`` later, so the long-run rate is the parameter
  (capped at ``60 / refractory_s``); the first comes after an exponential wait of mean
  ``60 / spontaneous_per_min``.  0 disables them.  A rate changed live re-draws the wait.
* **Steps first.**  A shift due while a ``proxemic_step`` of the shared decision log plays
  (its ``duration_s``) waits for the step's end (a spontaneous one always; a response only
  within its delay window), so the legs do one thing at a time.
* Each shift goes to another posture (uniformly among the others; ``neutral`` is one of them
  unless ``neutral=False``) and is a ``posture_shift`` decision.

The clips and their root
------------------------
Ada's posture clips are 5 s *in–hold–out* clips: from the idle pose (0 s) into the posture
(1 s), held still (1–4 s), back to the idle pose (5 s); their root moves sideways
(``posture_weight_left`` +3.5 cm in X, ``posture_weight_right`` −3.5 cm, ``hands_clasped``
+1 cm) and 4 mm down with the knee bend, with no rotation.  They are not loops.  A posture is
therefore entered by playing its clip from the start to ``hold_fraction`` of its length
(2.5 s of 5: the in-motion, then stillness) and **held** there until the next shift; the
switch between postures is a :class:`~woz_app.motion.transition.Fade` cross-fade over
``blend_s`` from the current output (with its velocity) into the new posture's in-motion.

Output and composition with proxemics
-------------------------------------
The pose is a **layer of deltas** from the clip's first frame (the idle pose): joint rotations
``q(u) · q(0)⁻¹`` on every joint a posture clip keys (identity for ``neutral``), and a small
root offset ``r(u) − r(0)`` (plus the root rotation relative to the first frame, identity for
Ada) rotated into the character's heading (the input ``character.heading_deg``, the previous
frame's heading).  Put it in an ``Add`` with the proxemics root and the idle motion
(``<Add><Proxemics …/><Posture …/><Loop><Use name="idle"/></Loop></Add>``): ``Add`` adds root
positions, so the posture's sideways weight shift rides on wherever proxemics has moved the
character and stays sideways after it turned, and the joint deltas compose onto the idle's
(``delta · q_idle``: exact when the idle stands in the clips' starting pose).  Do not use it
under ``Override``: its identity deltas would replace the idle's joints.

Constructor keywords (XML attributes map onto them)
---------------------------------------------------
``Posture(postures, shifts=0.0, heading=0.0, values=None, *, decisions=None, name=None,
neutral=True, hold_fraction=0.5, blend_s=1.0, layout=None)``

``postures``
    Name → motion, or a sequence of named motions (``motion.name``): the posture clips,
    each finite (length > 0).  ``neutral`` is reserved for the idle stance.
``shifts``
    Number or signal: the participant's posture-shift count (a NaN reads as no change; a
    count going down is taken as the detector's reset, not as a shift).  The first sample
    sets the baseline, so a count already above 0 is no shift.
``heading``
    Number or signal: the character's heading in degrees about +Y (0 = facing +Z), used to
    turn the root offset into the character's frame.
``values``
    Live parameters (below).
``neutral``
    Whether shifts may go back to the neutral stance (the start state either way).
``hold_fraction``
    In ``(0, 1]``: where in each clip its posture is held (fraction of its length).
``blend_s``
    ≥ 0 seconds: the cross-fade between postures (0: hard switches, which pop).

Live parameters (``posture.<name>`` on the desk)
------------------------------------------------
``delay_min_s``, ``delay_max_s`` (s, 0–30, defaults 1 and 4; swapped when given the wrong way
round), ``refractory_s`` (s, 0–120, default 8), ``spontaneous_per_min`` (/min, 0–10, default
0.5), ``enabled``.  ``enabled = 0`` cancels a pending response and fades back to neutral over
``blend_s`` (no decision); participant shifts while off are not answered; switching on again
starts from neutral and re-draws the spontaneous wait.

XML
---
:func:`xml_tags` gives ``<Posture>``: its attributes are the live parameters and the keywords
above; ``shifts`` / ``heading`` default to the shared inputs ``participant.posture_shift`` /
``character.heading_deg``; its children are the posture clips, named by ``posture=`` or by
their own name (a ``<Keyframes src="clips/posture_weight_left.clip.json"/>`` is
``posture_weight_left``)::

    <Posture name="posture" refractory_s="8">
      <Keyframes src="clips/posture_weight_left.clip.json"/>
      <Keyframes src="clips/posture_weight_right.clip.json"/>
      <Keyframes src="clips/posture_hands_clasped.clip.json"/>
    </Posture>

Live state
----------
Stateful and random (seeded by the tree, ``uses_rng``): sample with non-decreasing times (an
earlier time is clamped to the latest one).  Shifts start at their exact due time even when
sampled later (the fade is captured there).  :meth:`restart` returns to neutral with no
pending response and fresh draws.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, ClassVar, Final

import numpy as np
import numpy.typing as npt

from woz_app.behaviour.automatic import (
    CHARACTER_HEADING,
    PARTICIPANT_POSTURE_SHIFT,
    AutomaticBehaviour,
    DecisionLog,
    ParameterSpec,
)
from woz_app.behaviour.tag_parameters import parameter_attrs, parameter_values
from woz_app.motion import Motion, MotionError, Pose, quat
from woz_app.motion.base import adopt_all
from woz_app.motion.pose import BoolArray, ChannelLayout, FloatArray
from woz_app.motion.signals import Signal, SignalLike, as_signal
from woz_app.motion.transition import Fade
from woz_app.motion.xmlfile.build import Builder
from woz_app.motion.xmlfile.schema import Attr, Children, Node, SpecError, TagSpec
from woz_app.motion.xmlfile.values import BOOL, NAME, NONNEG, NUMBER

__all__ = ["NEUTRAL", "Posture", "xml_tags"]

NEUTRAL: Final = "neutral"
"""The name of the idle stance (no delta), the start state."""

STEP_DECISION: Final = "proxemic_step"
"""The decision type whose ``duration_s`` a shift waits for."""

_DEG: Final = math.pi / 180.0
_MAX_EVENTS_PER_SAMPLE: Final = 10_000


class _PostureClip:
    """One posture clip and its first frame, for the deltas."""

    def __init__(self, name: str, motion: Motion, hold_fraction: float) -> None:
        d = motion.duration
        if not (math.isfinite(d) and d > 0.0):
            raise MotionError(f"Posture: the clip of {name!r} must have a finite length > 0")
        self.name = name
        self.motion = motion
        self.hold_at = float(d) * hold_fraction
        first = motion.sample(0.0)
        self.has_root = first.has_root
        self.r0 = np.array(first.root_position, dtype=np.float64)
        self.q0_inv = quat.conj(np.asarray(first.root_rotation, dtype=np.float64))
        self._layout: ChannelLayout | None = None
        self.joints: npt.NDArray[np.intp] = np.zeros(0, dtype=np.intp)
        self.j0_inv: FloatArray = np.zeros((0, 4))
        self.ensure_layout()

    def ensure_layout(self) -> None:
        """Recompute the joint indices once the clip moved onto another layout."""
        if self._layout is self.motion.layout:
            return
        first = self.motion.sample(0.0)
        self.joints = np.flatnonzero(first.joint_mask).astype(np.intp)
        self.j0_inv = quat.conj(first.rotations[self.joints])
        self._layout = self.motion.layout


class Posture(AutomaticBehaviour):
    """A posture state machine answering the participant's shifts (module docstring)."""

    kind: ClassVar[str] = "posture"
    uses_rng: ClassVar[bool] = True
    parameter_specs: ClassVar[Sequence[ParameterSpec]] = (
        ParameterSpec(
            "delay_min_s", "shortest delay after a participant shift", 0.0, 30.0, 1.0, "s", 0.1
        ),
        ParameterSpec(
            "delay_max_s", "longest delay after a participant shift", 0.0, 30.0, 4.0, "s", 0.1
        ),
        ParameterSpec("refractory_s", "least time between two shifts", 0.0, 120.0, 8.0, "s", 0.5),
        ParameterSpec(
            "spontaneous_per_min",
            "mean rate of shifts without a participant shift",
            0.0,
            10.0,
            0.5,
            "/min",
            0.1,
        ),
    )

    def __init__(
        self,
        postures: Mapping[str, Motion] | Sequence[Motion],
        shifts: SignalLike = 0.0,
        heading: SignalLike = 0.0,
        values: Mapping[str, float] | None = None,
        *,
        decisions: DecisionLog | None = None,
        name: str | None = None,
        neutral: bool = True,
        hold_fraction: float = 0.5,
        blend_s: float = 1.0,
        layout: ChannelLayout | None = None,
    ) -> None:
        super().__init__(values, decisions=decisions, name=name)
        if isinstance(postures, Mapping):
            pairs = [(str(k), v) for k, v in postures.items()]
        else:
            pairs = []
            for i, m in enumerate(postures):
                if not isinstance(m, Motion) or not m.name:
                    raise MotionError(f"Posture: clip {i} needs to be a named motion")
                pairs.append((m.name, m))
        if not pairs:
            raise MotionError("Posture: needs at least one posture clip")
        names = [n for n, _ in pairs]
        if NEUTRAL in names:
            raise MotionError(f"Posture: {NEUTRAL!r} is the idle stance; rename that clip")
        if len(set(names)) != len(names):
            raise MotionError(f"Posture: duplicate posture names {names}")
        if not neutral and len(pairs) < 2:
            raise MotionError("Posture: with neutral=False it needs at least two postures")
        for _, m in pairs:
            if not isinstance(m, Motion):
                raise MotionError(f"Posture: {m!r} is not a motion")
        if not (math.isfinite(hold_fraction) and 0.0 < hold_fraction <= 1.0):
            raise MotionError(f"Posture: hold_fraction must be in (0, 1], got {hold_fraction}")
        if not (math.isfinite(blend_s) and blend_s >= 0.0):
            raise MotionError(f"Posture: blend_s must be >= 0 seconds, got {blend_s}")
        # private copies of clips owned elsewhere or on another layout
        self._motions, self.layout = adopt_all([m for _, m in pairs], layout)
        self._clips = [
            _PostureClip(n, m, float(hold_fraction))
            for (n, _), m in zip(pairs, self._motions, strict=True)
        ]
        self.states: tuple[str, ...] = (NEUTRAL, *names)
        """Every posture's name, ``neutral`` first."""
        self.neutral = bool(neutral)
        self.hold_fraction = float(hold_fraction)
        self.blend_s = float(blend_s)
        self.shifts: Signal = as_signal(shifts)
        self.heading: Signal = as_signal(heading)
        self._fade = Fade()
        self._layout_changed()
        self._reset()

    # ------------------------------------------------------------------ tree
    @property
    def children(self) -> Sequence[Motion]:
        """The posture clips."""
        return self._motions

    @property
    def signals(self) -> Sequence[Signal]:
        """The shift count and heading signals."""
        return (self.shifts, self.heading)

    @property
    def duration(self) -> float:
        """Unbounded."""
        return math.inf

    def _layout_changed(self) -> None:
        lay = self.layout
        ident = np.zeros((lay.n_joints, 4))
        ident[:, 3] = 1.0
        ident.setflags(write=False)
        weights = np.zeros(lay.n_morphs)
        weights.setflags(write=False)
        mmask = np.zeros(lay.n_morphs, dtype=bool)
        mmask.setflags(write=False)
        self._ident, self._weights, self._no_morphs = ident, weights, mmask
        self._mask: BoolArray | None = None  # the union of the clips' joints, computed lazily
        self._fade.active = False
        self._held: dict[int, Pose] = {}
        self._last_local: tuple[float, Pose] | None = None

    def _joint_mask(self) -> BoolArray:
        if self._mask is None:
            mask = np.zeros(self.layout.n_joints, dtype=bool)
            for clip in self._clips:
                clip.ensure_layout()
                mask[clip.joints] = True
            mask.setflags(write=False)
            self._mask = mask
        return self._mask

    def on_restart(self) -> None:
        """Back to neutral: no fade, no pending response, fresh spontaneous draw."""
        super().on_restart()
        self._reset()

    def _reset(self) -> None:
        self._state = 0
        self._enter_t = 0.0
        self._fade.active = False
        self._last_local = None
        self._t: float | None = None
        self._count: float | None = None
        self._pending: tuple[float, float] | None = None  # (participant shift t, due t)
        self._last_shift = -math.inf
        self._next_spont: float | None = None  # drawn at the first sample
        self._redraw_spont = False
        self._off = not self.enabled
        self.ignored = 0
        """Participant shifts not answered (a response was pending, refractory, or off)."""

    # ------------------------------------------------------------------ state
    @property
    def posture(self) -> str:
        """The posture held or being entered."""
        return self.states[self._state]

    @property
    def pending_response(self) -> float | None:
        """When the pending response to a participant shift is due (``None``: none)."""
        return None if self._pending is None else self._pending[1]

    @property
    def next_spontaneous(self) -> float | None:
        """When the next spontaneous shift is due (``None``: not drawn yet; inf: none)."""
        return self._next_spont

    def _parameter_changed(self, name: str) -> None:
        if name in ("spontaneous_per_min", "refractory_s"):
            self._redraw_spont = True

    # ------------------------------------------------------------------ timing
    def _delays(self) -> tuple[float, float]:
        a, b = self.parameter("delay_min_s"), self.parameter("delay_max_s")
        return (a, b) if a <= b else (b, a)

    def _draw_spontaneous(self, t: float) -> float:
        rate = self.parameter("spontaneous_per_min")
        if rate <= 0.0:
            return math.inf
        mean = 60.0 / rate
        if math.isinf(self._last_shift):
            return t + float(self.rng.exponential(mean))
        refractory = self.parameter("refractory_s")
        start = max(t, self._last_shift + refractory)
        return start + float(self.rng.exponential(max(mean - refractory, 1e-3)))

    def _step_end(self, t: float) -> float:
        """End of a proxemic step playing at ``t`` (``t`` itself when none plays)."""
        step = self.decisions.latest(STEP_DECISION)
        if step is None:
            return t
        length = step.fields.get("duration_s")
        if not isinstance(length, int | float) or isinstance(length, bool):
            return t
        end = step.t + float(length)
        return end if step.t <= t < end else t

    def _earliest(self, t: float) -> float:
        """Return the earliest time ≥ ``t`` a shift may start (refractory, a step playing)."""
        out = max(t, self._last_shift + self.parameter("refractory_s"))
        return max(out, self._step_end(out))

    # ------------------------------------------------------------------ sampling
    def sample(self, t: float) -> Pose:
        """Return the posture layer at ``t``, starting the shifts due by then."""
        if self._t is not None and t < self._t:
            t = self._t
        self._t = t
        self.enable_weight(t)
        count = self.shifts.value(t)
        if not self.active:
            if not self._off:
                self._off = True
                self._pending = None
                if self._state != 0:
                    self._switch(t, 0)
            self._baseline(count)
        else:
            if self._off:
                self._off = False
                self._next_spont = self._draw_spontaneous(t)
            if self._next_spont is None or self._redraw_spont:
                self._redraw_spont = False
                self._next_spont = self._draw_spontaneous(t)
            if self._baseline(count):
                if self._pending is None:
                    lo, hi = self._delays()
                    self._pending = (t, t + float(self.rng.uniform(lo, hi)))
                else:
                    self.ignored += 1
            self._due(t)
        local = self._compose(t)
        if self._last_local is None or t > self._last_local[0]:
            self._last_local = (t, local)
        return self._world(local, t)

    def _baseline(self, count: float) -> bool:
        """Track the shift count; return whether it went up (a new participant shift)."""
        if not math.isfinite(count):
            return False
        old = self._count
        self._count = count
        return old is not None and count >= old + 0.5

    def _due(self, t: float) -> None:
        for _ in range(_MAX_EVENTS_PER_SAMPLE):
            due_p = math.inf if self._pending is None else self._pending[1]
            due_s = math.inf if self._next_spont is None else self._next_spont
            te = min(due_p, due_s)
            if te > t:
                return
            participant = due_p <= due_s
            start = self._earliest(te)
            if start > te:
                if participant:
                    assert self._pending is not None
                    seen = self._pending[0]
                    if start > seen + self._delays()[1]:
                        self._pending = None
                        self.ignored += 1
                    else:
                        self._pending = (seen, start)
                else:
                    self._next_spont = start
                continue
            if participant:
                self._pending = None
            self._shift(te, "participant" if participant else "spontaneous")

    def _shift(self, t: float, cause: str) -> None:
        choices = [i for i in range(len(self.states)) if i != self._state and (i or self.neutral)]
        index = choices[int(self.rng.integers(len(choices)))]
        self._switch(t, index)
        self._last_shift = t
        self._next_spont = self._draw_spontaneous(t)
        self.decide(t, "posture_shift", posture=self.states[index], cause=cause)

    def _switch(self, t: float, index: int) -> None:
        src = self._compose(t)
        previous = self._last_local
        if previous is not None and previous[0] >= t:
            previous = None
        if self.blend_s > 0.0:
            self._fade.capture(t, src, self.blend_s, previous)
        else:
            self._fade.active = False
        self._state = index
        self._enter_t = t
        self._last_local = (t, src)

    # ------------------------------------------------------------------ poses
    def _compose(self, t: float) -> Pose:
        out = self._target(self._state, t - self._enter_t)
        if self._fade.active:
            out = self._fade.apply(t, out)
        return out

    def _target(self, index: int, u: float) -> Pose:
        """Return the local (character-frame) delta pose of posture ``index``, ``u`` s in."""
        mask = self._joint_mask()
        if index == 0:
            return Pose(
                self.layout,
                self._ident,
                mask,
                self._weights,
                self._no_morphs,
                np.zeros(3),
                quat.IDENTITY.copy(),
                any_joint=bool(mask.any()),
                any_morph=False,
            )
        clip = self._clips[index - 1]
        held = u >= clip.hold_at
        if held and index in self._held:
            return self._held[index]
        clip.ensure_layout()
        p = clip.motion.sample(min(max(u, 0.0), clip.hold_at))
        rot = self._ident.copy()
        rot[clip.joints] = quat.mul(p.rotations[clip.joints], clip.j0_inv)
        if clip.has_root:
            rp = np.asarray(p.root_position, dtype=np.float64) - clip.r0
            rr = quat.mul(np.asarray(p.root_rotation, dtype=np.float64), clip.q0_inv)
        else:
            rp, rr = np.zeros(3), quat.IDENTITY.copy()
        out = Pose(
            self.layout,
            rot,
            mask,
            self._weights,
            self._no_morphs,
            rp,
            rr,
            any_joint=bool(mask.any()),
            any_morph=False,
        )
        if held:
            self._held[index] = out
        return out

    def _world(self, local: Pose, t: float) -> Pose:
        """Turn the local root offset into the character's heading at ``t``."""
        heading = self.heading.value(t)
        rp = local.root_position
        if math.isfinite(heading) and heading != 0.0:
            rp = quat.rotate_y(heading * _DEG, rp)
        else:
            rp = np.array(rp, dtype=np.float64)
        return Pose(
            local.layout,
            local.rotations,
            local.joint_mask,
            local.weights,
            local.morph_mask,
            rp,
            np.array(local.root_rotation, dtype=np.float64),
        )


# ---------------------------------------------------------------------- XML

_POSTURE_ATTRS: Final = (
    *parameter_attrs(Posture.parameter_specs),
    Attr(
        "shifts",
        NUMBER,
        "the participant's posture-shift count (default the input participant.posture_shift)",
        signal=True,
    ),
    Attr(
        "heading",
        NUMBER,
        "the character's heading (default the input character.heading_deg)",
        signal=True,
        units="deg",
    ),
    Attr("neutral", BOOL, "whether shifts may return to the neutral stance", default=True),
    Attr("hold_fraction", NUMBER, "where in each clip its posture is held (0..1]", default=0.5),
    Attr("blend_s", NONNEG, "cross-fade between postures", default=1.0, units="s"),
)


def xml_tags(decisions: DecisionLog) -> tuple[TagSpec, ...]:
    """Return the ``<Posture>`` tag, whose behaviours record into ``decisions``."""

    def build(b: Builder, node: Node) -> Motion:
        motions = b.children(node)
        given = b.per_child(node, "posture")
        kids = [c for c in node.children if c.spec.produces != "part"]
        postures: dict[str, Motion] = {}
        for child, motion, label in zip(kids, motions, given, strict=True):
            key = label if label is not None else motion.name
            if not key:
                raise SpecError("name the posture: posture= or name the clip", "posture", child)
            if key in postures or key == NEUTRAL:
                raise SpecError(f"the posture name {key!r} is taken", "posture", child)
            postures[str(key)] = motion
        values = parameter_values(node, Posture.parameter_specs)
        shifts: Any = (
            b.signal_like(node, "shifts")
            if node.has("shifts")
            else b.input(PARTICIPANT_POSTURE_SHIFT, 0.0)
        )
        heading: Any = (
            b.signal_like(node, "heading")
            if node.has("heading")
            else b.input(CHARACTER_HEADING, 0.0)
        )
        return Posture(
            postures,
            shifts,
            heading,
            values,
            decisions=decisions,
            name=node.name,
            neutral=bool(node.get("neutral")),
            hold_fraction=float(node.get("hold_fraction")),
            blend_s=float(node.get("blend_s")),
            layout=b.layout,
        )

    spec = TagSpec(
        "Posture",
        "motion",
        "automatic",
        "Shifts between a neutral stance and the posture clips it contains (each held at "
        "`hold_fraction` of its length, cross-faded over `blend_s`): "
        "`delay_min_s`–`delay_max_s` (default 1–4 s) after a participant posture shift "
        "(`participant.posture_shift`, a count, unless `shifts=` is given), never within "
        "`refractory_s` of the previous shift, plus rare spontaneous shifts "
        "(`spontaneous_per_min`).  Outputs joint deltas from each clip's first frame and a "
        "small root offset turned into the character's heading (`character.heading_deg` "
        "unless `heading=` is given): put it in an `Add` with the proxemics root and the idle "
        "motion.  Each shift is a `posture_shift` decision.",
        attrs=_POSTURE_ATTRS,
        children=Children(
            min=1,
            max=None,
            accepts=frozenset({"motion"}),
            doc="the posture clips (named, or with posture=)",
        ),
        child_attrs=(
            Attr("posture", NAME, "the posture's name in decisions (default: the clip's name)"),
        ),
        example='<Posture name="posture">'
        '<Keyframes src="clips/posture_weight_left.clip.json"/>'
        '<Keyframes src="clips/posture_weight_right.clip.json"/>'
        '<Keyframes src="clips/posture_hands_clasped.clip.json"/></Posture>',
        build=build,
    )
    return (spec,)
