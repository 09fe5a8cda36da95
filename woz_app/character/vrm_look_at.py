"""VRM lookAt applied to the gaze the behaviour computed: :class:`VrmLookAtStage`.

The gaze layer (:class:`woz_app.motion.lookat.LookAt`) writes the eyes as ``leftEye`` /
``rightEye`` joint rotations ``Ry(yaw) · Rx(pitch)``: rest-relative, relative to the head chain
(pose rotations compose down the chain, ``docs/conventions.md``), which is the VRM 1.0
"lookAt space" (the head's rest frame: yaw about +Y, positive towards the character's left,
+X; pitch about +X, positive *down*).  This stage reads those angles back (the front of the
eye, ``R · (0, 0, 1)``: ``yaw = atan2(x, z)``, ``pitch = atan2(-y, hypot(x, z))``; any roll
is dropped) and applies the character's VRM lookAt (``Character.look_at``) as the VRM 1.0
specification (``VRMC_vrm-1.0/lookAt.md``) describes:

* type ``"bone"``: each eye's rotation is rewritten as ``Ry(yaw') · Rx(pitch')`` with
  ``yaw' = ±map(|yaw|)`` (left eye: ``rangeMapHorizontalOuter`` for yaw > 0, ``Inner`` for
  yaw < 0; right eye the other way round) and ``pitch' = ±map(|pitch|)``
  (``rangeMapVerticalDown`` for pitch > 0, ``Up`` for pitch < 0), where
  ``map(a) = min(a, inputMaxValue) / inputMaxValue · outputScale`` in degrees
  (:meth:`~woz_app.character.model.LookAtRange.map`);
* type ``"expression"``: the eye rotations are removed from the pose (left undefined: rest) and
  the ``lookLeft`` / ``lookRight`` (``rangeMapHorizontalOuter``), ``lookDown`` / ``lookUp``
  (``rangeMapVerticalDown`` / ``Up``) expression weights are written, ``map(angle)`` clamped
  to ``[0, 1]``; the opposite expression of each pair is 0.  With both eyes defined, the
  angles are their mean.

A pose that does not define an eye passes through unchanged for that eye (and, for the
expression type, a pose defining neither eye keeps its own look weights: a gaze already in
``mode="expression"``).  VRM 0.x ``firstPerson`` degree-map curves arrive here reduced to
their ``xRange`` / ``yRange`` (a linear map, see :class:`~woz_app.character.model.LookAt`).
The stage is stateless and ignores ``t``.
"""

from __future__ import annotations

import math
from typing import Final

from woz_app.character.model import Character, LookAt, LookAtRange
from woz_app.character.pose_stages import with_joint_rotations
from woz_app.motion.lookat import EYE_JOINTS, LOOK_EXPRESSIONS, yaw_pitch_quat
from woz_app.motion.pose import ChannelLayout, FloatArray, Pose

__all__ = [
    "VrmLookAtStage",
    "eye_angles",
    "mapped_expressions",
    "mapped_eye_angles",
    "vrm_look_at_stages",
]

_DEG: Final = math.pi / 180.0


def eye_angles(q: FloatArray) -> tuple[float, float]:
    """Return ``(yaw, pitch)`` in degrees of an eye rotation ``(x, y, z, w)`` (roll dropped).

    The inverse of ``Ry(yaw) · Rx(pitch)`` for ``|pitch| < 90°``; yaw in ``(-180°, 180°]``.
    """
    x, y, z, w = (float(v) for v in q)
    # the rotated front (0, 0, 1)
    fx = 2.0 * (x * z + w * y)
    fy = 2.0 * (y * z - w * x)
    fz = 1.0 - 2.0 * (x * x + y * y)
    return math.atan2(fx, fz) / _DEG, math.atan2(-fy, math.hypot(fx, fz)) / _DEG


def _signed(angle: float, positive: LookAtRange, negative: LookAtRange) -> float:
    if angle > 0.0:
        return positive.map(angle)
    if angle < 0.0:
        return -negative.map(angle)
    return 0.0


def mapped_eye_angles(look_at: LookAt, eye: str, yaw: float, pitch: float) -> tuple[float, float]:
    """Return the bone-type ``(yaw', pitch')`` in degrees for ``eye`` (``leftEye``/``rightEye``).

    Yaw > 0 (towards the character's left) is outward for the left eye and inward for the
    right eye; pitch > 0 is down.
    """
    if eye == "leftEye":
        out_yaw = _signed(yaw, look_at.horizontal_outer, look_at.horizontal_inner)
    else:
        out_yaw = _signed(yaw, look_at.horizontal_inner, look_at.horizontal_outer)
    return out_yaw, _signed(pitch, look_at.vertical_down, look_at.vertical_up)


