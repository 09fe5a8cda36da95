"""The built-in gaze motion :class:`LookAt`: eyes and head turn towards a target point.

The target is a point in **scene space** (metres, +Y up); LookAt turns it into the character's
own frame with the character's root position and heading, measures the gaze direction from the
eyes, and distributes it over the head chain (``neck``, ``head``, optionally ``upperChest``) and
the eyes the way people do (eye–head coordination, ``reference/peers.md`` §3): the head chain
takes ``head_share`` of the shift, the eyes the rest, and whatever the eyes cannot reach (beyond
the eye limits, ±30° yaw / ±20° pitch by default) the head takes too, up to its own limits
(±60° / ±40°).  The eyes lead (time constant ``eye_time`` ≈ 0.05 s, a saccade) and the head
follows (``head_time`` ≈ 0.25 s); as the head catches up the eyes counter-rotate, so the gaze
stays on the target.

Angles follow ``docs/conventions.md``: **yaw** is a rotation about +Y, positive towards the
character's left (+X); **pitch** is a rotation about +X, positive *down* (a target above the
eyes gives a negative pitch).  A joint's rotation is ``Ry(yaw) · Rx(pitch)`` (pitch first), so
the joint's front (+Z) points along ``(sin yaw cos pitch, -sin pitch, cos yaw cos pitch)``.
The eyes' rotation is expressed relative to the head chain (joint rotations compose down the
chain), so the final gaze is exact whenever no limit is reached.  Both eyes get the same
rotation (no vergence).

Constructor keywords (XML attributes map onto them)
---------------------------------------------------
``LookAt(target, *, eye_height=1.6, eye_position=None, head_share=0.4, eye_yaw_limit=30,
eye_pitch_limit=20, head_yaw_limit=60, head_pitch_limit=40, head_time=0.25, eye_time=0.05,
snap_after=1.0, weight=1.0, root_position=None, heading=0.0, head_joints=("neck", "head"),
mode="bone", layout=None, name=None)``

``target``
    A vector signal (or a 3-sequence): the point to look at, ``(x, y, z)`` metres in scene
    space, e.g. an :class:`~woz_app.motion.signals.Input` ``participant_head`` fed from a
    tracker, a :class:`~woz_app.motion.signals.Const` or a vector
    :class:`~woz_app.motion.signals.Curve`.  A value that is not three finite numbers (an input
    not fed yet reads a scalar 0, a tracker dropout sends NaN) or that lies within 1 cm of the
    eyes keeps the previous target; with none yet, the character looks straight ahead.
``eye_height`` / ``eye_position``
    Where the eyes are in the character's own frame (root at the floor between the feet,
    facing +Z): ``eye_position`` ``(x, y, z)`` metres, or ``(0, eye_height, 0)`` when it is not
    given.  A caller that knows the skeleton passes the eyes' rest position.
``head_share``
    Fraction (0..1) of the gaze yaw and pitch the head chain takes when the eyes could reach
    the target alone (0.3–0.5 in the eye–head coordination literature; default 0.4).
``eye_yaw_limit``, ``eye_pitch_limit``, ``head_yaw_limit``, ``head_pitch_limit``
    Degrees, > 0.  The eyes' rotation relative to the head and the head chain's total rotation
    never exceed them; a target beyond head + eye limits is followed as far as they allow.
``head_time``, ``eye_time``
    Time constants (seconds, > 0) of the first-order exponential follow of the head angles and
    of the gaze direction: after one time constant 63 % of a step is done, after three 95 %.
    An exponential follow never overshoots and stays inside the limits.
``snap_after``
    Seconds; a forward jump in sample time longer than this snaps to the target instead of
    integrating (as does the first sample after construction or :meth:`restart`).
``weight``
    0..1 (a number or a signal, clamped): scales every angle, so 0 gives identity rotations
    (and zero look expressions) and the layer fades in and out smoothly.
``root_position``
    Vector signal (or 3-sequence) with the character's root position in scene space (the
    ``$character_root`` input); default the origin.
``heading``
    The character's heading in **degrees** about +Y (a number or a signal, the
    ``$character_heading_deg`` input); default 0 (facing +Z).
``head_joints``
    The head-chain joints, parent first, from ``upperChest``, ``neck``, ``head``; the chain's
    rotation is shared among them in the proportions 0.2 : 0.35 : 0.45 (renormalised over the
    joints given).
``mode``
    ``"bone"`` (default): the eyes are the ``leftEye`` / ``rightEye`` joints.  ``"expression"``:
    for characters whose VRM lookAt type is *expression*, the eyes are the ``lookLeft``,
    ``lookRight``, ``lookUp``, ``lookDown`` morph weights instead, each the eye angle divided by
    its limit (0..1; ``lookLeft`` is the character's own left, +X).  The head chain is a joint
    rotation in both modes.

Output: the pose defines only the channels LookAt drives (the head-chain joints plus the eye
joints or the four look expressions), so it layers over idle motion with ``Override`` (gaze
wins on head and eyes) or ``Add`` (gaze on top of the idle head motion).

Live state (not random access)
------------------------------
LookAt integrates forward in time: each sample advances the smoothed angles from the previous
sample's time.  It is therefore *not* random access (``random_access`` is false).  Sampling the
same time twice returns the same pose; a time earlier than the previous sample resets the state
and snaps to the current target (as after :meth:`restart`); a forward jump longer than
``snap_after`` snaps too.  The result is deterministic: equal inputs and sample times give equal
poses.  ``angles`` holds the angles of the latest sample (degrees) for logs and tests.  Yaw is
measured in (-180°, 180°], so a target moving through the point straight behind the character
makes the gaze swing across the front.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Final, Literal, NamedTuple

import numpy as np
import numpy.typing as npt

from woz_app.motion import quat
from woz_app.motion.base import Motion
from woz_app.motion.errors import MotionError
from woz_app.motion.pose import ChannelLayout, Pose
from woz_app.motion.signals import Const, Signal, SignalLike, SignalValue, as_signal

__all__ = ["HEAD_CHAIN_SHARES", "LOOK_EXPRESSIONS", "GazeAngles", "LookAt"]

HEAD_CHAIN_SHARES: Final = {"upperChest": 0.2, "neck": 0.35, "head": 0.45}
"""Relative share of the head chain's rotation per joint (renormalised over those used)."""

