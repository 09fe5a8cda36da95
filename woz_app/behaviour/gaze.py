"""The gaze behaviour :class:`Gaze` (``<Gaze>``): eye contact, gaze aversion and saccades.

The character looks at the participant's head (input ``participant.position``) and now and
then looks away, more while it speaks than while it listens; its eyes jump in saccades with
the Eyes Alive statistics of :mod:`woz_app.behaviour.saccades`, and the head chain follows.
It is built from the motion model: a :class:`~woz_app.motion.lookat.LookAt` (which shares the
gaze between the eyes and the head chain within their joint limits: the head takes
``head_share`` of the turn and whatever lies beyond the eyes' range, and follows with its own
time constant ``head_time``) driven by a gaze point this behaviour moves.

The fixation chain
------------------
Gaze is a sequence of fixations, each ended by a saccade.  At every saccade the next fixation
is *mutual* (at the participant) with probability ``p``, else *away*; its duration comes from
the Eyes Alive Gaussian of its kind and of who speaks (``character.speaking`` ≥ 0.5: speaking,
else listening), in seconds — listening 7.92 s mutual / 0.43 s away, speaking 3.13 s / 0.93 s
(:data:`~woz_app.behaviour.saccades.FIXATIONS`).  ``p`` is solved from the live parameter
``mutual_share_listening`` (default 0.75) or ``mutual_share_speaking`` (0.41), the share of
*time* in mutual gaze (:func:`~woz_app.behaviour.saccades.mutual_probability`).  Runs of one
kind are the mutual and gaze-away spans; with the defaults they average 9.2 s mutual / 3.1 s
away while listening and 3.8 s / 5.4 s while speaking.

Where a fixation lands is an offset from its centre (the participant's head, or straight ahead
when idle) with an Eyes Alive direction (8 bins) and magnitude ``A`` (clamped at 10° listening,
12° speaking, less on the vertical and diagonal bins): a mutual fixation lies ``0.25 · A``
from the centre (at most 3°: on the face), a gaze-away one ``6° + A`` (off the face: a face of
about 20 cm at 1.2 m spans ±5°); ``saccade_scale`` multiplies ``A``.  A saccade moves the
eyes along a minimum-jerk path over ``D = 25 ms + 2.4 ms/deg`` of its actual size.
:attr:`Gaze.saccades` keeps the latest ones (:class:`Saccade`).

Following and idling
--------------------
The centre follows the participant's direction with a time constant ``follow_time`` (0.03 s):
a 14° step sideways is followed to within 2° in about 60 ms.  LookAt's own eye smoothing is
set to 1 ms, far below the shortest saccade (25 ms), so the eyes move as the saccade path
says.  A participant beyond the reach of head and eyes (behind the character) is followed as
far as they reach, on the side they were last seen (within 30° of straight behind the side does
not flip).  While ``participant.present`` is below 0.5, or before any valid position (three
finite numbers), the gaze idles: the same chain around a point straight ahead.  A position that
is not valid later keeps the last valid one.

Decisions
---------
Every switch between mutual and away, and every change between participant and idle, records
``decide(t, "gaze", target="participant" | "away" | "ahead", amplitude_deg=…, direction_deg=…)``
at the saccade's start: the saccade's angular size and direction (0° = the character's right,
90° up).  Saccades within a span are not logged.  The first sample (and one after a reset)
records the starting target with amplitude 0.

Live state: sample with non-decreasing times.  An earlier time, or a jump of more than 1 s,
restarts the chain and snaps the eyes (as LookAt does).  Pure: no clock; every draw comes from
the node's seeded generator, so equal seeds, inputs and sample times give equal poses.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from enum import StrEnum
from typing import Any, Final, NamedTuple

import numpy as np
import numpy.typing as npt

from woz_app.behaviour.automatic import (
    CHARACTER_HEADING,
    CHARACTER_ROOT,
    CHARACTER_SPEAKING,
    ENABLED_SPEC,
    PARTICIPANT_POSITION,
    PARTICIPANT_PRESENT,
    AutomaticBehaviour,
    DecisionLog,
    ParameterError,
    ParameterSpec,
)
from woz_app.behaviour.saccades import (
    FIXATIONS,
    MAGNITUDE_CAP_DEG,
    Fixation,
    Mode,
    draw_direction,
    draw_fixation_s,
    draw_magnitude,
    min_jerk,
    mutual_probability,
    saccade_duration_s,
)
from woz_app.behaviour.tag_parameters import parameter_attrs, parameter_values
from woz_app.motion import Motion, MotionError, Pose, quat
from woz_app.motion.lookat import HEAD_CHAIN_SHARES, LookAt, yaw_pitch_quat
from woz_app.motion.pose import ChannelLayout
from woz_app.motion.signals import Const, Signal, SignalLike, SignalValue, as_signal
from woz_app.motion.xmlfile.build import Builder
from woz_app.motion.xmlfile.schema import Attr, Node, SpecError, TagSpec
from woz_app.motion.xmlfile.values import NAMES, NONNEG, NUMBER, POSITIVE, VEC3, enum_kind, shown

__all__ = [
    "AWAY_MIN_DEG",
    "HEAD_SHARE",
    "MICRO_SCALE",
    "MUTUAL_SHARE_LISTENING",
    "MUTUAL_SHARE_SPEAKING",
    "SACCADE_SCALE",
    "Gaze",
    "GazeState",
    "GazeTarget",
    "Saccade",
    "xml_tags",
]

MUTUAL_SHARE_LISTENING: Final = ParameterSpec(
    "mutual_share_listening", "share of time in mutual gaze while listening", 0.0, 1.0, 0.75,
    "", 0.05,
)  # fmt: skip
MUTUAL_SHARE_SPEAKING: Final = ParameterSpec(
    "mutual_share_speaking", "share of time in mutual gaze while speaking", 0.0, 1.0, 0.41,
    "", 0.05,
)  # fmt: skip
HEAD_SHARE: Final = ParameterSpec(
    "head_share", "fraction of a gaze shift the head chain takes", 0.0, 1.0, 0.4, "", 0.05
)
SACCADE_SCALE: Final = ParameterSpec(
    "saccade_scale", "scales the Eyes Alive saccade magnitudes", 0.0, 3.0, 1.0, "", 0.1
)

MICRO_SCALE: Final = 0.25
"""A mutual fixation lies ``MICRO_SCALE · A`` from the participant's head (on the face)."""
AWAY_MIN_DEG: Final = 6.0
"""A gaze-away fixation lies ``AWAY_MIN_DEG + A`` from the participant's head (off the face)."""
EYE_TIME_S: Final = 0.001
"""LookAt's eye time constant: far below the shortest saccade, so the saccade path shows."""
SNAP_AFTER_S: Final = 1.0
"""A jump forward in sample time longer than this restarts the chain (seconds)."""
MIN_GAP_S: Final = 0.05
"""The next saccade starts at least this long after the previous one ends (seconds)."""
BEHIND_DEG: Final = 30.0
"""Within this of straight behind, an unreachable participant keeps the side last used."""
AHEAD_DISTANCE_M: Final = 1.2
"""Distance of the gaze point from the eyes (the idle point: conversational distance)."""
HISTORY: Final = 4096
"""How many recent saccades :attr:`Gaze.saccades` keeps."""

