"""Fitting a humanoid clip to one target character: missing bones and a different rest pose.

* :func:`fit_clip_to_bones`: a target without some of the clip's bones (many VRMs have no
  ``upperChest``) gets their rotations composed into the present descendants, which keeps the
  present bones' world orientations exact.
* :func:`align_rest`: a clip recorded on a rest pose other than the target's (CMU's zero pose
  has legs splayed by 20°, Biovision's has the arms hanging down; VRM's is a T-pose) is turned so
  that the target reproduces the source's *absolute* bone directions, not just the deltas.
* :func:`fit_clip` does both and scales the root translation by the ratio of leg lengths;
  a clip recorded on a skeleton that matches too few of the target's required humanoid bones
  (:func:`check_matched`) is refused with a message naming the missing bones.
"""

from __future__ import annotations

import itertools
from collections.abc import Collection, Mapping

import numpy as np

from woz_app.character.skeleton import Skeleton
from woz_app.motion import quat
from woz_app.motion.arrays import FloatArray
from woz_app.motion.clip import ClipData, Interpolation, Track
from woz_app.motion.errors import ClipError
from woz_app.motion.names import HUMANOID_BONES, HUMANOID_PARENT, REQUIRED_HUMANOID_BONES

__all__ = [
    "BONE_CHILDREN",
    "align_rest",
    "check_matched",
    "fit_clip",
    "fit_clip_to_bones",
    "leg_length",
    "rest_directions",
    "skeleton_rest_positions",
]


def fit_clip_to_bones(clip: ClipData, bones: Collection[str]) -> ClipData:
    """Re-express a humanoid clip for a character that lacks some of its bones.

    A Pose rotation is relative to the nearest *present* humanoid ancestor, so when a target
    lacks a bone the clip drives (many VRMs have no ``upperChest``), that bone's rotation must
    be composed into its present descendants: ``q'_c = q_m1 · q_m2 · … · q_c`` for the missing
    bones ``m`` between ``c`` and its nearest present ancestor (top first).  The world
    orientations of the present bones are then reproduced exactly; positions below a missing
    bone shift by its (absent) length.  Missing bones without a present descendant (fingers
    on a rig without fingers, ``jaw``) are dropped.  Non-humanoid channels are kept as they are.

    Tracks with identical key times are composed key by key (interpolation kept, explicit
    tangents dropped); otherwise they are sampled with :class:`~woz_app.motion.keyframes.Keyframes`
    at the union of their key times and written as LINEAR tracks.

    Parameters
    ----------
    clip
        A clip on humanoid bone names.
    bones
        The humanoid bones the target character has.

    Returns
    -------
    ClipData
        ``clip`` itself when the target has every bone it drives.
    """
    present = set(bones)
    missing = {b for b in clip.rotations if b in HUMANOID_PARENT and b not in present}
    if not missing:
        return clip
    rotations = {n: t for n, t in clip.rotations.items() if n not in missing}
    for bone in HUMANOID_BONES:
        if bone not in present:
            continue
        chain: list[str] = []
        up = HUMANOID_PARENT[bone]
        while up is not None and up not in present:
            if up in missing:
                chain.append(up)
            up = HUMANOID_PARENT[up]
        if not chain:
            continue
        names = [*reversed(chain)] + ([bone] if bone in clip.rotations else [])
        rotations[bone] = _compose([clip.rotations[n] for n in names], clip.name)
    return ClipData(
        name=clip.name,
        rotations=rotations,
        weights=clip.weights,
        root_position=clip.root_position,
        root_rotation=clip.root_rotation,
        duration=clip.duration,
    )


