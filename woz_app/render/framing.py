"""Default camera framings of a character: conversational (head and torso) and full body.

No GL here: a framing is an :class:`~woz_app.render.orbit.OrbitCamera` computed from a few
heights of the character (:class:`FigureHeights`), taken from its skinned rest-pose vertices
and its humanoid bones (:func:`heights_of`).

* ``conversation`` (the default of the desk, the participant window and ``woz-app render``):
  the frame spans from just below the hips to just above the head, seen from slightly above
  the frame centre (about eye height for an adult: 1.4–1.5 m for a 1.7 m figure), 30° vertical
  field of view, about 1.7 m away for an adult — what a conversation partner sees.
* ``full``: the whole figure from feet to head with a margin.

The camera distance is chosen so that the span fills the vertical field of view; in a
portrait view the width of the shoulders (``width_m``) is kept in frame too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum
from typing import Any

import numpy as np
import numpy.typing as npt

from woz_app.motion.arrays import FloatArray
from woz_app.render.orbit import OrbitCamera, distance_range

__all__ = [
    "DESK_YAW_DEG",
    "STAND_IN",
    "FigureHeights",
    "Framing",
    "box_in_view",
    "character_box",
    "clip_planes",
    "drawable_heights",
    "effective_framing",
    "framed_span",
    "framing_camera",
    "heights_of",
    "span_camera",
]


YFOV_DEG = 30.0
DESK_YAW_DEG = 12.0
"""The desk view and ``woz-app render`` look from a little to the character's left; the
participant window looks straight at it (yaw 0)."""
PITCH_DEG = {"conversation": 5.0, "full": 6.0}


class Framing(StrEnum):
    """Which part of the character the default camera shows."""

    CONVERSATION = "conversation"
    FULL = "full"


@dataclass(frozen=True, slots=True)
class FigureHeights:
    """Heights of a standing figure in character space (metres, +Y up).

    Attributes
    ----------
    bottom_y, top_y
        Lowest and highest point of the mesh (soles, top of the head).
    hips_y, eye_y
        Height of the hips joint and of the eyes.
    center_x, center_z
        Horizontal centre the camera looks at.
    width_m
        Shoulder width to keep in frame (conversational framing in narrow views).
    half_x, half_z
        Half the mesh's extent along x and z about ``center_x``/``center_z`` (its bounds, for
        :func:`character_box` and the full framing's width; default a standing adult's).
    has_head
        Whether the character has a head (or eye) bone above its hips; one without (a prop,
        a cube, an unmapped model) is framed whole in the conversational framing too.
    """

    bottom_y: float
    top_y: float
    hips_y: float
    eye_y: float
    center_x: float = 0.0
    center_z: float = 0.0
    width_m: float = 0.5
    half_x: float = 0.85
    half_z: float = 0.25
    has_head: bool = True

    @property
    def height_m(self) -> float:
        """Total height (at least 1 mm)."""
        return max(self.top_y - self.bottom_y, 1e-3)


STAND_IN = FigureHeights(bottom_y=0.0, top_y=1.72, hips_y=0.95, eye_y=1.6)
"""The primitive stand-in figure (:mod:`woz_app.render.figure`)."""


def framing_camera(
    heights: FigureHeights,
    framing: Framing | str = Framing.CONVERSATION,
    *,
    yaw_deg: float = 0.0,
    aspect: float = 4.0 / 3.0,
    yfov_deg: float = YFOV_DEG,
) -> OrbitCamera:
    """Return the camera that frames ``heights`` as ``framing`` asks.

    Parameters
    ----------
    heights
        The figure.
    framing
        ``conversation`` (head to just below the hips) or ``full`` (feet to head).
    yaw_deg
        Orbit angle about the figure (0 = straight in front).
    aspect
        Width / height of the view, for keeping the shoulders in a narrow view.
    yfov_deg
        Vertical field of view in degrees.

    Raises
    ------
    ValueError
        An unknown framing name.
    """
    mode = effective_framing(heights, framing)
    lo, hi = framed_span(heights, mode)
    return span_camera(
        lo,
        hi,
        (heights.center_x, heights.center_z),
        mode,
        width_m=heights.width_m,
        size_m=heights.height_m,
        half_xz=(heights.half_x, heights.half_z),
        upright=heights.has_head,
        yaw_deg=yaw_deg,
        aspect=aspect,
        yfov_deg=yfov_deg,
    )


MARGIN_FRACTION = 0.04
"""Margin above the head (and below the feet at full framing), as a fraction of the height."""
BELOW_HIPS_FRACTION = 0.06
"""The conversational frame ends this fraction of the height below the hips."""


def effective_framing(heights: FigureHeights, framing: Framing | str) -> Framing:
    """Return ``framing``, or :attr:`Framing.FULL` for a character without a head bone.

    Raises
    ------
    ValueError
        An unknown framing name.
    """
    mode = Framing(framing)
    return Framing.FULL if mode is Framing.CONVERSATION and not heights.has_head else mode


def framed_span(heights: FigureHeights, framing: Framing | str) -> tuple[float, float]:
    """Return the ``(bottom, top)`` heights in metres that ``framing`` keeps in frame at rest."""
    mode = effective_framing(heights, framing)
    h = heights.height_m
    hi = heights.top_y + MARGIN_FRACTION * h
    if mode is Framing.CONVERSATION:
        return heights.hips_y - BELOW_HIPS_FRACTION * h, hi
    return heights.bottom_y - MARGIN_FRACTION * h, hi


def span_camera(
    lo: float,
    hi: float,
    center_xz: tuple[float, float],
    framing: Framing | str,
    *,
    width_m: float,
    size_m: float,
    half_xz: tuple[float, float] | None = None,
    upright: bool = True,
    yaw_deg: float = 0.0,
    aspect: float = 4.0 / 3.0,
    yfov_deg: float = YFOV_DEG,
) -> OrbitCamera:
    """Return the camera whose vertical field of view spans heights ``lo``..``hi`` (metres).

    The camera looks at the span's middle above ``center_xz`` (scene x, z) from the pitch of
    ``framing``; in the conversational framing a narrow view (``aspect`` < 1) backs off to keep
    ``width_m`` in frame.  The camera's distance clamp follows the character's height ``size_m``
    (:func:`~woz_app.render.orbit.distance_range`).  In the full framing the whole box of
    heights ``lo``..``hi`` and ``± half_xz`` (half the bounds' extent along x and z, metres)
    is kept in the field of view, near corners included, seen from ``yaw_deg`` and the
    framing's pitch; for an ``upright`` figure (a humanoid, whose bounds' corners are mostly
    empty: arms out at shoulder height) the height is fitted for the body's column only (its
    depth, feet forward), the box's width as a whole.  A span under 1 mm is widened to 1 mm.
    """
    mode = Framing(framing)
    hi = max(hi, lo + 1e-3)
    half = 0.5 * (hi - lo)
    tan_v = math.tan(math.radians(yfov_deg) / 2.0)
    distance = half / tan_v
    if mode is Framing.CONVERSATION and aspect > 0.0:
        distance = max(distance, 0.5 * width_m / (tan_v * aspect))
    target = (float(center_xz[0]), 0.5 * (lo + hi), float(center_xz[1]))
    size = size_m if math.isfinite(size_m) and size_m > 0.0 else hi - lo
    if mode is Framing.FULL and half_xz is not None:
        size = max(size, 2.0 * half_xz[0], 2.0 * half_xz[1])
        probe = OrbitCamera(
            target=target, yaw_deg=yaw_deg, pitch_deg=PITCH_DEG[mode.value], distance_m=1.0
        )
        fit = _box_distance(probe, lo, hi, half_xz, tan_v, aspect, vertical=not upright)
        distance = max(distance, fit)
    return OrbitCamera(
        target=target,
        yaw_deg=yaw_deg,
        pitch_deg=PITCH_DEG[mode.value],
        distance_m=distance,
        yfov_deg=yfov_deg,
        distance_range_m=distance_range(size),
    )


def _box_distance(
    probe: OrbitCamera,
    lo: float,
    hi: float,
    half_xz: tuple[float, float],
    tan_v: float,
    aspect: float,
    *,
    vertical: bool = True,
) -> float:
    """Return the least distance at which a box around ``probe``'s target fits the view.

    Sideways the box keeps ``MARGIN_FRACTION`` of the field free, seen from ``probe``'s
    angles.  The box spans heights ``lo``..``hi`` and ``± half_xz`` about the target; a corner at
    camera-space ``(x, y, z)`` relative to the target (``z`` towards the camera) needs
    ``d ≥ z + |y| / tan_v`` (without ``vertical``: for ``x = 0`` only) and
    ``d ≥ z + |x| / tan_h``.
    """
    pose = probe.pose()
    right, up, back = pose[:3, 0], pose[:3, 1], pose[:3, 2]
    ty = probe.target[1]
    tan_h = tan_v * aspect if aspect > 0.0 else tan_v
    side = 1.0 - MARGIN_FRACTION
    need = 0.0
    for x in (-half_xz[0], half_xz[0]):
        for y in (lo - ty, hi - ty):
            for z in (-half_xz[1], half_xz[1]):
                p = np.array([x, y, z])
                cx, cy, cz = float(p @ right), float(p @ up), float(p @ back)
                need = max(need, cz + abs(cx) / (tan_h * side))
                if vertical:
                    need = max(need, cz + abs(cy) / tan_v)
                else:  # the body's column: its depth (feet forward), not the arms' span
                    q = np.array([0.0, y, z])
                    need = max(need, float(q @ back) + abs(float(q @ up)) / tan_v)
    return need


NEAR_FRACTION = 0.03
"""The near plane is this fraction of the camera's distance to its target."""
FAR_SIZES = 35.0
"""The far plane lies this many character heights beyond the camera's target."""
FLOOR_EXTENT_M = 16.0
"""Side of the floor slab (metres) under an adult, room for a walk of a few metres; the far
plane always reaches past its corners."""


