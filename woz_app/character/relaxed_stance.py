"""A natural arms-down stance for a T-pose or A-pose rest: :class:`RelaxedStanceStage`.

Most model files rest in a T-pose (arms along ±X) or an A-pose (arms 30–45° below
horizontal).  A behaviour that leaves the arms alone (no ``idle`` clip) would show that rest.
:func:`relaxed_stance` computes, once at load, the joint rotations of a relaxed stance from the
rest world positions of the humanoid arm bones:

* ``leftUpperArm`` / ``rightUpperArm``: the smallest rotation that turns the rest upper arm
  (shoulder joint → elbow) to ``drop_deg`` below horizontal (default 77°), its horizontal part
  turned ``forward_deg`` (default 15°) from straight out to the side towards the front (+Z).
  From a T-pose with palms down the smallest rotation turns the palms towards the thighs;
* ``leftLowerArm`` / ``rightLowerArm``: a slight elbow bend, the forearm ``elbow_deg``
  (default 12°) further towards the front, without twist;
* the shoulders stay at rest (level in a T-pose), the hands follow the forearm;
* where the hand would end up by the thigh (hip joints as wide as the shoulders), the arm
  stays further out, down to ``min_drop_deg`` (70°) below horizontal.

A side whose rest upper arm already hangs ``down_deg`` (default 60°) or more below horizontal
gets no rotation (an arms-down rest is left as it is), as does a side without an upper or
lower arm bone.  A skeleton with neither arm gets no stance at all (``None``).

Rotations follow ``docs/conventions.md`` (rest-relative, world-aligned rest frames, character
space: +Y up, facing +Z, the character's left at +X), so they compose down the arm chain.

:class:`RelaxedStanceStage` (a :class:`~woz_app.character.pose_stages.PoseStage`) writes the
stance into the joint channels the behaviour's pose leaves *undefined* (``Pose.joint_mask``
false); a channel the behaviour defines is never touched.  A lower arm is bent only when its
upper arm is filled too (an elbow bend under an upper arm the behaviour moves would point the
forearm somewhere arbitrary).  ``character.toml`` ``stance = "rest"`` turns the stance off
(:func:`relaxed_stance_stages`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Final, NamedTuple

import numpy as np

from woz_app.character.model import Character
from woz_app.character.pose_stages import with_joint_rotations
from woz_app.character.skeleton import Skeleton
from woz_app.motion import quat
from woz_app.motion.arrays import FloatArray
from woz_app.motion.pose import ChannelLayout, Pose

__all__ = [
    "STANCE_OFF",
    "RelaxedStance",
    "RelaxedStanceStage",
    "arm_drop_deg",
    "relaxed_stance",
    "relaxed_stance_stages",
]

STANCE_OFF: Final = "rest"
"""The ``character.toml`` ``stance`` value that keeps the file's rest (no relaxed stance)."""

_SIDES: Final = ("left", "right")
_FORWARD: Final = np.array([0.0, 0.0, 1.0])
_CLEARANCE: Final = 0.12
"""The hand's clearance beyond the hip joint, as a fraction of the arm's length."""


@dataclass(frozen=True)
class RelaxedStance:
    """The stance of one skeleton: joint → rotation, and what was seen at rest.

    Attributes
    ----------
    rotations
        Humanoid bone name → ``(4,)`` rest-relative rotation ``(x, y, z, w)``, in the order
        ``leftUpperArm, leftLowerArm, rightUpperArm, rightLowerArm`` (bones present only).
    rest_drop_deg
        Side (``"left"``/``"right"``) → rest upper-arm angle below horizontal, degrees.
    relaxed
        The sides that were rotated (the others were already down).
    drop_deg
        Side → the upper-arm angle below horizontal chosen for it, degrees.
    """

    rotations: dict[str, FloatArray] = field(default_factory=dict)
    rest_drop_deg: dict[str, float] = field(default_factory=dict)
    relaxed: tuple[str, ...] = ()
    drop_deg: dict[str, float] = field(default_factory=dict)


class _Arm(NamedTuple):
    upper: FloatArray
    lower: FloatArray | None
    upper_direction: FloatArray
    fore_direction: FloatArray


