"""BVH motion → :class:`~woz_app.motion.clip.ClipData` on the humanoid channels.

The BVH rest pose is its zero-angle pose, so a joint's world delta is simply its global rotation
``G_j(t)`` (converted to scene axes); :mod:`woz_app.character.retarget` turns the deltas into
Pose rotations (``q_j = D_p⁻¹ · D_j``, unmapped intermediate joints folded into their mapped
descendants).  Applied to any skeleton that follows ``docs/conventions.md``, the clip reproduces
the BVH's world bone orientations *relative to the rest pose*; a target whose rest pose differs
from the BVH's zero pose (an A-pose BVH on a T-pose VRM) keeps that difference.

Scene axes: ``up_axis="z"`` files are turned by −90° about X (Z up → Y up, −Y forward → +Z).
With ``facing="auto"`` the result is then turned about +Y so that the rig's left side (left
minus right upper leg, else upper arm, at rest, snapped to a multiple of 90°) points along +X,
i.e. the rig faces +Z.

Root channels (metres):

* ``scale`` defaults to ``0.95 / rest hip height`` (the hips' height above the lowest joint or
  End Site in the zero pose, file units), so any BVH comes out with 0.95 m hips (CMU's unit is
  not a standard one); without legs, ``0.75 / (top − hips)``, else 1.
* ``root_position(t) = s · (p_hips(t) − (x₀, floor + h_rest, z₀))``: horizontally relative to the
  first frame, vertically the hip height above the floor minus the rest hip height (so a
  standing frame is 0 and a crouch is negative).  ``floor`` (file units along the up axis)
  defaults to the 2nd percentile of the lowest joint/End Site per frame.
* ``root_rotation`` is the hips' heading; the hips keep the remainder.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from woz_app.character.bvh import BvhFile
from woz_app.character.humanoid import match_humanoid
from woz_app.character.retarget import heading_split, local_deltas
from woz_app.character.skeleton import Skeleton
from woz_app.motion import quat
from woz_app.motion.arrays import FloatArray
from woz_app.motion.clip import ClipData, Interpolation, Track
from woz_app.motion.errors import ClipError

__all__ = ["BvhFrame", "bvh_frame", "bvh_rest_positions", "bvh_skeleton", "bvh_to_clip"]

_HIP_HEIGHT_M = 0.95
_UPPER_BODY_M = 0.75


class BvhFrame:
    """How a BVH file's space maps to scene space: rotation, scale and chosen humanoid.

    Attributes
    ----------
    rotation
        ``(4,)`` file axes → scene axes (up-axis change and facing fix).
    scale
        Metres per file unit.
    humanoid
        Bone → joint name used.
    hip_height
        Rest hip height in file units.
    """

    def __init__(
        self, rotation: FloatArray, scale: float, humanoid: dict[str, str], hip_height: float
    ) -> None:
        self.rotation = rotation
        self.scale = scale
        self.humanoid = humanoid
        self.hip_height = hip_height


def bvh_frame(
    bvh: BvhFile,
    scale: float | None = None,
    up_axis: str = "y",
    humanoid: Mapping[str, str] | None = None,
    facing: str = "auto",
) -> BvhFrame:
    """Work out the scene rotation, scale and humanoid map of a BVH file (see module doc)."""
    if up_axis.lower() not in ("y", "z"):
        raise ClipError(f"{bvh.source}: up_axis must be 'y' or 'z', got '{up_axis}'")
    if facing not in ("auto", "keep"):
        raise ClipError(f"{bvh.source}: facing must be 'auto' or 'keep', got '{facing}'")
    half = np.sqrt(0.5)
    rot = np.array([-half, 0.0, 0.0, half]) if up_axis.lower() == "z" else np.array([0, 0, 0, 1.0])
    if humanoid is None:
        # names first (tokens included), then the shape of the hierarchy for what they miss
        upright = quat.rotate(rot, bvh.rest_positions()) if bvh.n_joints else None
        hmap = dict(match_humanoid(bvh.names, bvh.parents, upright).bones)
    else:
        hmap = dict(humanoid)
    for bone, joint in hmap.items():
        if joint not in bvh.names:
            raise ClipError(f"{bvh.source}: humanoid bone '{bone}' names no joint '{joint}'")
    if "hips" not in hmap and bvh.n_joints and bvh.names[0] not in hmap.values():
        hmap["hips"] = bvh.names[0]
    rest = quat.rotate(rot, bvh.rest_positions())
    if facing == "auto":
        for a, b in (("leftUpperLeg", "rightUpperLeg"), ("leftUpperArm", "rightUpperArm")):
            if a in hmap and b in hmap:
                left = rest[bvh.index(hmap[a])] - rest[bvh.index(hmap[b])]
                if np.hypot(left[0], left[2]) > 1e-6 * (1.0 + np.abs(rest).max()):
                    quarter = np.round(np.arctan2(left[2], left[0]) / (np.pi / 2))
                    fix = quat.from_yaw(np.array(quarter * np.pi / 2))
                    rot = quat.mul(fix, rot)
                    rest = quat.rotate(fix, rest)
                break
    hips = bvh.index(hmap["hips"]) if "hips" in hmap else 0
    points = np.concatenate([rest, quat.rotate(rot, bvh.rest_end_sites())])
    hip_height = float(rest[hips, 1] - points[:, 1].min()) if bvh.n_joints else 0.0
    extent = float(points[:, 1].max() - rest[hips, 1]) if bvh.n_joints else 0.0
    if scale is None:
        if hip_height > 1e-9:
            scale = _HIP_HEIGHT_M / hip_height
        elif extent > 1e-9:
            scale = _UPPER_BODY_M / extent
        else:
            scale = 1.0
    if not np.isfinite(scale) or scale <= 0:
        raise ClipError(f"{bvh.source}: scale must be positive, got {scale}")
    return BvhFrame(rot, float(scale), hmap, hip_height)


def bvh_to_clip(
    bvh: BvhFile,
    name: str | None = None,
    scale: float | None = None,
    up_axis: str = "y",
    humanoid: Mapping[str, str] | None = None,
    *,
    joints: str = "humanoid",
    facing: str = "auto",
    floor: float | None = None,
    interpolation: Interpolation = Interpolation.LINEAR,
) -> ClipData:
    """Convert a BVH file to a clip on the humanoid channels (rest-relative, scene axes).

    Parameters
    ----------
    bvh
        The parsed file.
    name
        Clip name; default the file stem.
    scale
        Metres per file unit; default: hips 0.95 m above the floor at rest (module doc).
    up_axis
        ``"y"`` (default) or ``"z"``: the file's up axis.
    humanoid
        Bone → BVH joint name; default :func:`~woz_app.character.humanoid.match_humanoid` (names,
        then the hierarchy's shape for the bones the names miss).
        If ``hips`` is absent, the root joint is the hips.
    joints
        ``"humanoid"``: mapped bones only (unmapped joints folded into mapped descendants);
        ``"all"``: every joint, mapped ones under their bone name, the rest under their own
        name, each relative to its direct parent (for playback on the BVH's own skeleton,
        :func:`bvh_skeleton`).
    facing
        ``"auto"``: turn the rig to face +Z (from its left/right joints); ``"keep"``: don't.
    floor
        Floor height in file units along the up axis; default estimated from the motion.
    interpolation
        Of every track (default linear: mocap is dense).

    Returns
    -------
    ClipData
        One key per frame at ``i · frame_time``; duration ``(n − 1) · frame_time``.

    Raises
    ------
    ClipError
        No frames, bad options, or a humanoid map naming missing joints.
    """
    if bvh.n_frames == 0:
        raise ClipError(f"{bvh.source}: the BVH file has no frames")
    if joints not in ("humanoid", "all"):
        raise ClipError(f"joints must be 'humanoid' or 'all', got '{joints}'")
    frame = bvh_frame(bvh, scale, up_axis, humanoid, facing)
    c = frame.rotation
    g_rot, g_pos = bvh.forward_kinematics()
    world = quat.mul(quat.mul(c, g_rot), quat.conj(c))  # (n, J, 4) scene-frame world deltas
    bone_of = {joint: bone for bone, joint in frame.humanoid.items()}
    channel: dict[int, str] = {}
    for j, jname in enumerate(bvh.names):
        if jname in bone_of:
            channel[j] = bone_of[jname]
        elif joints == "all":
            channel[j] = jname
    parent: dict[str, str | None] = {}
    for j, cname in channel.items():
        p = bvh.parents[j]
        while p >= 0 and p not in channel:
            p = bvh.parents[p]
        parent[cname] = channel[p] if p >= 0 else None
    deltas = local_deltas({cname: world[:, j] for j, cname in channel.items()}, parent)

    times = bvh.times
    root_position = root_rotation = None
    hips_j = bvh.index(frame.humanoid["hips"]) if "hips" in frame.humanoid else -1
    if hips_j >= 0 and hips_j in channel:
        hips_name = channel[hips_j]
        if parent[hips_name] is None:
            heading, remainder = heading_split(world[:, hips_j])
            deltas[hips_name] = remainder
            root_rotation = Track(times, heading, interpolation)
        root_position = Track(
            times, _root_positions(bvh, frame, g_rot, g_pos, hips_j, floor), interpolation
        )
    stem = bvh.source.replace("\\", "/").rsplit("/", 1)[-1].split(".")[0]
    return ClipData(
        name=name or (stem if stem and not stem.startswith("<") else "bvh"),
        rotations={n: Track(times, q, interpolation) for n, q in deltas.items()},
        root_position=root_position,
        root_rotation=root_rotation,
        duration=bvh.duration,
    )


def _root_positions(
    bvh: BvhFile,
    frame: BvhFrame,
    g_rot: FloatArray,
    g_pos: FloatArray,
    hips: int,
    floor: float | None,
) -> FloatArray:
    c = frame.rotation
    pos = quat.rotate(c, g_pos)  # (n, J, 3) scene axes, file units
    if floor is None:
        tips = [
            g_pos[:, j] + quat.rotate(g_rot[:, j], jt.end_site)
            for j, jt in enumerate(bvh.joints)
            if jt.end_site is not None
        ]
        lows = pos[..., 1].min(axis=1)
        if tips:
            lows = np.minimum(lows, quat.rotate(c, np.stack(tips, axis=1))[..., 1].min(axis=1))
        floor = float(np.percentile(lows, 2.0))
    hip = pos[:, hips]
    origin = np.array([hip[0, 0], floor + frame.hip_height, hip[0, 2]])
    return np.asarray((hip - origin) * frame.scale, dtype=np.float64)


def bvh_skeleton(
    bvh: BvhFile,
    scale: float | None = None,
    up_axis: str = "y",
    humanoid: Mapping[str, str] | None = None,
    facing: str = "auto",
) -> Skeleton:
    """Return the BVH's own rest skeleton in scene axes and metres (identity rest rotations).

    Joint names are the BVH names; ``humanoid`` maps bones to joint indices.  Clips from
    :func:`bvh_to_clip` with the same options play on it; with ``joints="all"`` every joint
    moves.  The root's rest translation puts the hips ``hip_height`` above the origin.
    """
    frame = bvh_frame(bvh, scale, up_axis, humanoid, facing)
    offsets = quat.rotate(frame.rotation, bvh.offsets) * frame.scale
    for j, p in enumerate(bvh.parents):
        if p < 0:
            offsets[j] = [0.0, frame.hip_height * frame.scale, 0.0]
    return Skeleton(
        bvh.names,
        np.array(bvh.parents),
        offsets,
        humanoid={bone: bvh.index(joint) for bone, joint in frame.humanoid.items()},
    )


def bvh_rest_positions(bvh: BvhFile, frame: BvhFrame) -> dict[str, FloatArray]:
    """Return bone → zero-pose rest position (scene axes, metres) of the mapped joints."""
    rest = quat.rotate(frame.rotation, bvh.rest_positions()) * frame.scale
    return {bone: rest[bvh.index(joint)] for bone, joint in frame.humanoid.items()}
