"""Which way a clip's performer faces: :func:`detect_heading` from its first frames.

Character space is +Y up, facing +Z (``docs/conventions.md``); a heading is an angle about +Y
in degrees, ``atan2(x, z)`` of the facing direction (+Z is 0°, +X is 90°, −Z is 180°, −X is
−90°).

The facing is read from the world positions of the humanoid joints in the clip's first
frames (:data:`WINDOW_S`; a frame that is exactly the rest pose, as CMU's first T-pose frame
is, is skipped unless every frame is), not from the root channels, so it does not depend on
how the file's rest pose or root joint happens to be oriented:

1. the shoulder line (left minus right upper arm, else shoulder) and the hip line (left minus
   right upper leg): the facing is their horizontal perpendicular ``line × up``;
2. the toes: where both the lines and the feet (toes minus foot) are known and the lines'
   facing points away from the toes, it is reversed (the toes are in front of the ankles,
   whatever the left/right labels say), and the confidence drops;
3. without shoulder or hip line: from the hips to the toes.

Every frame and line contributes a unit vector weighted by how horizontal the line is; the
heading is the angle of their sum and the **confidence** its length over the sum of weights
(1: every frame and cue agree; 0: they cancel), times ``(1 + cos δ) / 2`` for the angle δ
between the lines' facing and the toes.  A heading within :data:`SNAP_DEG` of an axis is
snapped to it (a performer who stands or walks along +Z a few degrees off is not turned
sideways, so a walk keeps going straight along the axis); :class:`HeadingEstimate` says so.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from woz_app.motion import quat
from woz_app.motion.arrays import FloatArray
from woz_app.motion.base import Motion
from woz_app.motion.clip import ClipData
from woz_app.motion.names import HUMANOID_BONES, HUMANOID_PARENT

__all__ = [
    "SNAP_DEG",
    "WINDOW_S",
    "HeadingEstimate",
    "clip_bone_positions",
    "detect_heading",
    "heading_from_positions",
    "heading_of",
]

WINDOW_S = 0.3
"""Seconds at the start of a clip whose frames are read (sampled at :data:`_RATE_HZ`)."""
SNAP_DEG = 20.0
"""Headings within this many degrees of an axis (0°, ±90°, 180°) are snapped to it."""
_RATE_HZ = 30.0
_REST_RAD = math.radians(0.5)
"""A frame whose every rotation is within this angle of the identity is a rest frame."""
_UP = np.array([0.0, 1.0, 0.0])
_LINES = (
    ("shoulder line", ("leftUpperArm", "rightUpperArm"), ("leftShoulder", "rightShoulder")),
    ("hip line", ("leftUpperLeg", "rightUpperLeg"), None),
)
_FEET = (("leftFoot", "leftToes"), ("rightFoot", "rightToes"))


@dataclass(frozen=True)
class HeadingEstimate:
    """The facing of a clip's performer and the turn that makes it face +Z.

    Attributes
    ----------
    facing_deg
        The detected heading in degrees (``atan2(x, z)``, in ``(-180, 180]``), unsnapped.
    turn_deg
        The rotation about +Y (degrees, in ``(-180, 180]``) that makes the clip face +Z:
        ``−facing_deg``, or minus the axis it was snapped to.
    snapped
        Whether ``facing_deg`` lay within ``SNAP_DEG`` of an axis and was snapped.
    confidence
        0 to 1 (module notes); below about 0.5 the frames disagree about the facing.
    cues
        The cues used, e.g. ``("shoulder line", "hip line", "toes")``.
    frames
        The number of frames read.
    reversed_by_toes
        Whether the toes pointed against the left/right lines' facing (which was reversed).
    """

    facing_deg: float
    turn_deg: float
    snapped: bool
    confidence: float
    cues: tuple[str, ...]
    frames: int
    reversed_by_toes: bool = False

    def describe(self) -> str:
        """One line: what the clip faces, how sure, and what turn it gets."""
        how = ", ".join(self.cues)
        text = (
            f"faces {_deg(self.facing_deg)}° (from {how}, {self.frames} frames, "
            f"confidence {self.confidence:.2f})"
        )
        if self.snapped:
            text += f", snapped to {_deg(-self.turn_deg)}°"
        if self.reversed_by_toes:
            text += "; its left/right labels point backwards, the toes decided"
        if abs(self.turn_deg) < 1e-9:
            return text + "; not turned"
        return text + f"; turned by {_deg(self.turn_deg)}° to face +Z"


def _deg(value: float) -> str:
    """Whole degrees in ``(-180, 180]`` as text, never ``-0``."""
    text = f"{_wrap(value):.0f}"
    return "0" if text == "-0" else text


def _wrap(deg: float) -> float:
    """Return ``deg`` wrapped into ``(-180, 180]``."""
    out = math.fmod(deg, 360.0)
    if out <= -180.0:
        out += 360.0
    elif out > 180.0:
        out -= 360.0
    return out + 0.0  # no -0.0


def heading_of(direction: FloatArray) -> float:
    """Return the heading in degrees of a direction's horizontal part (``atan2(x, z)``)."""
    return _wrap(math.degrees(math.atan2(float(direction[0]), float(direction[2]))))