def clip_planes(distance_m: float, size_m: float) -> tuple[float, float]:
    """Return ``(znear, zfar)`` in metres for a camera ``distance_m`` from its target.

    ``znear`` is :data:`NEAR_FRACTION` of the distance (so a close-up of a small character is not
    cut, and a large one keeps its depth precision); ``zfar`` reaches :data:`FAR_SIZES` heights
    of the character (``size_m``, at least 0.1 m) and the floor's corners past the target.
    Non-finite or non-positive inputs are treated as the stand-in's 1.72 m.
    """
    d = distance_m if math.isfinite(distance_m) and distance_m > 0.0 else STAND_IN.height_m
    size = size_m if math.isfinite(size_m) and size_m > 0.0 else STAND_IN.height_m
    near = max(NEAR_FRACTION * d, 1e-4)
    far = d + max(FAR_SIZES * max(size, 0.1), FLOOR_EXTENT_M)
    return near, far


def heights_of(character: Any) -> FigureHeights:
    """Measure a :class:`~woz_app.character.model.Character` in its rest pose.

    Mesh extent from the skinned, morphed rest vertices; hips and eyes from the humanoid bones
    (``hips``; ``leftEye``/``rightEye`` or, without them, a little above ``head``), else from
    typical proportions of the height.  A character without vertices is measured by its joints;
    one without either gives :data:`STAND_IN`.
    """
    from woz_app.character.deform import Deformer
    from woz_app.motion import Pose

    skel = character.skeleton
    globals_ = np.asarray(skel.pose_globals(Pose.empty()), dtype=np.float64)
    joints = globals_[:, :3, 3] if globals_.size else np.zeros((0, 3))
    points = joints
    if any(m.primitives for m in character.meshes):
        pos, _nrm = Deformer(character).deform_pose(Pose.empty())
        if len(pos):
            points = np.asarray(pos, dtype=np.float64)
    if len(points) == 0:
        return STAND_IN
    lo, hi = points.min(axis=0), points.max(axis=0)
    bottom, top = float(lo[1]), float(hi[1])
    height = max(top - bottom, 1e-3)

    def bone_y(name: str) -> float | None:
        node = skel.humanoid.get(name)
        return None if node is None else float(joints[int(node), 1])

    hips = bone_y("hips")
    eyes = [y for y in (bone_y("leftEye"), bone_y("rightEye")) if y is not None]
    head = bone_y("head")
    if eyes:
        eye = sum(eyes) / len(eyes)
    elif head is not None:
        eye = min(head + 0.35 * (top - head), top)
    else:
        eye = bottom + 0.93 * height
    center_x, center_z = 0.5 * (lo[0] + hi[0]), 0.5 * (lo[2] + hi[2])
    if hips is not None:
        hips_node = int(skel.humanoid["hips"])
        center_x, center_z = float(joints[hips_node, 0]), float(joints[hips_node, 2])
    hips_y = hips if hips is not None and bottom < hips < top else bottom + 0.53 * height
    return FigureHeights(
        bottom_y=bottom,
        top_y=top,
        hips_y=hips_y,
        eye_y=eye,
        center_x=float(center_x),
        center_z=float(center_z),
        width_m=0.3 * height,
        half_x=float(max(hi[0] - center_x, center_x - lo[0], 1e-3)),
        half_z=float(max(hi[2] - center_z, center_z - lo[2], 1e-3)),
        has_head=(head is not None or bool(eyes)) and eye > hips_y,
    )