def _compose(tracks: list[Track], name: str) -> Track:
    """Product ``tracks[0] · tracks[1] · …`` of rotation tracks as one track."""
    first = tracks[0]
    if all(np.array_equal(t.times, first.times) for t in tracks):
        q = first.values
        for t in tracks[1:]:
            q = quat.mul(q, t.values)
        interps = {t.interpolation for t in tracks}
        interp = first.interpolation if len(interps) == 1 else Interpolation.LINEAR
        return Track(first.times, quat.make_continuous(q), interp)
    from woz_app.motion.keyframes import Keyframes

    times = np.unique(np.concatenate([t.times for t in tracks]))
    channels = {f"_{i}": t for i, t in enumerate(tracks)}
    motion = Keyframes(ClipData(name, channels))
    q = np.zeros((times.size, 4))
    for k, time in enumerate(times):
        pose = motion.sample(float(time))
        acc = pose.rotation("_0")
        for i in range(1, len(tracks)):
            acc = quat.mul(acc, pose.rotation(f"_{i}"))
        q[k] = acc
    return Track(times, quat.make_continuous(q), Interpolation.LINEAR)


# ---------------------------------------------------------------------- rest-pose alignment


def _bone_children() -> dict[str, tuple[str, ...]]:
    """Per bone, the bones its rest direction points to (first present wins)."""
    out: dict[str, tuple[str, ...]] = {
        "spine": ("chest", "upperChest", "neck", "head"),
        "chest": ("upperChest", "neck", "head"),
        "upperChest": ("neck", "head"),
        "neck": ("head",),
    }
    for side in ("left", "right"):
        out[f"{side}Shoulder"] = (f"{side}UpperArm",)
        out[f"{side}UpperArm"] = (f"{side}LowerArm",)
        out[f"{side}LowerArm"] = (f"{side}Hand",)
        out[f"{side}Hand"] = tuple(
            f"{side}{f}Proximal" for f in ("Middle", "Index", "Ring", "Little")
        )
        out[f"{side}UpperLeg"] = (f"{side}LowerLeg",)
        out[f"{side}LowerLeg"] = (f"{side}Foot",)
        out[f"{side}Foot"] = (f"{side}Toes",)
        for finger, segs in (
            ("Thumb", ("Metacarpal", "Proximal", "Distal")),
            ("Index", ("Proximal", "Intermediate", "Distal")),
            ("Middle", ("Proximal", "Intermediate", "Distal")),
            ("Ring", ("Proximal", "Intermediate", "Distal")),
            ("Little", ("Proximal", "Intermediate", "Distal")),
        ):
            for a, b in itertools.pairwise(segs):
                out[f"{side}{finger}{a}"] = (f"{side}{finger}{b}",)
    return out


BONE_CHILDREN: dict[str, tuple[str, ...]] = _bone_children()
"""Bone → the bones (in preference order) that define its rest direction."""


def rest_directions(positions: Mapping[str, FloatArray]) -> dict[str, FloatArray]:
    """Return unit rest directions of bones from rest positions (world-aligned, any units).

    A bone's direction points to the first of :data:`BONE_CHILDREN` that is present and not
    at the same place; bones without one (hips, head, toes, last finger segments) are absent.
    """
    out: dict[str, FloatArray] = {}
    for bone, children in BONE_CHILDREN.items():
        if bone not in positions:
            continue
        for child in children:
            if child in positions:
                d = np.asarray(positions[child], dtype=np.float64) - positions[bone]
                n = float(np.linalg.norm(d))
                if n > 1e-9:
                    out[bone] = d / n
                    break
    return out


def _arc(a: FloatArray, b: FloatArray) -> FloatArray:
    """Return the shortest rotation taking unit vector ``a`` to unit vector ``b``."""
    c = float(np.dot(a, b))
    axis = np.cross(a, b)
    if c < -1.0 + 1e-12:
        ortho = np.cross(a, [1.0, 0.0, 0.0])
        if np.linalg.norm(ortho) < 1e-6:
            ortho = np.cross(a, [0.0, 1.0, 0.0])
        ortho /= np.linalg.norm(ortho)
        return np.array([*ortho, 0.0])
    q = np.array([*axis, 1.0 + c])
    return np.asarray(q / np.linalg.norm(q), dtype=np.float64)


