"""Proxemics: keep a comfortable distance to the participant and face them, by stepping.

:class:`Proxemics` moves the character's **root** with whole step and turn clips, the way
Piavca's ``Proxemics`` did (``reference/piavca.md`` §4.2), so the character really relocates:

* it measures the **horizontal distance** from its root to the participant's head
  (``participant.position``, scene space, the up component dropped) and the **bearing error**
  between its heading and the direction to the participant (positive = the participant is to
  the character's left, +X at identity);
* when the bearing error exceeds ``turn_threshold_deg`` it turns (``turn_left`` /
  ``turn_right``; a turn takes priority over a step); otherwise, when the distance leaves the
  band ``target_distance ± tolerance``, it steps (``step_forward`` / ``step_back``).  The
  default target, 1.2 m, is Hall's boundary between the personal and the social zone
  (``reference/peers.md`` §7(c));
* the participant must stay out of band (or off-axis) for ``settle_s`` before a step, and the
  triggers have **hysteresis**: once out of band the wish to step lasts until the distance is
  ``hysteresis_m`` back inside the band (``hysteresis_deg`` for turns), so a participant
  standing at the band's edge with tracker jitter gives at most one step, never a see-saw.  A
  step is only taken when it brings the distance (or the facing error) closer to its goal by at
  least 1 cm (1°), so a narrow band cannot make the character ping-pong either;
* it never starts a step while one plays; one step is one decision,
  ``proxemic_step`` with the fields below.

Root accumulation and feet
--------------------------
A step's root displacement is the clip's **own root track**, which matches its foot motion,
rotated into the character's heading at the step's start (as
:class:`~woz_app.motion.transforms.Reposition` does); when the clip ends the root stays where
the clip left it, and the next step starts from there.  The root height follows the clip during
the step (Ada's steps dip the pelvis 3 cm) and returns to the starting height afterwards.

Partial steps scale the root displacement **and** the leg motion together (every joint delta
is raised to the same power ``k``): measured on Ada with her skeleton, a half step keeps the
planted foot within about 1 mm but the knee bend no longer matches the pelvis dip, so the feet
sink 5–7 mm into the floor and barely lift (12 mm instead of 45 mm); scaling the root alone
would skate the planted foot 2–3 cm.  Hence the defaults: **whole steps** only
(``min_step_fraction = 1``; the band, 0.5 m wide by default, is wider than one step, so whole
steps always land inside it) and **partial turns** down to half a turn
(``min_turn_fraction = 0.5``; a half turn keeps the feet within 1 mm of the floor and drifts
them by under 1 mm), so the facing error after a turn is small.  With whole steps, the planted
foot of Ada's steps and turns stays within 0.3 mm while the other one swings (Ada's skeleton,
90 Hz, two steps back and a turn, layered over the clips' start pose; 2.8 mm over the idle
loop, whose own leg sway goes on underneath); the joint fade adds to that (1.8 mm with
``fade_s = 0.2``), hence the short default.

Output
------
The pose defines the root (absolute, scene space: the character starts at ``start_position``
facing ``start_heading_deg``, by default the origin facing +Z) and, while a step plays, the
step clip's joints as **deltas from the clip's first frame** (``q(u) · q(0)⁻¹``; identity at
the clip's start and, for clips that end where they start, at its end), faded in and out over
``fade_s``.  Between steps only the root is defined.  Layer it with ``Add``, **first**, over the
idle motion (``<Add><Proxemics …/><Loop><Use name="idle"/></Loop></Add>``): the root adds to the
idle's small root sway, and ``delta · q_idle`` reproduces the clip exactly when the idle stands
in the clip's starting pose (Ada's clips start and end in the idle pose).  Under ``Override``
the deltas would replace the idle's joints and must not be used.

Constructor keywords (XML attributes map onto them)
---------------------------------------------------
``Proxemics(clips, participant=None, present=1.0, values=None, *, decisions=None, name=None,
start_position=(0, 0, 0), start_heading_deg=0, min_step_fraction=1, min_turn_fraction=0.5,
hysteresis_m=0.05, hysteresis_deg=5, fade_s=0.1, layout=None)``

``clips``
    Role → motion, roles ``step_forward``, ``step_back``, ``turn_left``, ``turn_right`` (any
    subset; an action without its clip is never taken).  Each must be finite with a root
    track; the displacement is sampled from it (end minus start).
``participant``
    Vector signal (or 3-sequence): the participant's head, ``(x, y, z)`` m, scene space.  A
    value that is not three finite numbers (an input never fed, a dropout NaN) counts as
    absent; ``None``: always absent.  Within 5 cm of the root the bearing is undefined and
    the character does not turn.
``present``
    Number or signal: 1 while the tracker is fresh, 0 stale/absent (values ≥ 0.5 count as
    present).  While absent the character stands still (a step that plays finishes).
``values``
    Live parameters (below); missing ones take their defaults.
``start_position``, ``start_heading_deg``
    Where the root starts (m, scene space; its height stays) and its heading (degrees about
    +Y, 0 = facing +Z, positive towards +X), also after :meth:`restart`.
``min_step_fraction``, ``min_turn_fraction``
    In ``(0, 1]``: the smallest fraction of a clip a step (turn) may be scaled to so that it
    ends nearer the target; 1 = whole clips only.
``hysteresis_m``, ``hysteresis_deg``
    ≥ 0; how far back inside the band (m) or under the threshold (deg) the wish to step or
    turn ends (capped at the tolerance / threshold).
``fade_s``
    ≥ 0 seconds; the joint deltas fade in over the first and out over the last ``fade_s`` of
    a step (at most half the clip).  The root never fades.

Live parameters (``proxemics.<name>`` on the desk)
--------------------------------------------------
``target_distance`` (m, 0.3–5, default 1.2), ``tolerance`` (m, band half-width, 0.05–1.5,
default 0.25), ``turn_threshold_deg`` (deg, 5–120, default 30; Piavca used 22.5),
``settle_s`` (s, 0–10, default 0.6), ``enabled``.  Changing ``target_distance`` mid-session
(as Pan and Slater did) takes effect at the next sample: the character steps to the new band.
``enabled = 0`` stops new steps; a step that plays finishes (its feet land) and the character
then holds where it stands — the root never snaps back.

Decisions
---------
``proxemic_step`` at the step's start, fields: ``direction`` (``forward`` | ``back`` |
``turn_left`` | ``turn_right``), ``distance_m`` (the horizontal distance to the participant
when deciding), ``angle_deg`` (the bearing error when deciding, + = participant to the
left), ``step_m`` (how far the root moves along the heading, + forward), ``turn_deg`` (the
heading change, + left), ``scale`` (the clip fraction ``k``), ``duration_s``.

XML
---
:func:`xml_tags` gives ``<Proxemics>``: its attributes are the live parameters and the keywords
above; ``participant`` / ``present`` default to the shared inputs ``participant.position`` /
``participant.present`` (so a tree whose presence input is never fed stands still); its
children are the clips, each with ``role="step_forward"`` (…) or named after its role (a
``<Keyframes src="clips/step_back.clip.json"/>`` is named ``step_back`` by its file)::

    <Proxemics name="proxemics" target_distance="1.2">
      <Keyframes src="clips/step_forward.clip.json"/>
      <Keyframes src="clips/step_back.clip.json"/>
      <Keyframes src="clips/turn_left.clip.json"/>
      <Keyframes src="clips/turn_right.clip.json"/>
    </Proxemics>

Live state
----------
Stateful: sample with non-decreasing times (an earlier time is clamped to the latest one).
Decisions are taken at sample times, so a step starts at the first sample after the settle
delay; the step itself is then evaluated exactly at any later time.  :meth:`restart` returns
to the start pose with no step and forgets the triggers.  The distance is measured from the
root this behaviour placed: a layer above that moves the root too (an operator's clip with root
motion in the desk's clip layer) is not seen.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, Final

import numpy as np
import numpy.typing as npt

from woz_app.behaviour.automatic import (
    ENABLED,
    PARTICIPANT_POSITION,
    PARTICIPANT_PRESENT,
    AutomaticBehaviour,
    DecisionLog,
    ParameterSpec,
)
from woz_app.behaviour.tag_parameters import parameter_attrs, parameter_values
from woz_app.motion import Motion, MotionError, Pose, quat
from woz_app.motion.base import adopt_all
from woz_app.motion.ops import smoothstep
from woz_app.motion.pose import BoolArray, ChannelLayout, FloatArray
from woz_app.motion.signals import Const, Signal, SignalLike, SignalValue, as_signal
from woz_app.motion.xmlfile.build import Builder
from woz_app.motion.xmlfile.schema import Attr, Children, Node, SpecError, TagSpec
from woz_app.motion.xmlfile.values import NONNEG, NUMBER, VEC3, enum_kind

__all__ = ["DIRECTIONS", "ROLES", "Proxemics", "horizontal_distance", "xml_tags"]

ROLES: Final = ("step_forward", "step_back", "turn_left", "turn_right")
"""The clip roles, in the order the XML documentation lists them."""

DIRECTIONS: Final = {
    "step_forward": "forward",
    "step_back": "back",
    "turn_left": "turn_left",
    "turn_right": "turn_right",
}
"""Clip role → the ``direction`` field of its ``proxemic_step`` decision."""

MIN_GAIN_M: Final = 0.01
"""A step must bring the distance at least this much (m) closer to the target."""
MIN_GAIN_DEG: Final = 1.0
"""A turn must bring the facing error at least this much (deg) closer to zero."""
MIN_BEARING_DISTANCE: Final = 0.05
"""Metres; nearer than this the bearing is undefined and the character does not turn."""

_DEG: Final = math.pi / 180.0


def _yaw_angle(q: FloatArray) -> float:
    """Heading of ``q`` about +Y in radians, ``(-π, π]``."""
    y = quat.yaw(np.asarray(q, dtype=np.float64))
    return _wrap(2.0 * math.atan2(float(y[1]), float(y[3])))


def _wrap(a: float) -> float:
    """Wrap an angle to ``(-π, π]``."""
    a = math.fmod(a + math.pi, 2.0 * math.pi)
    if a <= 0.0:
        a += 2.0 * math.pi
    return a - math.pi


def horizontal_distance(a: npt.ArrayLike, b: npt.ArrayLike) -> float:
    """Return the distance between two points with the up (Y) component dropped (m)."""
    pa = np.asarray(a, dtype=np.float64).reshape(3)
    pb = np.asarray(b, dtype=np.float64).reshape(3)
    return math.hypot(float(pb[0] - pa[0]), float(pb[2] - pa[2]))


def _point(value: SignalValue) -> FloatArray | None:
    arr = np.asarray(value, dtype=np.float64).reshape(-1)
    if arr.size != 3 or not np.all(np.isfinite(arr)):
        return None
    return arr


class _StepClip:
    """One role's clip with what the planner needs from it (see the module docstring)."""

    def __init__(self, role: str, motion: Motion) -> None:
        d = motion.duration
        if not (math.isfinite(d) and d > 0.0):
            raise MotionError(f"Proxemics: the {role} clip must have a finite length > 0")
        first, last = motion.sample(0.0), motion.sample(d)
        if not first.has_root:
            raise MotionError(f"Proxemics: the {role} clip has no root track")
        self.role = role
        self.motion = motion
        self.duration = float(d)
        self.r0 = np.array(first.root_position, dtype=np.float64)
        self.yaw0_inv = quat.conj(quat.yaw(np.asarray(first.root_rotation)))
        self.disp = np.array(last.root_position, dtype=np.float64) - self.r0
        self.yaw_rad = _yaw_angle(quat.mul(self.yaw0_inv, np.asarray(last.root_rotation)))
        self.joints: npt.NDArray[np.intp] = np.zeros(0, dtype=np.intp)
        self.mask: BoolArray = np.zeros(0, dtype=bool)
        self.q0_inv: FloatArray = np.zeros((0, 4))
        self._layout: ChannelLayout | None = None
        self.ensure_layout()

    def ensure_layout(self) -> None:
        """Recompute the joint indices once the clip moved onto another layout."""
        if self._layout is self.motion.layout:
            return
        first = self.motion.sample(0.0)
        idx = np.flatnonzero(first.joint_mask).astype(np.intp)
        mask = np.zeros(first.layout.n_joints, dtype=bool)
        mask[idx] = True
        mask.setflags(write=False)
        self.joints, self.mask = idx, mask
        self.q0_inv = quat.conj(first.rotations[idx])
        self._layout = self.motion.layout

    def forward_m(self, k: float) -> float:
        """Signed distance along the clip's own start heading the root moves (+ forward)."""
        local = quat.rotate(self.yaw0_inv, self.disp)
        return float(k * local[2])