def _arm(
    rest_upper: FloatArray,
    rest_fore: FloatArray | None,
    sign: float,
    drop_deg: float,
    forward_deg: float,
    elbow_deg: float,
) -> _Arm:
    """Return the upper- and lower-arm rotations of one side for one drop angle."""
    target = _target(sign, drop_deg, forward_deg)
    q_upper = quat.arc(rest_upper, target)
    if rest_fore is None:
        return _Arm(q_upper, None, target, target)
    now = quat.rotate(q_upper, rest_fore)  # the forearm after the upper arm turned
    front = _unit(_FORWARD - float(np.dot(_FORWARD, target)) * target)
    if front is None or elbow_deg == 0.0:
        return _Arm(q_upper, None, target, now)
    bend = math.radians(elbow_deg)
    goal = math.cos(bend) * target + math.sin(bend) * front
    world = quat.mul(quat.arc(now, goal), q_upper)  # the forearm's world-aligned delta
    return _Arm(q_upper, quat.mul(quat.conj(q_upper), world), target, goal)


def arm_drop_deg(direction: FloatArray) -> float:
    """Return the angle below horizontal (degrees, ``[-90, 90]``) of a direction ``(3,)``."""
    n = float(np.linalg.norm(direction))
    if n < 1e-12:
        return 0.0
    return math.degrees(math.asin(max(-1.0, min(1.0, -float(direction[1]) / n))))


def _unit(v: FloatArray) -> FloatArray | None:
    n = float(np.linalg.norm(v))
    if not n > 1e-9:
        return None
    out: FloatArray = v / n
    return out


def _target(side_sign: float, drop_deg: float, forward_deg: float) -> FloatArray:
    """Return the unit direction ``drop_deg`` below horizontal, ``forward_deg`` to the front."""
    drop, fwd = math.radians(drop_deg), math.radians(forward_deg)
    h = np.array([side_sign * math.cos(fwd), 0.0, math.sin(fwd)])
    return np.asarray(math.cos(drop) * h + np.array([0.0, -math.sin(drop), 0.0]))


def relaxed_stance(
    skeleton: Skeleton,
    *,
    drop_deg: float = 77.0,
    forward_deg: float = 15.0,
    elbow_deg: float = 12.0,
    down_deg: float = 60.0,
    min_drop_deg: float = 70.0,
) -> RelaxedStance | None:
    """Return the relaxed stance of ``skeleton`` (see the module docstring), or ``None``.

    Parameters
    ----------
    skeleton
        The character's skeleton; its humanoid map names the arm bones.
    drop_deg
        Target upper-arm angle below horizontal, degrees.
    forward_deg
        How far the upper arm's horizontal part turns from the side towards +Z, degrees.
    elbow_deg
        Elbow bend: the forearm's extra turn towards the front, degrees (needs a hand bone;
        0 for none).
    down_deg
        A rest upper arm this far below horizontal or more is left at rest, degrees.
    min_drop_deg
        Where the hand would touch the thigh (closer to the body's centre than the hip joint
        plus 12 % of the arm's length, wide-hipped or short-armed figures), the drop is
        reduced in 1° steps, but not below this, degrees.

    Returns
    -------
    RelaxedStance or None
        ``None`` when the skeleton has no humanoid arm (no upper arm with a lower arm on
        either side).  A stance with empty ``rotations`` when both arms already hang down.
    """
    hum = skeleton.humanoid
    pos = skeleton.rest_global[:, :3, 3]
    rotations: dict[str, FloatArray] = {}
    rest: dict[str, float] = {}
    drops: dict[str, float] = {}
    relaxed: list[str] = []
    for side, sign in zip(_SIDES, (1.0, -1.0), strict=True):
        ua, la = hum.get(f"{side}UpperArm"), hum.get(f"{side}LowerArm")
        if ua is None or la is None:
            continue
        d = _unit(pos[la] - pos[ua])
        if d is None:
            continue
        rest_drop = arm_drop_deg(d)
        rest[side] = rest_drop
        if rest_drop >= down_deg:
            continue
        hand = hum.get(f"{side}Hand")
        fore = None if hand is None else _unit(pos[hand] - pos[la])
        lengths = (
            float(np.linalg.norm(pos[la] - pos[ua])),
            0.0 if hand is None else float(np.linalg.norm(pos[hand] - pos[la])),
        )
        leg = hum.get(f"{side}UpperLeg")
        hips = hum.get("hips")
        # the hand must clear the thigh: its sideways offset from the hips must pass the hip
        # joint's by a margin
        clear = (
            None
            if leg is None or hips is None
            else sign * float(pos[leg][0] - pos[hips][0]) + _CLEARANCE * sum(lengths)
        )
        drop = drop_deg
        while True:
            arm = _arm(d, fore, sign, drop, forward_deg, elbow_deg)
            reach = lengths[0] * arm.upper_direction + lengths[1] * arm.fore_direction
            lateral = sign * float(pos[ua][0] + reach[0] - (0.0 if hips is None else pos[hips][0]))
            if clear is None or lateral >= clear or drop <= min_drop_deg:
                break
            drop = max(min_drop_deg, drop - 1.0)
        rotations[f"{side}UpperArm"] = arm.upper
        if arm.lower is not None:
            rotations[f"{side}LowerArm"] = arm.lower
        drops[side] = drop
        relaxed.append(side)
    if not rest:
        return None
    return RelaxedStance(rotations, rest, tuple(relaxed), drops)