_DEG: Final = math.pi / 180.0
_MIN_DISTANCE: Final = 0.01
_MAX_YAW_REACH: Final = 170.0
_MAX_PITCH_REACH: Final = 85.0

Vec = quat.VecTuple
Angles = tuple[float, float]
_Quat = quat.QuatTuple


class GazeTarget(StrEnum):
    """Where a fixation is: the ``target`` field of a ``gaze`` decision."""

    PARTICIPANT = "participant"
    AWAY = "away"
    AHEAD = "ahead"


@dataclass(frozen=True, slots=True)
class Saccade:
    """One saccade (the start of a fixation).

    Attributes
    ----------
    t
        Start time (s, the behaviour's time).
    duration_s
        ``0.025 + 0.0024 · amplitude_deg`` (0 for a snap: the first fixation, a reset).
    amplitude_deg
        The angle the gaze turns through (between the two fixations).
    magnitude_deg
        The Eyes Alive magnitude drawn (clamped, before ``saccade_scale``).
    direction_deg
        The direction bin drawn for the new fixation's offset (0 right, 90 up).
    offset_deg
        How far the new fixation lies from its centre.
    fixation, target, mode
        The new fixation's kind, its decision target, and who was speaking.
    """

    t: float
    duration_s: float
    amplitude_deg: float
    magnitude_deg: float
    direction_deg: float
    offset_deg: float
    fixation: Fixation
    target: GazeTarget
    mode: Mode