def drawable_heights(drawable: object) -> FigureHeights:
    """Heights of a drawable: its ``character`` when it has one, else :data:`STAND_IN`."""
    character = getattr(drawable, "character", None)
    if character is None or not hasattr(character, "skeleton"):
        return STAND_IN
    return heights_of(character)


def character_box(heights: FigureHeights, world: npt.ArrayLike | None = None) -> FloatArray:
    """Return the 8 corners ``(8, 3)`` (metres) of the character's rest bounds in scene space.

    ``world``: the character's 4×4 world transform (the pose's root,
    :func:`~woz_app.render.scene.root_matrix`); ``None``: identity.
    """
    lo = np.array(
        [heights.center_x - heights.half_x, heights.bottom_y, heights.center_z - heights.half_z]
    )
    hi = np.array(
        [heights.center_x + heights.half_x, heights.top_y, heights.center_z + heights.half_z]
    )
    corners: FloatArray = np.where(_CORNER_BITS, hi, lo)
    if world is None:
        return corners
    m = np.asarray(world, dtype=np.float64)
    out: FloatArray = corners @ m[:3, :3].T + m[:3, 3]
    return out


_CORNER_BITS = np.array([[(i >> 2) & 1, (i >> 1) & 1, i & 1] for i in range(8)], dtype=bool)