class RelaxedStanceStage:
    """Fill the arm channels a pose leaves undefined with a :class:`RelaxedStance`.

    Parameters
    ----------
    stance
        The stance (from :func:`relaxed_stance`).

    Cost: one cached index lookup per layout and, when a channel is filled, a copy of the
    pose's rotation and mask arrays (a few microseconds).  Stateless; ``t`` is ignored.
    """

    name = "relaxed stance"

    def __init__(self, stance: RelaxedStance) -> None:
        self.stance = stance
        self._names: tuple[str, ...] = tuple(stance.rotations)
        self._values: FloatArray = (
            np.array([stance.rotations[n] for n in self._names])
            if self._names
            else np.zeros((0, 4))
        )
        # per name, the index in _names of the upper arm it needs filled too (-1: none)
        upper = {n: i for i, n in enumerate(self._names) if n.endswith("UpperArm")}
        self._needs: tuple[int, ...] = tuple(
            upper.get(n.replace("LowerArm", "UpperArm"), -1) if n.endswith("LowerArm") else -1
            for n in self._names
        )
        self._index: dict[ChannelLayout, tuple[int, ...]] = {}

    def channels(self) -> tuple[tuple[str, ...], tuple[str, ...]]:
        """Return the arm joints of the stance (no morphs)."""
        return self._names, ()

    def reset(self) -> None:
        """Nothing to forget (the stage is stateless)."""

    def _channel_index(self, layout: ChannelLayout) -> tuple[int, ...]:
        idx = self._index.get(layout)
        if idx is None:
            idx = tuple(layout.joint_index.get(n, -1) for n in self._names)
            if len(self._index) < 16:
                self._index[layout] = idx
        return idx

    def apply(self, pose: Pose, t: float) -> Pose:
        """Return ``pose`` with the stance in its undefined arm channels (``pose`` unchanged).

        Returns ``pose`` itself when it already defines every stance channel.
        """
        idx = self._channel_index(pose.layout)
        defined = pose.joint_mask
        fill = [i >= 0 and not defined[i] for i in idx]
        for k, need in enumerate(self._needs):
            if need >= 0 and not fill[need]:
                fill[k] = False
        if not any(fill):
            return pose
        rows = [k for k, f in enumerate(fill) if f]
        chans = [idx[k] for k in rows]
        rotations = pose.rotations.copy()
        mask = pose.joint_mask.copy()
        rotations[chans] = self._values[rows]
        mask[chans] = True
        return with_joint_rotations(pose, rotations, mask)


def _settings_stance(settings: Mapping[str, Any]) -> str:
    value = settings.get("stance")
    return value.strip().lower() if isinstance(value, str) else "relaxed"


def relaxed_stance_stages(character: Character) -> list[RelaxedStanceStage]:
    """Return ``[RelaxedStanceStage]`` for a character, or ``[]``.

    No stage when ``character.settings["stance"]`` is ``"rest"`` (:data:`STANCE_OFF`), when
    the character has no humanoid arm, or when its arms already hang down.  Any other
    ``stance`` value (or none) gives the relaxed stance.
    """
    settings = character.settings
    if isinstance(settings, Mapping) and _settings_stance(settings) == STANCE_OFF:
        return []
    stance = relaxed_stance(character.skeleton)
    if stance is None or not stance.rotations:
        return []
    return [RelaxedStanceStage(stance)]