class GazeState(NamedTuple):
    """The gaze at the latest sample (angles in degrees, the character's frame).

    Attributes
    ----------
    target, fixation, mode
        The current fixation's target and kind, and who speaks.
    present
        Whether the participant is being looked for (else idle).
    centre
        (yaw, pitch) of the fixation centre: the participant's head, or (0, 0) ahead.
    gaze
        (yaw, pitch) the eyes are sent to (centre plus the offset on the saccade path).
    """

    target: GazeTarget
    fixation: Fixation
    mode: Mode
    present: bool
    centre: Angles
    gaze: Angles


class _Held(Signal):
    """A signal whose value its owner sets before each sample (the inner LookAt's inputs)."""

    stateful = True

    def __init__(self, value: SignalValue) -> None:
        self.current = value

    @property
    def duration(self) -> float:
        """Unbounded."""
        return math.inf

    def sample(self, t: float) -> SignalValue:
        """Return the value last set."""
        del t
        return self.current


def _vec3(value: SignalValue) -> Vec | None:
    """Three finite floats from a signal value, or ``None``."""
    if isinstance(value, float | int):
        return None
    arr = value if type(value) is np.ndarray else np.asarray(value, dtype=np.float64)
    if arr.size != 3:
        return None
    x, y, z = (float(v) for v in arr.reshape(-1).tolist())
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
        return None
    return (x, y, z)


def _scalar(value: SignalValue) -> float:
    """Return the first number of a signal value (NaN when there is none)."""
    if isinstance(value, float | int):
        return float(value)
    arr = np.asarray(value, dtype=np.float64).reshape(-1)
    return float(arr[0]) if arr.size else math.nan


def _vector_signal(value: SignalLike | npt.ArrayLike | None, what: str) -> Signal:
    if isinstance(value, Signal):
        return value
    if value is None:
        return Const(0.0)
    arr = np.asarray(value, dtype=np.float64).reshape(-1)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise MotionError(f"Gaze: {what} must be 3 finite numbers (x, y, z) or a signal")
    return Const(arr)


def _direction(yaw: float, pitch: float) -> Vec:
    """Return the unit vector of (yaw, pitch) degrees in the character's frame."""
    y, p = yaw * _DEG, pitch * _DEG
    cp = math.cos(p)
    return (math.sin(y) * cp, -math.sin(p), math.cos(y) * cp)


def _angle_between(a: Angles, b: Angles) -> float:
    """Angle in degrees between two (yaw, pitch) directions."""
    u, v = _direction(*a), _direction(*b)
    dot = u[0] * v[0] + u[1] * v[1] + u[2] * v[2]
    return math.acos(max(-1.0, min(1.0, dot))) / _DEG


def _polar(amount: float, direction_deg: float) -> Angles:
    """Return the offset (left, down) degrees of ``amount`` towards ``direction_deg``."""
    a = direction_deg * _DEG
    return (-amount * math.cos(a), -amount * math.sin(a))