@dataclass(slots=True)
class _Step:
    clip: _StepClip
    start: float
    k: float
    p0: FloatArray  # root position at the start (scene space)
    h0: FloatArray  # heading quaternion at the start
    r: FloatArray  # rotation from the clip's frame into the scene: h0 · yaw(q0)⁻¹

    @property
    def end(self) -> float:
        return self.start + self.clip.duration


class Proxemics(AutomaticBehaviour):
    """Keeps a distance band to the participant and faces them (see the module docstring)."""

    kind: ClassVar[str] = "proxemics"
    parameter_specs: ClassVar[Sequence[ParameterSpec]] = (
        ParameterSpec(
            "target_distance",
            "distance kept to the participant (Hall: personal/social boundary 1.2 m)",
            0.3,
            5.0,
            1.2,
            "m",
            0.05,
        ),
        ParameterSpec(
            "tolerance", "half-width of the comfortable band", 0.05, 1.5, 0.25, "m", 0.05
        ),
        ParameterSpec(
            "turn_threshold_deg",
            "facing error that makes the character turn",
            5.0,
            120.0,
            30.0,
            "deg",
            1.0,
        ),
        ParameterSpec(
            "settle_s",
            "time the participant must stay out of band before a step",
            0.0,
            10.0,
            0.6,
            "s",
            0.1,
        ),
    )

    def __init__(
        self,
        clips: Mapping[str, Motion],
        participant: SignalLike | npt.ArrayLike | None = None,
        present: SignalLike = 1.0,
        values: Mapping[str, float] | None = None,
        *,
        decisions: DecisionLog | None = None,
        name: str | None = None,
        start_position: npt.ArrayLike = (0.0, 0.0, 0.0),
        start_heading_deg: float = 0.0,
        min_step_fraction: float = 1.0,
        min_turn_fraction: float = 0.5,
        hysteresis_m: float = 0.05,
        hysteresis_deg: float = 5.0,
        fade_s: float = 0.1,
        layout: ChannelLayout | None = None,
    ) -> None:
        super().__init__(values, decisions=decisions, name=name)
        unknown = sorted(set(clips) - set(ROLES))
        if unknown:
            raise MotionError(
                f"Proxemics: unknown clip role {unknown[0]!r}; expected {', '.join(ROLES)}"
            )
        if not clips:
            raise MotionError(f"Proxemics: needs at least one clip ({', '.join(ROLES)})")
        for label, frac in (
            ("min_step_fraction", min_step_fraction),
            ("min_turn_fraction", min_turn_fraction),
        ):
            if not (math.isfinite(frac) and 0.0 < frac <= 1.0):
                raise MotionError(f"Proxemics: {label} must be in (0, 1], got {frac}")
        for label, value in (
            ("hysteresis_m", hysteresis_m),
            ("hysteresis_deg", hysteresis_deg),
            ("fade_s", fade_s),
        ):
            if not (math.isfinite(value) and value >= 0.0):
                raise MotionError(f"Proxemics: {label} must be >= 0, got {value}")
        start = np.asarray(start_position, dtype=np.float64).reshape(-1)
        if start.size != 3 or not np.all(np.isfinite(start)):
            raise MotionError("Proxemics: start_position must be three finite numbers")
        if not math.isfinite(start_heading_deg):
            raise MotionError("Proxemics: start_heading_deg must be a finite number")
        roles = [r for r in ROLES if r in clips]
        motions = [clips[r] for r in roles]
        for m in motions:
            if not isinstance(m, Motion):
                raise MotionError(f"Proxemics: {m!r} is not a motion")
        # private copies of clips owned elsewhere, on another layout or given for two roles
        self._motions, self.layout = adopt_all(motions, layout)
        self._clips = {r: _StepClip(r, m) for r, m in zip(roles, self._motions, strict=True)}
        self.participant: Signal | None = (
            None if participant is None else _vector_signal(participant)
        )
        self.present: Signal = as_signal(present)
        self.start_position = start.copy()
        self.start_heading_deg = float(start_heading_deg)
        self.min_step_fraction = float(min_step_fraction)
        self.min_turn_fraction = float(min_turn_fraction)
        self.hysteresis_m = float(hysteresis_m)
        self.hysteresis_deg = float(hysteresis_deg)
        self.fade_s = float(fade_s)
        self._layout_changed()
        self._reset()

    # ------------------------------------------------------------------ tree
    @property
    def children(self) -> Sequence[Motion]:
        """The step clips, in role order."""
        return self._motions

    @property
    def signals(self) -> Sequence[Signal]:
        """The participant and presence signals."""
        if self.participant is None:
            return (self.present,)
        return (self.participant, self.present)

    @property
    def duration(self) -> float:
        """Unbounded."""
        return math.inf

    @property
    def roles(self) -> tuple[str, ...]:
        """The roles that have a clip."""
        return tuple(self._clips)

    def _layout_changed(self) -> None:
        lay = self.layout
        ident = np.zeros((lay.n_joints, 4))
        ident[:, 3] = 1.0
        ident.setflags(write=False)
        none = np.zeros(lay.n_joints, dtype=bool)
        none.setflags(write=False)
        weights = np.zeros(lay.n_morphs)
        weights.setflags(write=False)
        mmask = np.zeros(lay.n_morphs, dtype=bool)
        mmask.setflags(write=False)
        self._ident, self._no_joints, self._weights, self._no_morphs = ident, none, weights, mmask
        # the clips move onto the new layout after this hook; _pose re-indexes them lazily

    def on_restart(self) -> None:
        """Back to the start pose: no step, no triggers, the clock forgotten."""
        super().on_restart()
        self._reset()

    def _reset(self) -> None:
        self._p = self.start_position.copy()
        self._h = quat.from_yaw(self.start_heading_deg * _DEG)
        self._yaw = _wrap(self.start_heading_deg * _DEG)
        self._step: _Step | None = None
        self._t: float | None = None
        self._dist_state: str | None = None
        self._turn_state: str | None = None
        self._wanted: str | None = None
        self._wanted_since = 0.0
        self.distance_m: float | None = None
        """Horizontal distance to the participant at the latest sample at rest (None: absent)."""
        self.bearing_error_deg: float | None = None
        """Bearing error at the latest sample at rest (deg, + = left; None: absent)."""

    # ------------------------------------------------------------------ state
    @property
    def root_position(self) -> FloatArray:
        """Where the root stands between steps (the start of the step that plays), m."""
        return self._p.copy()

    @property
    def heading_deg(self) -> float:
        """The heading between steps (the start of the step that plays), degrees."""
        return self._yaw / _DEG

    @property
    def stepping(self) -> str | None:
        """The role of the step that plays, ``None`` at rest."""
        return None if self._step is None else self._step.clip.role

    def _parameter_changed(self, name: str) -> None:
        if name == ENABLED and not self.enabled:
            self._wanted = None

    # ------------------------------------------------------------------ sampling
    def sample(self, t: float) -> Pose:
        """Return the root (and the step's joint deltas) at ``t``, taking due decisions."""
        if self._t is not None and t < self._t:
            t = self._t
        self._t = t
        self.enable_weight(t)  # keeps the base's on/off ramp time; the root never fades
        step = self._step
        if step is not None and t >= step.end:
            self._commit(step)
        if self._step is None:
            self._consider(t)
        return self._pose(t)

    def _participant(self, t: float) -> FloatArray | None:
        if self.participant is None or self.present.value(t) < 0.5:
            return None
        return _point(self.participant.sample(t))

    def _measure(self, target: FloatArray) -> tuple[float, float]:
        dx = float(target[0] - self._p[0])
        dz = float(target[2] - self._p[2])
        d = math.hypot(dx, dz)
        if d < MIN_BEARING_DISTANCE:
            return d, 0.0
        return d, _wrap(math.atan2(dx, dz) - self._yaw)

    def _consider(self, t: float) -> None:
        target = self._participant(t)
        if target is None or not self.active:
            self._dist_state = self._turn_state = self._wanted = None
            self.distance_m = self.bearing_error_deg = None
            return
        d, e = self._measure(target)
        self.distance_m, self.bearing_error_deg = d, e / _DEG
        goal = self.parameter("target_distance")
        tol = self.parameter("tolerance")
        hyst = min(self.hysteresis_m, tol)
        s = self._dist_state
        if (s == "step_forward" and d < goal + tol - hyst) or (
            s == "step_back" and d > goal - tol + hyst
        ):
            s = None
        if s is None:
            s = "step_forward" if d > goal + tol else ("step_back" if d < goal - tol else None)
        self._dist_state = s
        thr = self.parameter("turn_threshold_deg") * _DEG
        hd = min(self.hysteresis_deg * _DEG, thr)
        r = self._turn_state
        if d < MIN_BEARING_DISTANCE:
            r = None
        else:
            if (r == "turn_left" and e < thr - hd) or (r == "turn_right" and e > -(thr - hd)):
                r = None
            if r is None:
                r = "turn_left" if e > thr else ("turn_right" if e < -thr else None)
        self._turn_state = r
        wanted = r if r in self._clips else (s if s in self._clips else None)
        if wanted != self._wanted:
            self._wanted, self._wanted_since = wanted, t
        if wanted is None or t - self._wanted_since < self.parameter("settle_s"):
            return
        if wanted.startswith("turn"):
            k = self._plan_turn(self._clips[wanted], e)
        else:
            k = self._plan_step(self._clips[wanted], target, d, goal)
        if k is not None:
            self._begin(t, self._clips[wanted], k, d, e)

    def _plan_step(
        self, clip: _StepClip, target: FloatArray, d: float, goal: float
    ) -> float | None:
        r = quat.mul(self._h, clip.yaw0_inv)
        move = quat.rotate(r, clip.disp)

        def after(k: float) -> float:
            return math.hypot(
                float(target[0] - self._p[0] - k * move[0]),
                float(target[2] - self._p[2] - k * move[2]),
            )

        gain = d - after(1.0)
        need = d - goal
        if gain * need <= 0.0:
            return None
        k = min(1.0, max(self.min_step_fraction, need / gain))
        if abs(after(k) - goal) > abs(d - goal) - MIN_GAIN_M:
            return None
        return k

    def _plan_turn(self, clip: _StepClip, e: float) -> float | None:
        turn = clip.yaw_rad
        if turn * e <= 0.0:
            return None
        k = min(1.0, max(self.min_turn_fraction, abs(e) / abs(turn)))
        if abs(_wrap(e - k * turn)) > abs(e) - MIN_GAIN_DEG * _DEG:
            return None
        return k

    def _begin(self, t: float, clip: _StepClip, k: float, d: float, e: float) -> None:
        r = quat.mul(self._h, clip.yaw0_inv)
        self._step = _Step(clip, t, k, self._p.copy(), self._h.copy(), r)
        turn = clip.yaw_rad * k / _DEG if clip.role.startswith("turn") else 0.0
        self.decide(
            t,
            "proxemic_step",
            direction=DIRECTIONS[clip.role],
            distance_m=round(d, 4),
            angle_deg=round(e / _DEG, 2),
            step_m=round(clip.forward_m(k), 4),
            turn_deg=round(turn, 2),
            scale=round(k, 4),
            duration_s=clip.duration,
        )

    def _commit(self, step: _Step) -> None:
        """End ``step``: the root stays where the clip left it (its height back to the start's)."""
        rp, rr = self._root(step, step.clip.motion.sample(step.clip.duration))
        rp[1] = step.p0[1]
        self._p, self._h = rp, quat.yaw(rr)
        self._yaw = _yaw_angle(self._h)
        self._step = None
        self._wanted_since = step.end

    @staticmethod
    def _root(step: _Step, p: Pose) -> tuple[FloatArray, FloatArray]:
        """Return the root (position, rotation) for the clip's pose ``p`` during ``step``."""
        rel_p = np.asarray(p.root_position) - step.clip.r0
        rel_q = quat.mul(step.clip.yaw0_inv, np.asarray(p.root_rotation))
        if step.k != 1.0:
            rel_p = rel_p * step.k
            rel_q = quat.power(rel_q, step.k)
        return step.p0 + quat.rotate(step.r, rel_p), quat.mul(step.h0, rel_q)

    def _fade(self, u: float, d: float) -> float:
        f = min(self.fade_s, 0.5 * d)
        if f <= 0.0:
            return 1.0
        return smoothstep(min(u, d - u) / f)

    def _pose(self, t: float) -> Pose:
        step = self._step
        if step is None:
            return Pose(
                self.layout,
                self._ident,
                self._no_joints,
                self._weights,
                self._no_morphs,
                self._p.copy(),
                self._h.copy(),
                any_joint=False,
                any_morph=False,
            )
        clip = step.clip
        clip.ensure_layout()
        u = min(max(t - step.start, 0.0), clip.duration)
        p = clip.motion.sample(u)
        rp, rr = self._root(step, p)
        delta = quat.mul(p.rotations[clip.joints], clip.q0_inv)
        power = step.k * self._fade(u, clip.duration)
        if power != 1.0:
            delta = quat.power(delta, power)
        rot = self._ident.copy()
        rot[clip.joints] = delta
        return Pose(
            self.layout,
            rot,
            clip.mask,
            self._weights,
            self._no_morphs,
            rp,
            rr,
            any_joint=bool(clip.joints.size),
            any_morph=False,
        )