def mapped_expressions(look_at: LookAt, yaw: float, pitch: float) -> dict[str, float]:
    """Return the expression-type weights (``lookLeft``, ``lookRight``, ``lookUp``, ``lookDown``).

    Each is ``map(|angle|)`` clamped to ``[0, 1]`` on its side, 0 on the other.
    """

    def clamp(v: float) -> float:
        return min(max(v, 0.0), 1.0)

    horizontal = clamp(look_at.horizontal_outer.map(yaw))
    down = clamp(look_at.vertical_down.map(pitch))
    up = clamp(look_at.vertical_up.map(pitch))
    return {
        "lookLeft": horizontal if yaw > 0.0 else 0.0,
        "lookRight": horizontal if yaw < 0.0 else 0.0,
        "lookUp": up if pitch < 0.0 else 0.0,
        "lookDown": down if pitch > 0.0 else 0.0,
    }


class VrmLookAtStage:
    """Apply a character's VRM lookAt to the eyes of a pose (see the module docstring).

    Parameters
    ----------
    look_at
        The character's lookAt settings.
    """

    name = "VRM lookAt"

    def __init__(self, look_at: LookAt) -> None:
        self.look_at = look_at
        self.expression = look_at.type == "expression"
        self._index: dict[ChannelLayout, tuple[tuple[int, ...], tuple[int, ...]]] = {}

    def channels(self) -> tuple[tuple[str, ...], tuple[str, ...]]:
        """Return the eye joints, and for the expression type the four look expressions."""
        return EYE_JOINTS, LOOK_EXPRESSIONS if self.expression else ()

    def reset(self) -> None:
        """Nothing to forget (the stage is stateless)."""

    def _channel_index(self, layout: ChannelLayout) -> tuple[tuple[int, ...], tuple[int, ...]]:
        found = self._index.get(layout)
        if found is None:
            found = (
                tuple(layout.joint_index.get(n, -1) for n in EYE_JOINTS),
                tuple(layout.morph_index.get(n, -1) for n in LOOK_EXPRESSIONS),
            )
            if len(self._index) < 16:
                self._index[layout] = found
        return found

    def apply(self, pose: Pose, t: float) -> Pose:
        """Return ``pose`` with the lookAt applied (``pose`` itself when it defines no eye)."""
        eyes, looks = self._channel_index(pose.layout)
        defined = pose.joint_mask
        present = [(name, i) for name, i in zip(EYE_JOINTS, eyes, strict=True) if i >= 0]
        present = [(name, i) for name, i in present if defined[i]]
        if not present:
            return pose
        rotations = pose.rotations.copy()
        mask = defined.copy()
        if not self.expression:
            for name, i in present:
                yaw, pitch = eye_angles(rotations[i])
                out_yaw, out_pitch = mapped_eye_angles(self.look_at, name, yaw, pitch)
                rotations[i] = yaw_pitch_quat(out_yaw * _DEG, out_pitch * _DEG)
            return with_joint_rotations(pose, rotations, mask)
        angles = [eye_angles(rotations[i]) for _, i in present]
        yaw = sum(a[0] for a in angles) / len(angles)
        pitch = sum(a[1] for a in angles) / len(angles)
        for _, i in present:
            rotations[i] = (0.0, 0.0, 0.0, 1.0)
            mask[i] = False
        weights = pose.weights.copy()
        morph_mask = pose.morph_mask.copy()
        values = mapped_expressions(self.look_at, yaw, pitch)
        for k, name in zip(looks, LOOK_EXPRESSIONS, strict=True):
            if k >= 0:
                weights[k] = values[name]
                morph_mask[k] = True
        return Pose(
            pose.layout,
            rotations,
            mask,
            weights,
            morph_mask,
            pose.defined_root_position,
            pose.defined_root_rotation,
            any_morph=True,
        )


def vrm_look_at_stages(character: Character) -> list[VrmLookAtStage]:
    """Return ``[VrmLookAtStage]`` for a character with a VRM lookAt, else ``[]``.

    No stage for a plain glTF (no ``look_at``), nor for the bone type when the humanoid has
    neither ``leftEye`` nor ``rightEye`` (nothing to rotate).
    """
    look_at = character.look_at
    if look_at is None:
        return []
    if look_at.type != "expression" and not any(
        e in character.skeleton.humanoid for e in EYE_JOINTS
    ):
        return []
    return [VrmLookAtStage(look_at)]