class Gaze(AutomaticBehaviour):
    """Mutual gaze and gaze aversion with Eyes Alive saccades (see the module docstring).

    Parameters
    ----------
    target
        The participant's head, ``(x, y, z)`` m in scene space: a vector signal (the
        ``participant.position`` input) or three numbers; ``None``: nobody (idle gaze).
    speaking
        Signal or number: ≥ 0.5 while the character speaks (``character.speaking``).
    present
        Signal or number: ≥ 0.5 while the tracker is fresh (``participant.present``).
    root_position, heading
        The character's root (vector signal or three numbers, default the origin) and heading
        in degrees about +Y (``character.root``, ``character.heading_deg``).
    values
        Live parameter values by name (``mutual_share_listening``, ``mutual_share_speaking``,
        ``head_share``, ``saccade_scale``, ``enabled``).
    decisions
        Where the ``gaze`` decisions go.
    eye_height, eye_position, eye_yaw_limit, eye_pitch_limit, head_yaw_limit, head_pitch_limit,
    head_time, head_joints, mode, layout
        The inner :class:`~woz_app.motion.lookat.LookAt`'s geometry (its documentation).
    follow_time
        Time constant (s, ≥ 0; 0 = none) with which the centre follows the participant.
    name
        The behaviour's name (default ``gaze``).
    """

    kind = "gaze"
    parameter_specs = (MUTUAL_SHARE_LISTENING, MUTUAL_SHARE_SPEAKING, HEAD_SHARE, SACCADE_SCALE)
    uses_rng = True

    def __init__(
        self,
        target: SignalLike | npt.ArrayLike | None = None,
        *,
        speaking: SignalLike = 0.0,
        present: SignalLike = 1.0,
        root_position: SignalLike | npt.ArrayLike | None = None,
        heading: SignalLike = 0.0,
        values: Mapping[str, float] | None = None,
        decisions: DecisionLog | None = None,
        eye_height: float = 1.6,
        eye_position: npt.ArrayLike | None = None,
        eye_yaw_limit: float = 30.0,
        eye_pitch_limit: float = 20.0,
        head_yaw_limit: float = 60.0,
        head_pitch_limit: float = 40.0,
        head_time: float = 0.25,
        follow_time: float = 0.03,
        head_joints: Sequence[str] = ("neck", "head"),
        mode: str = "bone",
        layout: ChannelLayout | None = None,
        name: str | None = None,
    ) -> None:
        super().__init__(values, decisions=decisions, name=name)
        self.target = _vector_signal(target, "target")
        self.root_position = (
            Const(np.zeros(3)) if root_position is None else _vector_signal(root_position, "root")
        )
        self.speaking = as_signal(speaking)
        self.present = as_signal(present)
        self.heading = as_signal(heading)
        follow = float(follow_time)
        if not (math.isfinite(follow) and follow >= 0.0):
            raise MotionError(f"Gaze: follow_time must be a number >= 0, got {follow_time}")
        self.follow_time = follow
        self._point = _Held(np.array([0.0, 1.6, AHEAD_DISTANCE_M]))
        self._root = _Held(np.zeros(3))
        self._heading = _Held(0.0)
        self._weight = _Held(1.0)
        self.look = LookAt(
            self._point,
            eye_height=eye_height,
            eye_position=eye_position,
            head_share=self.parameter(HEAD_SHARE.name),
            eye_yaw_limit=eye_yaw_limit,
            eye_pitch_limit=eye_pitch_limit,
            head_yaw_limit=head_yaw_limit,
            head_pitch_limit=head_pitch_limit,
            head_time=head_time,
            eye_time=EYE_TIME_S,
            snap_after=SNAP_AFTER_S,
            weight=self._weight,
            root_position=self._root,
            heading=self._heading,
            head_joints=head_joints,
            mode=mode,
            layout=layout,
        )
        self.layout = self.look.layout
        look = self.look
        self._reach = (
            min(look.head_yaw_limit + look.eye_yaw_limit, _MAX_YAW_REACH),
            min(look.head_pitch_limit + look.eye_pitch_limit, _MAX_PITCH_REACH),
        )
        total = sum(HEAD_CHAIN_SHARES[j] for j in look.head_joints) or 1.0
        self._chain_shares = tuple(HEAD_CHAIN_SHARES[j] / total for j in look.head_joints)
        self.saccades: deque[Saccade] = deque(maxlen=HISTORY)
        """The latest saccades, oldest first (at most :data:`HISTORY`)."""
        self._reset_state()

    # ------------------------------------------------------------------ tree plumbing
    @property
    def children(self) -> Sequence[Motion]:
        """The inner LookAt."""
        return (self.look,)

    @property
    def signals(self) -> Sequence[Signal]:
        """Target, speaking, present, root position and heading signals."""
        return (self.target, self.speaking, self.present, self.root_position, self.heading)

    @property
    def duration(self) -> float:
        """Unbounded."""
        return math.inf

    def _parameter_changed(self, name: str) -> None:
        if name == HEAD_SHARE.name:
            self.look.head_share = self.parameter(name)

    def on_restart(self) -> None:
        """Forget the live state: the next sample starts a new chain and snaps."""
        super().on_restart()
        self._reset_state()

    def _reset_state(self) -> None:
        self._prev_t: float | None = None
        self._participant: Vec | None = None  # last valid scene position
        self._root_v: Vec = (0.0, 0.0, 0.0)
        self._psi_deg = 0.0
        self._present = False
        self._mode = Mode.LISTENING
        self._centre: Angles = (0.0, 0.0)
        self._fixation = Fixation.MUTUAL
        self._target = GazeTarget.AHEAD
        self._from: Angles = (0.0, 0.0)  # offsets (left, down) degrees from the centre
        self._to: Angles = (0.0, 0.0)
        self._sac_t0 = 0.0
        self._sac_d = 0.0
        self._next_t = math.inf
        self._was_active = False
        self._gaze: Angles = (0.0, 0.0)
        self.saccades.clear()

    # ------------------------------------------------------------------ public state
    @property
    def state(self) -> GazeState:
        """The gaze at the latest sample."""
        return GazeState(
            self._target, self._fixation, self._mode, self._present, self._centre, self._gaze
        )

    @property
    def look_direction(self) -> Vec:
        """Unit look direction of the eyes in scene space at the latest sample.

        Composed from the inner LookAt's head-chain and eye angles (limits and the enabled
        fade included), so it is what this layer shows; other layers are not counted.
        """
        a = self.look.angles
        q: _Quat = (0.0, 0.0, 0.0, 1.0)
        for f in self._chain_shares:
            q = quat.mul_tuple(q, yaw_pitch_quat(f * a.head_yaw * _DEG, f * a.head_pitch * _DEG))
        q = quat.mul_tuple(q, yaw_pitch_quat(a.eye_yaw * _DEG, a.eye_pitch * _DEG))
        x, y, z = quat.forward_tuple(q)
        psi = self._psi_deg * _DEG
        c, s = math.cos(psi), math.sin(psi)
        return (c * x + s * z, y, -s * x + c * z)

    # ------------------------------------------------------------------ sampling
    def sample(self, t: float) -> Pose:
        """Advance the gaze to ``t`` and return the pose of the head chain and eyes."""
        t = float(t)
        prev = self._prev_t
        reset = prev is None or t < prev or t - prev > SNAP_AFTER_S
        dt = 0.0 if reset or prev is None else t - prev
        self._prev_t = t
        weight = self.enable_weight(t)
        self._read_frame(t)
        present, raw = self._observe(t)
        mode = Mode.SPEAKING if _scalar(self.speaking.sample(t)) >= 0.5 else Mode.LISTENING
        active = self.active
        if reset:
            self._centre, self._present, self._mode = raw, present, mode
            self._begin(t, Fixation.MUTUAL, None, snap=True, log=active)
        elif present != self._present:
            seen = self._gaze_at(t)
            self._centre, self._present, self._mode = raw, present, mode
            self._begin(t, Fixation.MUTUAL, self._offset_of(seen), log=active)
        else:
            self._follow(raw, dt)
            if active and not self._was_active:
                self._mode = mode
                self._begin(t, Fixation.MUTUAL, self._offset_at(t), log=True)
            elif active:
                self._advance(t, mode)
        self._was_active = active
        self._gaze = self._gaze_at(t)
        self._point.current = self._scene_point(self._gaze)
        self._weight.current = weight
        return self.look.sample(t)

    def _read_frame(self, t: float) -> None:
        root = _vec3(self.root_position.sample(t))
        if root is not None:
            self._root_v = root
        psi = _scalar(self.heading.sample(t))
        if math.isfinite(psi):
            self._psi_deg = psi
        self._root.current = np.array(self._root_v)
        self._heading.current = self._psi_deg

    def _observe(self, t: float) -> tuple[bool, Angles]:
        """Whether the participant is present, and the raw centre (yaw, pitch) degrees."""
        pos = _vec3(self.target.sample(t))
        if pos is not None:
            self._participant = pos
        flag = _scalar(self.present.sample(t)) >= 0.5
        if not flag or self._participant is None:
            return False, (0.0, 0.0)
        px, py, pz = self._participant
        rx, ry, rz = self._root_v
        psi = self._psi_deg * _DEG
        c, s = math.cos(psi), math.sin(psi)
        wx, wy, wz = px - rx, py - ry, pz - rz
        ex, ey, ez = self.look.eye_position
        dx, dy, dz = c * wx - s * wz - ex, wy - ey, s * wx + c * wz - ez
        horiz = math.hypot(dx, dz)
        if horiz * horiz + dy * dy < _MIN_DISTANCE * _MIN_DISTANCE:
            return True, self._centre  # at the eyes: keep the direction
        yaw = math.atan2(dx, dz) / _DEG
        pitch = math.atan2(-dy, horiz) / _DEG
        reach_yaw, reach_pitch = self._reach
        if abs(yaw) > reach_yaw:
            side = 1.0 if yaw > 0.0 else -1.0
            if abs(yaw) > 180.0 - BEHIND_DEG and self._centre[0] != 0.0:
                side = 1.0 if self._centre[0] > 0.0 else -1.0
            yaw = side * reach_yaw
        pitch = max(-reach_pitch, min(reach_pitch, pitch))
        return True, (yaw, pitch)

    def _follow(self, raw: Angles, dt: float) -> None:
        a = 1.0 if self.follow_time <= 0.0 else 1.0 - math.exp(-dt / self.follow_time)
        cy, cp = self._centre
        self._centre = (cy + (raw[0] - cy) * a, cp + (raw[1] - cp) * a)

    def _advance(self, t: float, mode: Mode) -> None:
        """Start every saccade due by ``t`` (at its own scheduled time)."""
        rng = self.rng
        if mode != self._mode:  # who speaks changed: cut a long fixation to the new mode's
            self._mode = mode
            cut = t + draw_fixation_s(rng, FIXATIONS[(mode, self._fixation)])
            self._next_t = min(self._next_t, cut)
        while self._next_t <= t:
            ts = self._next_t
            share = self.parameter(
                (MUTUAL_SHARE_SPEAKING if mode is Mode.SPEAKING else MUTUAL_SHARE_LISTENING).name
            )
            p = mutual_probability(
                share,
                FIXATIONS[(mode, Fixation.MUTUAL)].mean_s,
                FIXATIONS[(mode, Fixation.AWAY)].mean_s,
            )
            kind = Fixation.MUTUAL if float(rng.random()) < p else Fixation.AWAY
            self._begin(ts, kind, self._offset_at(ts), log=kind is not self._fixation)

    def _begin(
        self, ts: float, kind: Fixation, start: Angles | None, *, snap: bool = False, log: bool
    ) -> None:
        """Start a fixation of ``kind`` at ``ts`` with a saccade from offset ``start``."""
        rng = self.rng
        mode = self._mode
        direction = draw_direction(rng)
        magnitude = draw_magnitude(rng, MAGNITUDE_CAP_DEG[mode], direction)
        scaled = self.parameter(SACCADE_SCALE.name) * magnitude
        offset = MICRO_SCALE * scaled if kind is Fixation.MUTUAL else AWAY_MIN_DEG + scaled
        to = _polar(offset, direction)
        frm = to if snap or start is None else start
        amplitude = _angle_between(self._absolute(frm), self._absolute(to))
        duration = 0.0 if snap else saccade_duration_s(amplitude)
        self._from, self._to, self._sac_t0, self._sac_d = frm, to, ts, duration
        self._fixation = kind
        if kind is Fixation.AWAY:
            self._target = GazeTarget.AWAY
        else:
            self._target = GazeTarget.PARTICIPANT if self._present else GazeTarget.AHEAD
        rest = draw_fixation_s(rng, FIXATIONS[(mode, kind)])
        self._next_t = ts + max(rest, duration + MIN_GAP_S)
        self.saccades.append(
            Saccade(ts, duration, amplitude, magnitude, direction, offset, kind, self._target, mode)
        )
        if log:
            du, dv = to[0] - frm[0], to[1] - frm[1]
            heading = math.atan2(-dv, -du) / _DEG % 360.0 if amplitude > 1e-9 else 0.0
            self.decide(
                ts,
                "gaze",
                target=str(self._target),
                amplitude_deg=round(amplitude, 4),
                direction_deg=round(heading, 2) % 360.0,
            )

    # ------------------------------------------------------------------ geometry
    def _offset_at(self, t: float) -> Angles:
        """Return the offset on the current saccade path at time ``t``."""
        d = self._sac_d
        if d <= 0.0 or t >= self._sac_t0 + d:
            return self._to
        k = min_jerk((t - self._sac_t0) / d)
        (fu, fv), (tu, tv) = self._from, self._to
        return (fu + (tu - fu) * k, fv + (tv - fv) * k)

    def _absolute(self, offset: Angles) -> Angles:
        """(yaw, pitch) of ``offset`` from the centre (yaw offsets widened by 1/cos pitch)."""
        cy, cp = self._centre
        widen = 1.0 / max(math.cos(cp * _DEG), 0.2)
        ry, rp = self._reach
        yaw = max(-ry, min(ry, cy + offset[0] * widen))
        pitch = max(-rp, min(rp, cp + offset[1]))
        return (yaw, pitch)

    def _offset_of(self, gaze: Angles) -> Angles:
        """Return the offset from the current centre of the absolute (yaw, pitch) ``gaze``."""
        cy, cp = self._centre
        return ((gaze[0] - cy) * max(math.cos(cp * _DEG), 0.2), gaze[1] - cp)

    def _gaze_at(self, t: float) -> Angles:
        return self._absolute(self._offset_at(t))

    def _scene_point(self, gaze: Angles) -> npt.NDArray[np.float64]:
        """Return a scene point in direction ``gaze`` from the eyes (the LookAt target)."""
        ux, uy, uz = _direction(*gaze)
        ex, ey, ez = self.look.eye_position
        px, py, pz = (
            ex + AHEAD_DISTANCE_M * ux,
            ey + AHEAD_DISTANCE_M * uy,
            ez + AHEAD_DISTANCE_M * uz,
        )
        psi = self._psi_deg * _DEG
        c, s = math.cos(psi), math.sin(psi)
        rx, ry, rz = self._root_v
        return np.array([rx + c * px + s * pz, ry + py, rz - s * px + c * pz])