def _vector_signal(value: SignalLike | npt.ArrayLike) -> Signal:
    if isinstance(value, Signal):
        return value
    arr = np.asarray(value, dtype=np.float64).reshape(-1)
    if arr.size != 3:
        raise MotionError("Proxemics: participant must be a vector signal or three numbers")
    return Const(arr)


# ---------------------------------------------------------------------- XML
_ROLE = enum_kind(ROLES)

_PROXEMICS_ATTRS: Final = (
    *parameter_attrs(Proxemics.parameter_specs),
    Attr(
        "participant",
        VEC3,
        "the participant's head, scene space (default the input participant.position)",
        signal=True,
        units="m",
    ),
    Attr(
        "present",
        NUMBER,
        "1 while the tracker is fresh (default the input participant.present)",
        signal=True,
    ),
    Attr("start_position", VEC3, "where the root starts", default=(0.0, 0.0, 0.0), units="m"),
    Attr("start_heading_deg", NUMBER, "heading at the start (0 = +Z)", default=0.0, units="deg"),
    Attr("min_step_fraction", NUMBER, "smallest partial step (0..1; 1 = whole)", default=1.0),
    Attr("min_turn_fraction", NUMBER, "smallest partial turn (0..1)", default=0.5),
    Attr(
        "hysteresis_m",
        NONNEG,
        "how far back inside the band a step wish ends",
        default=0.05,
        units="m",
    ),
    Attr(
        "hysteresis_deg",
        NONNEG,
        "how far under the threshold a turn wish ends",
        default=5.0,
        units="deg",
    ),
    Attr("fade_s", NONNEG, "fade of the step's joints at both ends", default=0.1, units="s"),
)