LOOK_EXPRESSIONS: Final = ("lookLeft", "lookRight", "lookUp", "lookDown")
"""The VRM look expressions driven in ``mode="expression"``."""

EYE_JOINTS: Final = ("leftEye", "rightEye")

_DEG: Final = math.pi / 180.0
_MIN_DISTANCE: Final = 0.01  # metres: closer targets are ignored

Quat = quat.QuatTuple
Vec = quat.VecTuple


class GazeAngles(NamedTuple):
    """Angles of one LookAt sample, in degrees (weight applied).

    Attributes
    ----------
    gaze_yaw, gaze_pitch
        The smoothed gaze direction in the character's frame.
    head_yaw, head_pitch
        The head chain's total rotation.
    eye_yaw, eye_pitch
        The eyes' rotation relative to the head (clamped to the eye limits).
    """

    gaze_yaw: float
    gaze_pitch: float
    head_yaw: float
    head_pitch: float
    eye_yaw: float
    eye_pitch: float


_REST_ANGLES: Final = GazeAngles(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


def yaw_pitch_quat(yaw: float, pitch: float) -> Quat:
    """Return ``Ry(yaw) · Rx(pitch)`` as an ``(x, y, z, w)`` tuple (angles in radians)."""
    hy, hp = 0.5 * yaw, 0.5 * pitch
    sy, cy, sp, cp = math.sin(hy), math.cos(hy), math.sin(hp), math.cos(hp)
    return (cy * sp, sy * cp, 0.0 - sy * sp, cy * cp)  # (0.0 - x: no -0.0 at rest)


def _clamp(x: float, lim: float) -> float:
    return -lim if x < -lim else (lim if x > lim else x)


def _vec3(value: SignalValue) -> Vec | None:
    """Three finite floats from a signal value, or ``None``."""
    if isinstance(value, float | int):
        return None
    if type(value) is np.ndarray and value.shape == (3,):
        arr = value
    else:
        arr = np.asarray(value, dtype=np.float64).reshape(-1)
    if arr.shape != (3,):
        return None
    x, y, z = arr.tolist()
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
        return None
    return (x, y, z)


def _scalar(value: SignalValue) -> float:
    if isinstance(value, float | int):
        return float(value)
    return float(np.asarray(value).reshape(-1)[0])


def _vector_signal(value: SignalLike | npt.ArrayLike | None, what: str) -> Signal:
    if isinstance(value, Signal):
        return value
    if value is None:
        return Const(np.zeros(3))
    arr = np.asarray(value, dtype=np.float64).reshape(-1)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise MotionError(f"LookAt: {what} must be 3 finite numbers (x, y, z) or a signal")
    return Const(arr)


def _positive(name: str, value: float) -> float:
    v = float(value)
    if not (math.isfinite(v) and v > 0.0):
        raise MotionError(f"LookAt: {name} must be a number > 0, got {value}")
    return v


class LookAt(Motion):
    """Eyes and head chain turn towards a target point (see the module docstring)."""

    stateful = True

    def __init__(
        self,
        target: SignalLike | npt.ArrayLike,
        *,
        eye_height: float = 1.6,
        eye_position: npt.ArrayLike | None = None,
        head_share: float = 0.4,
        eye_yaw_limit: float = 30.0,
        eye_pitch_limit: float = 20.0,
        head_yaw_limit: float = 60.0,
        head_pitch_limit: float = 40.0,
        head_time: float = 0.25,
        eye_time: float = 0.05,
        snap_after: float = 1.0,
        weight: SignalLike = 1.0,
        root_position: SignalLike | npt.ArrayLike | None = None,
        heading: SignalLike = 0.0,
        head_joints: Sequence[str] = ("neck", "head"),
        mode: Literal["bone", "expression"] | str = "bone",
        layout: ChannelLayout | None = None,
        name: str | None = None,
    ) -> None:
        self.name = name
        self.target = _vector_signal(target, "target")
        self.root_position = _vector_signal(root_position, "root_position")
        self.heading = as_signal(heading)
        self.weight = as_signal(weight)
        if eye_position is None:
            if not math.isfinite(float(eye_height)):
                raise MotionError(f"LookAt: eye_height must be finite, got {eye_height}")
            eye = (0.0, float(eye_height), 0.0)
        else:
            arr = np.asarray(eye_position, dtype=np.float64).reshape(-1)
            if arr.shape != (3,) or not np.all(np.isfinite(arr)):
                raise MotionError("LookAt: eye_position must be 3 finite numbers (x, y, z)")
            eye = (float(arr[0]), float(arr[1]), float(arr[2]))
        self.eye_position: Vec = eye
        if not 0.0 <= float(head_share) <= 1.0:
            raise MotionError(f"LookAt: head_share must be in [0, 1], got {head_share}")
        self.head_share = float(head_share)
        self.eye_yaw_limit = _positive("eye_yaw_limit", eye_yaw_limit)
        self.eye_pitch_limit = _positive("eye_pitch_limit", eye_pitch_limit)
        self.head_yaw_limit = _positive("head_yaw_limit", head_yaw_limit)
        self.head_pitch_limit = _positive("head_pitch_limit", head_pitch_limit)
        self.head_time = _positive("head_time", head_time)
        self.eye_time = _positive("eye_time", eye_time)
        self.snap_after = _positive("snap_after", snap_after)
        joints = tuple(head_joints)
        bad = [j for j in joints if j not in HEAD_CHAIN_SHARES]
        if bad or len(set(joints)) != len(joints):
            raise MotionError(
                f"LookAt: head_joints must be distinct names from upperChest, neck, head; "
                f"got {' '.join(joints) or 'none'}"
            )
        self.head_joints = tuple(j for j in HEAD_CHAIN_SHARES if j in joints)
        total = sum(HEAD_CHAIN_SHARES[j] for j in self.head_joints)
        self._shares = tuple(HEAD_CHAIN_SHARES[j] / total for j in self.head_joints)
        mode_key = str(mode).strip().lower()
        if mode_key not in ("bone", "expression"):
            raise MotionError(f"LookAt: mode must be 'bone' or 'expression', got {mode!r}")
        self.mode = mode_key
        base = layout or ChannelLayout.standard()
        self.layout = base.extended(
            (*self.head_joints, *(EYE_JOINTS if mode_key == "bone" else ())),
            LOOK_EXPRESSIONS if mode_key == "expression" else (),
        )
        self._layout_changed()
        self.angles: GazeAngles = _REST_ANGLES
        self.on_restart()

    # ------------------------------------------------------------------ tree plumbing
    @property
    def signals(self) -> Sequence[Signal]:
        """Target, root position, heading and weight signals."""
        return (self.target, self.root_position, self.heading, self.weight)

    @property
    def duration(self) -> float:
        """Unbounded."""
        return math.inf

    def _layout_changed(self) -> None:
        lay = self.layout
        self._head_idx = [lay.joint_index[j] for j in self.head_joints]
        self._eye_idx = [lay.joint_index[j] for j in EYE_JOINTS] if self.mode == "bone" else []
        self._look_idx = (
            [lay.morph_index[m] for m in LOOK_EXPRESSIONS] if self.mode == "expression" else []
        )
        jm = np.zeros(lay.n_joints, dtype=bool)
        jm[self._head_idx + self._eye_idx] = True
        jm.setflags(write=False)
        mm = np.zeros(lay.n_morphs, dtype=bool)
        mm[self._look_idx] = True
        mm.setflags(write=False)
        self._joint_mask = jm
        self._morph_mask = mm
        self._template = np.zeros((lay.n_joints, 4))
        self._template[:, 3] = 1.0
        self._zero_weights = np.zeros(lay.n_morphs)
        self._zero_weights.setflags(write=False)

    def on_restart(self) -> None:
        """Forget the live state: the next sample snaps to its target."""
        self._last_t: float | None = None
        self._goal: tuple[float, float] = (0.0, 0.0)  # target gaze (yaw, pitch), degrees
        self._gaze: tuple[float, float] = (0.0, 0.0)  # smoothed gaze
        self._head: tuple[float, float] = (0.0, 0.0)  # smoothed head chain total
        self.angles = _REST_ANGLES

    # ------------------------------------------------------------------ geometry
    def target_angles(self, t: float) -> tuple[float, float] | None:
        """Return the unsmoothed gaze (yaw, pitch) in degrees at ``t``, or ``None`` if invalid.

        The target is moved into the character's frame (root position and heading at ``t``)
        and measured from the eyes; ``None`` when the target is not three finite numbers or
        lies within 1 cm of the eyes.
        """
        target = _vec3(self.target.sample(t))
        if target is None:
            return None
        root = _vec3(self.root_position.sample(t)) or (0.0, 0.0, 0.0)
        psi = _scalar(self.heading.sample(t)) * _DEG
        c, s = math.cos(psi), math.sin(psi)
        wx, wy, wz = target[0] - root[0], target[1] - root[1], target[2] - root[2]
        ex, ey, ez = self.eye_position
        dx = c * wx - s * wz - ex
        dy = wy - ey
        dz = s * wx + c * wz - ez
        horiz = math.hypot(dx, dz)
        if horiz * horiz + dy * dy < _MIN_DISTANCE * _MIN_DISTANCE:
            return None
        return (math.atan2(dx, dz) / _DEG, math.atan2(-dy, horiz) / _DEG)

    def _head_goal(self, gaze: float, share_lim: float, head_lim: float) -> float:
        # the head's share, then enough more that the eyes can reach, then the head's limit
        if not self.head_joints:
            return 0.0
        h = self.head_share * gaze
        if gaze - h > share_lim:
            h = gaze - share_lim
        elif gaze - h < -share_lim:
            h = gaze + share_lim
        return _clamp(h, head_lim)

    # ------------------------------------------------------------------ sampling
    def sample(self, t: float) -> Pose:
        """Advance the gaze to ``t`` and return the pose of the driven channels."""
        t = float(t)
        last = self._last_t
        snap = last is None or t < last or t - last > self.snap_after
        dt = 0.0 if snap or last is None else t - last
        self._last_t = t

        goal = self.target_angles(t)
        if goal is not None:
            gy = _clamp(goal[0], self.head_yaw_limit + self.eye_yaw_limit)
            gp = _clamp(goal[1], self.head_pitch_limit + self.eye_pitch_limit)
            self._goal = (gy, gp)
        gy, gp = self._goal
        hy = self._head_goal(gy, self.eye_yaw_limit, self.head_yaw_limit)
        hp = self._head_goal(gp, self.eye_pitch_limit, self.head_pitch_limit)
        if snap:
            self._gaze = (gy, gp)
            self._head = (hy, hp)
        elif dt > 0.0:
            ae = 1.0 - math.exp(-dt / self.eye_time)
            ah = 1.0 - math.exp(-dt / self.head_time)
            sy, sp = self._gaze
            self._gaze = (sy + (gy - sy) * ae, sp + (gp - sp) * ae)
            sy, sp = self._head
            self._head = (sy + (hy - sy) * ah, sp + (hp - sp) * ah)

        w = _scalar(self.weight.sample(t))
        w = 0.0 if not w > 0.0 else (1.0 if w > 1.0 else w)
        # (+ 0.0 turns -0.0 into 0.0: weight 0 gives exact identities)
        gaze_y, gaze_p = self._gaze[0] * w + 0.0, self._gaze[1] * w + 0.0
        head_y, head_p = self._head[0] * w + 0.0, self._head[1] * w + 0.0

        rot = self._template.copy()
        chain: Quat = (0.0, 0.0, 0.0, 1.0)
        for i, f in zip(self._head_idx, self._shares, strict=True):
            q = yaw_pitch_quat(f * head_y * _DEG, f * head_p * _DEG)
            rot[i] = q
            chain = quat.mul_tuple(chain, q)
        # the gaze direction seen from the head chain, clamped to the eyes' range
        cy, cp = math.cos(gaze_y * _DEG), math.cos(gaze_p * _DEG)
        direction = (math.sin(gaze_y * _DEG) * cp, -math.sin(gaze_p * _DEG), cy * cp)
        vx, vy, vz = quat.rotate_inv_tuple(chain, direction)
        eye_y = _clamp(math.atan2(vx, vz) / _DEG, self.eye_yaw_limit)
        eye_p = _clamp(math.atan2(-vy, math.hypot(vx, vz)) / _DEG, self.eye_pitch_limit)
        if w == 0.0:
            eye_y = eye_p = 0.0
        self.angles = GazeAngles(gaze_y, gaze_p, head_y, head_p, eye_y, eye_p)

        if self.mode == "bone":
            q_eye = yaw_pitch_quat(eye_y * _DEG, eye_p * _DEG)
            for i in self._eye_idx:
                rot[i] = q_eye
            return Pose(
                self.layout,
                rot,
                self._joint_mask,
                self._zero_weights,
                self._morph_mask,
                any_joint=True,
                any_morph=False,
            )
        weights = np.zeros(self.layout.n_morphs)
        left, right, up, down = self._look_idx
        if eye_y > 0.0:
            weights[left] = eye_y / self.eye_yaw_limit
        else:
            weights[right] = -eye_y / self.eye_yaw_limit
        if eye_p < 0.0:
            weights[up] = -eye_p / self.eye_pitch_limit
        else:
            weights[down] = eye_p / self.eye_pitch_limit
        return Pose(
            self.layout,
            rot,
            self._joint_mask,
            weights,
            self._morph_mask,
            any_joint=bool(self._head_idx),
            any_morph=True,
        )