# ---------------------------------------------------------------------- the XML tag
_PARAMETERS: Final = (ENABLED_SPEC, *Gaze.parameter_specs)


def _check(node: Node) -> None:
    for spec in _PARAMETERS:
        if node.has(spec.name):
            try:
                spec.check(float(node.values[spec.name]), Gaze.kind)
            except ParameterError as exc:
                raise SpecError(str(exc), spec.name) from None
    if node.has("eye_height") and node.has("eye_position"):
        raise SpecError("give eye_height or eye_position, not both", "eye_position")
    joints = node.values.get("head_joints")
    if joints is not None:
        bad = [j for j in joints if j not in HEAD_CHAIN_SHARES]
        if bad or len(set(joints)) != len(joints):
            raise SpecError(
                f"{shown(' '.join(joints))}: give distinct names from upperChest, neck, head",
                "head_joints",
            )


def _input(b: Builder, node: Node, attr: str, name: str, default: Any) -> Any:
    """Return the attribute as written (number, 3 numbers, signal), else input ``name``."""
    if not node.has(attr):
        return b.input(name, default)
    value = b.signal_like(node, attr)
    if isinstance(value, tuple):
        return np.asarray(value, dtype=np.float64)
    return value


def _builder(decisions: DecisionLog) -> Any:
    def build(b: Builder, node: Node) -> Motion:
        eye_position = node.get("eye_position")
        joints = node.get("head_joints")
        return Gaze(
            _input(b, node, "target", PARTICIPANT_POSITION, np.full(3, np.nan)),
            speaking=_input(b, node, "speaking", CHARACTER_SPEAKING, 0.0),
            present=_input(b, node, "present", PARTICIPANT_PRESENT, 0.0),
            root_position=_input(b, node, "root_position", CHARACTER_ROOT, np.zeros(3)),
            heading=_input(b, node, "heading", CHARACTER_HEADING, 0.0),
            values={
                **{s.name: float(node.get(s.name)) for s in Gaze.parameter_specs},
                **parameter_values(node, ()),
            },
            decisions=decisions,
            eye_height=float(node.get("eye_height")),
            eye_position=None if eye_position is None else np.asarray(eye_position),
            eye_yaw_limit=float(node.get("eye_yaw_limit")),
            eye_pitch_limit=float(node.get("eye_pitch_limit")),
            head_yaw_limit=float(node.get("head_yaw_limit")),
            head_pitch_limit=float(node.get("head_pitch_limit")),
            head_time=float(node.get("head_time")),
            follow_time=float(node.get("follow_time")),
            head_joints=("neck", "head") if joints is None else tuple(joints),
            mode=str(node.get("mode")),
            layout=b.layout,
            name=node.name,
        )

    return build