def _roles(b: Builder, node: Node, motions: list[Motion]) -> dict[str, Motion]:
    given = b.per_child(node, "role")
    kids = [c for c in node.children if c.spec.produces != "part"]
    out: dict[str, Motion] = {}
    for child, motion, role in zip(kids, motions, given, strict=True):
        key = role if role is not None else motion.name
        if key not in ROLES:
            raise SpecError(
                f"cannot tell which step this clip is: give role= ({', '.join(ROLES)}) or "
                "name the clip after its role",
                "role",
                child,
            )
        if key in out:
            raise SpecError(f"two clips for the role {key}", "role", child)
        out[str(key)] = motion
    return out


def xml_tags(decisions: DecisionLog) -> tuple[TagSpec, ...]:
    """Return the ``<Proxemics>`` tag, whose behaviours record into ``decisions``."""

    def build(b: Builder, node: Node) -> Motion:
        clips = _roles(b, node, b.children(node))
        values = parameter_values(node, Proxemics.parameter_specs)
        participant: Any = (
            b.signal_like(node, "participant")
            if node.has("participant")
            else b.input(PARTICIPANT_POSITION, np.full(3, np.nan))
        )
        if isinstance(participant, tuple):
            participant = np.asarray(participant, dtype=np.float64)
        present: Any = (
            b.signal_like(node, "present")
            if node.has("present")
            else b.input(PARTICIPANT_PRESENT, 0.0)
        )
        return Proxemics(
            clips,
            participant,
            present,
            values,
            decisions=decisions,
            name=node.name,
            start_position=node.get("start_position"),
            start_heading_deg=float(node.get("start_heading_deg")),
            min_step_fraction=float(node.get("min_step_fraction")),
            min_turn_fraction=float(node.get("min_turn_fraction")),
            hysteresis_m=float(node.get("hysteresis_m")),
            hysteresis_deg=float(node.get("hysteresis_deg")),
            fade_s=float(node.get("fade_s")),
            layout=b.layout,
        )

    spec = TagSpec(
        "Proxemics",
        "motion",
        "automatic",
        "Keeps the distance to the participant in the band `target_distance ± tolerance` "
        "(default 1.2 ± 0.25 m, Hall's personal/social boundary) and turns to face them when "
        "the bearing error exceeds `turn_threshold_deg`, by playing whole step and turn clips "
        "whose root motion accumulates (the character really relocates; the feet do not "
        "skate).  Children: the clips, each with `role=` (step_forward, step_back, turn_left, "
        "turn_right) or named after its role.  Reads `participant.position` and "
        "`participant.present` unless `participant=` / `present=` are given; stands still "
        "while the participant is absent.  Outputs the absolute root and, during a step, the "
        "clip's joints as deltas from its first frame: put it first in an `Add` over the idle "
        "motion.  Each step is a `proxemic_step` decision.",
        attrs=_PROXEMICS_ATTRS,
        children=Children(
            min=1,
            max=4,
            accepts=frozenset({"motion"}),
            doc="1 to 4 clips: step_forward, step_back, turn_left, turn_right",
        ),
        child_attrs=(Attr("role", _ROLE, "which step this clip is (default: its name)"),),
        example='<Proxemics name="proxemics" target_distance="1.2">'
        '<Keyframes src="clips/step_forward.clip.json"/>'
        '<Keyframes src="clips/step_back.clip.json"/>'
        '<Keyframes src="clips/turn_left.clip.json"/>'
        '<Keyframes src="clips/turn_right.clip.json"/></Proxemics>',
        build=build,
    )
    return (spec,)