def align_rest(
    clip: ClipData,
    source: Mapping[str, FloatArray],
    target: Mapping[str, FloatArray],
) -> ClipData:
    """Make a clip reproduce the source's *absolute* bone directions on a target rest pose.

    Pose rotations are rest-relative, so a clip recorded on an A-pose (or a BVH whose zero
    pose has splayed legs or hanging arms) keeps that rest offset on a T-pose character.  With
    ``A_b`` the shortest rotation taking the target's rest direction of bone ``b`` to the
    source's, the target's world delta becomes ``D'_b = D_b · A_b``, i.e.
    ``q'_b = A_p⁻¹ · q_b · A_b`` (``p`` the nearest present humanoid ancestor).  Bones without
    a direction inherit their parent's ``A`` (hands without fingers, the head, toes).  The map
    is linear per bone, so keys, interpolation and tangents are kept; bones the clip does not
    drive but whose ``A_p⁻¹ · A_b`` is not the identity get a constant one-key track.

    Parameters
    ----------
    clip
        A humanoid clip whose bones are all present on the target (see :func:`fit_clip_to_bones`).
    source, target
        Bone → rest position (world-aligned, character space; units need not match) of the
        skeleton the clip was recorded on and of the one it will play on.
    """
    src_dirs = rest_directions({b: p for b, p in source.items() if b in target})
    tgt_dirs = rest_directions({b: p for b, p in target.items() if b in source})
    align: dict[str, FloatArray] = {}
    identity = np.array([0.0, 0.0, 0.0, 1.0])
    for bone in HUMANOID_BONES:
        if bone not in target:
            continue
        if bone in src_dirs and bone in tgt_dirs:
            align[bone] = _arc(tgt_dirs[bone], src_dirs[bone])
        else:
            up = _present_parent(bone, target)
            align[bone] = align[up] if up is not None else identity
    rotations = dict(clip.rotations)
    for bone, a_b in align.items():
        up = _present_parent(bone, target)
        a_p = align[up] if up is not None else identity
        left, right = quat.conj(a_p), a_b
        track = rotations.get(bone)
        if track is not None:
            rotations[bone] = _mapped(track, left, right)
        elif bone in source and abs(abs(float(quat.mul(left, right)[3])) - 1.0) > 1e-9:
            rotations[bone] = Track(np.zeros(1), quat.mul(left, right)[None, :])
    return ClipData(
        name=clip.name,
        rotations=rotations,
        weights=clip.weights,
        root_position=clip.root_position,
        root_rotation=clip.root_rotation,
        duration=clip.duration,
    )


def _present_parent(bone: str, present: Collection[str]) -> str | None:
    up = HUMANOID_PARENT.get(bone)
    while up is not None and up not in present:
        up = HUMANOID_PARENT.get(up)
    return up


def _mapped(track: Track, left: FloatArray, right: FloatArray) -> Track:
    """``left · v · right`` of every key and tangent of a rotation track (exact)."""

    def f(v: FloatArray | None) -> FloatArray | None:
        return None if v is None else quat.mul(quat.mul(left, v), right)

    values = f(track.values)
    assert values is not None
    return Track(
        track.times, values, track.interpolation, f(track.in_tangents), f(track.out_tangents)
    )


def skeleton_rest_positions(
    skeleton: Skeleton, humanoid: Mapping[str, int] | None = None
) -> dict[str, FloatArray]:
    """Return bone → rest position (character space, metres) of a skeleton's humanoid bones."""
    hmap = skeleton.humanoid if humanoid is None else humanoid
    return {bone: skeleton.rest_global[node, :3, 3].copy() for bone, node in hmap.items()}