def _horizontal(v: FloatArray) -> tuple[FloatArray, float]:
    """Return the unit horizontal part of ``v`` and its share of ``|v|`` (0 for a zero v)."""
    flat = np.array([v[0], 0.0, v[2]], dtype=np.float64)
    n = float(np.linalg.norm(flat))
    full = float(np.linalg.norm(v))
    if n < 1e-9 or full < 1e-12:
        return np.zeros(3), 0.0
    return flat / n, n / full


def heading_from_positions(
    frames: Sequence[Mapping[str, FloatArray]], *, snap_deg: float = SNAP_DEG
) -> HeadingEstimate | None:
    """Detect the facing from per-frame bone → world position (character space, any units).

    Parameters
    ----------
    frames
        One mapping per frame of humanoid bone name → ``(3,)`` position (+Y up).
    snap_deg
        Snap tolerance in degrees (0: never snap).

    Returns
    -------
    HeadingEstimate or None
        ``None`` when no cue is available (no shoulder or hip pair and no toes).
    """
    lines = np.zeros(3)
    line_weight = 0.0
    feet = np.zeros(3)
    feet_weight = 0.0
    hips_toes = np.zeros(3)
    hips_toes_weight = 0.0
    cues: list[str] = []
    for pos in frames:
        for label, pair, fallback in _LINES:
            a, b = pair
            if not (a in pos and b in pos) and fallback is not None:
                a, b = fallback
            if a in pos and b in pos:
                u, w = _horizontal(np.cross(np.asarray(pos[a]) - pos[b], _UP))
                if w > 0.0:
                    lines += w * u
                    line_weight += w
                    if label not in cues:
                        cues.append(label)
        toes = [np.asarray(pos[t]) for f, t in _FEET if f in pos and t in pos]
        for f, t in _FEET:
            if f in pos and t in pos:
                u, w = _horizontal(np.asarray(pos[t]) - pos[f])
                feet += w * u
                feet_weight += w
        if toes and "hips" in pos:
            u, w = _horizontal(np.mean(toes, axis=0) - pos["hips"])
            hips_toes += w * u
            hips_toes_weight += w
    reversed_by_toes = False
    agreement = 1.0
    if line_weight > 0.0 and float(np.linalg.norm(lines)) > 1e-9:
        direction, resultant = lines, float(np.linalg.norm(lines)) / line_weight
        if feet_weight > 0.0 and float(np.linalg.norm(feet)) > 1e-9:
            cos = float(np.dot(lines, feet) / (np.linalg.norm(lines) * np.linalg.norm(feet)))
            cues.append("toes")
            if cos < 0.0:
                direction, cos, reversed_by_toes = -lines, -cos, True
            agreement = 0.5 * (1.0 + cos)
    elif hips_toes_weight > 0.0 and float(np.linalg.norm(hips_toes)) > 1e-9:
        direction = hips_toes
        resultant = float(np.linalg.norm(hips_toes)) / hips_toes_weight
        cues.append("hips to toes")
    else:
        return None
    facing = heading_of(direction)
    axis = 90.0 * round(facing / 90.0)
    snapped = snap_deg > 0.0 and abs(facing - axis) <= snap_deg
    turn = _wrap(-(axis if snapped else facing))
    confidence = max(0.0, min(1.0, resultant * agreement))
    return HeadingEstimate(
        facing, turn, bool(snapped), confidence, tuple(cues), len(frames), reversed_by_toes
    )