def xml_tags(decisions: DecisionLog) -> tuple[TagSpec, ...]:
    """Return the ``<Gaze>`` tag; its behaviours record their decisions in ``decisions``."""
    attrs = (
        *parameter_attrs(Gaze.parameter_specs),
        Attr("target", VEC3, "the participant's head (default $participant.position)",
             signal=True, units="m"),
        Attr("speaking", NUMBER, "1 while the character speaks (default $character.speaking)",
             signal=True),
        Attr("present", NUMBER, "1 while the participant is tracked (default "
             "$participant.present, 0 until fed)", signal=True),
        Attr("root_position", VEC3, "character's root (default $character.root)", signal=True,
             units="m"),
        Attr("heading", NUMBER, "character's heading about +Y (default $character.heading_deg)",
             signal=True, units="deg"),
        Attr("eye_height", NUMBER, "eye height when eye_position is not given", default=1.6,
             units="m"),
        Attr("eye_position", VEC3, "eyes in the character's frame (default 0 eye_height 0)",
             units="m"),
        Attr("eye_yaw_limit", POSITIVE, "eyes' yaw range ±", default=30.0, units="deg"),
        Attr("eye_pitch_limit", POSITIVE, "eyes' pitch range ±", default=20.0, units="deg"),
        Attr("head_yaw_limit", POSITIVE, "head chain's yaw range ±", default=60.0, units="deg"),
        Attr("head_pitch_limit", POSITIVE, "head chain's pitch range ±", default=40.0,
             units="deg"),
        Attr("head_time", POSITIVE, "head follow time constant", default=0.25, units="s"),
        Attr("follow_time", NONNEG, "time constant of following the participant", default=0.03,
             units="s"),
        Attr("head_joints", NAMES, "head chain, from upperChest neck head (default neck head)",
             channels="joints"),
        Attr("mode", enum_kind(("bone", "expression")), "eyes as bones or look expressions",
             default="bone"),
    )  # fmt: skip
    gaze = TagSpec(
        "Gaze",
        "motion",
        "automatic",
        "The gaze behaviour: the character looks at the participant (`target`, by default the "
        "`participant.position` input) and now and then away, with Eyes Alive saccades; the "
        "share of time in mutual gaze is `mutual_share_listening` while it listens and "
        "`mutual_share_speaking` while it speaks (`speaking`).  The eyes lead, the head chain "
        "(`head_joints`) takes `head_share` of each shift and follows with `head_time`, within "
        "the limits.  While `present` is 0 or no position came yet it looks around ahead.  "
        "Each switch between the participant and away is a `gaze` decision.  It defines the "
        "head-chain and eye channels only: layer it with `Override` or `Add` over idle motion.",
        attrs=attrs,
        example='<Gaze name="gaze" mutual_share_listening="0.8" head_share="0.3"/>',
        build=_builder(decisions),
        check=_check,
    )
    return (gaze,)