def leg_length(rest: Mapping[str, FloatArray]) -> float | None:
    """Return the height of the hips above the feet (ankles) at rest, or ``None``."""
    feet = [rest[b] for b in ("leftFoot", "rightFoot") if b in rest]
    if "hips" not in rest or not feet:
        return None
    height = float(rest["hips"][1] - np.mean([f[1] for f in feet]))
    return height if height > 1e-6 else None


_SHOWN_MISSING = 5
"""How many missing bones a refusal names before it gives the count."""


def check_matched(
    clip: ClipData,
    target_bones: Collection[str],
    source_bones: Collection[str],
    source: str = "",
) -> None:
    """Refuse a clip whose skeleton matches fewer than half the target's required bones.

    The bones that count are the VRM required humanoid bones (hips, spine, head, upper and
    lower arms, hands, upper and lower legs, feet) that the target has; one is matched when
    the clip's source skeleton has it and the clip drives it (a bone the clip leaves at rest
    still counts when the source has it).  An upper-body clip (9 of 15) passes; a BVH whose
    joint names gave only the hips does not.  A target with none of them is not checked.

    Raises
    ------
    ClipError
        One line: ``SOURCE: the clip's skeleton matches only N of the character's M required
        humanoid bones; missing: a, b, c, d, e (+K more)``.
    """
    required = [b for b in HUMANOID_BONES if b in REQUIRED_HUMANOID_BONES and b in target_bones]
    if not required:
        return
    have = set(source_bones) | {b for b in clip.rotations if b in REQUIRED_HUMANOID_BONES}
    matched = [b for b in required if b in have]
    if 2 * len(matched) >= len(required):
        return
    missing = [b for b in required if b not in have]
    shown = ", ".join(missing[:_SHOWN_MISSING])
    more = len(missing) - _SHOWN_MISSING
    tail = f" (+{more} more)" if more > 0 else ""
    where = f"{source}: " if source else f"clip '{clip.name}': "
    raise ClipError(
        f"{where}the clip's skeleton matches only {len(matched)} of the character's "
        f"{len(required)} required humanoid bones; missing: {shown}{tail} "
        "(name its joints in the usual way, e.g. LeftArm/LeftForeArm, or map them)"
    )


def fit_clip(
    clip: ClipData,
    target: Skeleton,
    source_rest: Mapping[str, FloatArray] | None = None,
    *,
    scale_root: bool = True,
    source: str = "",
) -> ClipData:
    """Fit a humanoid clip to a target skeleton: missing bones, rest pose, root scale.

    Parameters
    ----------
    clip
        The clip.
    target
        The skeleton it will play on.
    source_rest
        Bone → rest position (metres) of the skeleton the clip was recorded on; ``None`` skips
        the rest alignment and root scaling (woz clip JSON is authored for the convention).
    scale_root
        Scale ``root_position`` by the ratio of the target's to the source's hip height above
        the ankles, so that strides fit the target's legs (no foot sliding from size alone).
    source
        The clip's file, for the message of a refusal.

    Raises
    ------
    ClipError
        With ``source_rest``: the source skeleton matches too few of the target's required
        humanoid bones (:func:`check_matched`).
    """
    if source_rest:
        check_matched(clip, target.humanoid, source_rest, source)
    out = fit_clip_to_bones(clip, target.humanoid)
    if not source_rest:
        return out
    target_rest = skeleton_rest_positions(target)
    out = align_rest(out, source_rest, target_rest)
    src_h, tgt_h = leg_length(source_rest), leg_length(target_rest)
    if scale_root and out.root_position is not None and src_h and tgt_h:
        k = tgt_h / src_h
        rp = out.root_position
        scaled = Track(
            rp.times,
            rp.values * k,
            rp.interpolation,
            None if rp.in_tangents is None else rp.in_tangents * k,
            None if rp.out_tangents is None else rp.out_tangents * k,
        )
        out = ClipData(
            name=out.name,
            rotations=out.rotations,
            weights=out.weights,
            root_position=scaled,
            root_rotation=out.root_rotation,
            duration=out.duration,
        )
    return out