def clip_bone_positions(
    clip: ClipData, rest: Mapping[str, FloatArray], times: FloatArray
) -> list[dict[str, FloatArray]]:
    """World positions of a humanoid clip's bones played on a rest pose, at ``times``.

    ``rest`` is bone → rest position (world-aligned, character space) of the skeleton the clip
    is played on (for a file clip, the skeleton it was recorded on).  Forward kinematics of
    the rest-relative convention: ``D_hips = R_root · q_hips``, ``D_b = D_p · q_b`` and
    ``x_b = x_p + D_p · (rest_b − rest_p)`` for ``p`` the nearest ancestor present in
    ``rest``; the hips stand at ``root_position + R_root · rest_hips``.  Joints between two
    mapped bones that the clip folded away are taken as unrotated.
    """
    from woz_app.motion.keyframes import Keyframes

    motion = Keyframes(clip)
    bones = [b for b in HUMANOID_BONES if b in rest]
    parent: dict[str, str | None] = {}
    for bone in bones:
        up = HUMANOID_PARENT.get(bone)
        while up is not None and up not in rest:
            up = HUMANOID_PARENT.get(up)
        parent[bone] = up
    out: list[dict[str, FloatArray]] = []
    for t in np.asarray(times, dtype=np.float64).reshape(-1):
        pose = motion.sample(float(t))
        root_q = np.asarray(pose.root_rotation, dtype=np.float64)
        root_p = np.asarray(pose.root_position, dtype=np.float64)
        world: dict[str, FloatArray] = {}
        pos: dict[str, FloatArray] = {}
        for bone in bones:  # HUMANOID_BONES lists parents before children
            q = np.asarray(pose.rotation(bone), dtype=np.float64)
            p = parent[bone]
            if p is None:
                world[bone] = quat.mul(root_q, q)
                pos[bone] = root_p + quat.rotate(root_q, np.asarray(rest[bone], dtype=np.float64))
            else:
                world[bone] = quat.mul(world[p], q)
                offset = np.asarray(rest[bone], dtype=np.float64) - rest[p]
                pos[bone] = pos[p] + quat.rotate(world[p], offset)
        out.append(pos)
    return out


def _sample_times(clip: ClipData, window_s: float) -> FloatArray:
    end = min(clip.length, window_s)
    n = max(1, math.floor(end * _RATE_HZ + 1e-9) + 1)
    return np.arange(n, dtype=np.float64) / _RATE_HZ


def _is_rest(motion: Motion, names: list[str], t: float) -> bool:
    pose = motion.sample(t)
    qs = [np.asarray(pose.rotation(n)) for n in names]
    qs.append(np.asarray(pose.root_rotation))
    return all(2.0 * math.acos(min(1.0, abs(float(q[3])))) < _REST_RAD for q in qs)


def detect_heading(
    clip: ClipData,
    rest: Mapping[str, FloatArray],
    *,
    window_s: float = WINDOW_S,
    snap_deg: float = SNAP_DEG,
) -> HeadingEstimate | None:
    """Detect which way a humanoid clip's performer faces in its first frames.

    Parameters
    ----------
    clip
        A clip on humanoid bone names (rest-relative, character space).
    rest
        Bone → rest position of the skeleton the clip was recorded on (for a BVH file
        :func:`~woz_app.character.bvh_clip.bvh_rest_positions`).
    window_s
        Seconds read from the start (frames every 1/30 s; the first is always read).
    snap_deg
        Snap tolerance in degrees.

    Returns
    -------
    HeadingEstimate or None
        ``None`` when the clip has no shoulder, hip or foot bones to read.
    """
    from woz_app.motion.keyframes import Keyframes

    motion, names = Keyframes(clip), list(clip.rotations)
    times = _sample_times(clip, window_s)
    if times.size > 1 and _is_rest(motion, names, float(times[0])):
        moving = [t for t in times[1:] if not _is_rest(motion, names, float(t))]
        if moving:
            times = np.array(moving)
        elif clip.length > window_s:  # a held rest pose first: read the next window
            later = np.linspace(window_s, min(clip.length, 2 * window_s + 1.0), 10)
            moving = [t for t in later if not _is_rest(motion, names, float(t))]
            times = np.array(moving) if moving else times
    return heading_from_positions(clip_bone_positions(clip, rest, times), snap_deg=snap_deg)