def box_in_view(
    camera: OrbitCamera,
    corners: npt.ArrayLike,
    *,
    aspect: float,
    near_far: tuple[float, float] | None = None,
    pose: npt.ArrayLike | None = None,
) -> bool:
    """Whether any of a box (its corners, scene metres) may lie in the camera's view frustum.

    Conservative: ``False`` only when every corner lies outside one of the frustum's six
    planes (then nothing of the box can be seen); a box crossing a corner of the frustum may
    still count as in view.  ``near_far`` default: :func:`clip_planes` of the camera's
    distance and the box's height; ``pose``: the camera's 4×4 pose when already known.
    """
    pts = np.asarray(corners, dtype=np.float64).reshape(-1, 3)
    if len(pts) == 0 or not np.isfinite(pts).all():
        return False
    m = camera.pose() if pose is None else np.asarray(pose, dtype=np.float64)
    local = (pts - m[:3, 3]) @ m[:3, :3]  # camera space: looking down −Z
    x, y, depth = local[:, 0], local[:, 1], -local[:, 2]
    if near_far is None:
        size = float(pts[:, 1].max() - pts[:, 1].min())
        near_far = clip_planes(camera.distance_m, size)
    near, far = near_far
    tan_v = math.tan(math.radians(camera.yfov_deg) / 2.0)
    tan_h = tan_v * (aspect if aspect > 0.0 else 1.0)
    outside = np.stack(
        (
            depth < near,
            depth > far,
            x > tan_h * depth,
            x < -tan_h * depth,
            y > tan_v * depth,
            y < -tan_v * depth,
        )
    )
    return not bool(outside.all(axis=1).any())
