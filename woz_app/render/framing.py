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

from woz_app.render.orbit import OrbitCamera

__all__ = [
    "DESK_YAW_DEG",
    "STAND_IN",
    "FigureHeights",
    "Framing",
    "clip_planes",
    "drawable_heights",
    "framing_camera",
    "heights_of",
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
    """

    bottom_y: float
    top_y: float
    hips_y: float
    eye_y: float
    center_x: float = 0.0
    center_z: float = 0.0
    width_m: float = 0.5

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
    mode = Framing(framing)
    h = heights.height_m
    if mode is Framing.CONVERSATION:
        lo = heights.hips_y - 0.06 * h
        hi = heights.top_y + 0.04 * h
    else:
        lo = heights.bottom_y - 0.04 * h
        hi = heights.top_y + 0.04 * h
    half = 0.5 * (hi - lo)
    tan_v = math.tan(math.radians(yfov_deg) / 2.0)
    distance = half / tan_v
    if mode is Framing.CONVERSATION and aspect > 0.0:
        distance = max(distance, 0.5 * heights.width_m / (tan_v * aspect))
    target = (heights.center_x, 0.5 * (lo + hi), heights.center_z)
    return OrbitCamera(
        target=target,
        yaw_deg=yaw_deg,
        pitch_deg=PITCH_DEG[mode.value],
        distance_m=distance,
        yfov_deg=yfov_deg,
    )


NEAR_FRACTION = 0.03
"""The near plane is this fraction of the camera's distance to its target."""
FAR_SIZES = 35.0
"""The far plane lies this many character heights beyond the camera's target."""
FLOOR_EXTENT_M = 8.0
"""Side of the floor slab (metres); the far plane always reaches past its corners."""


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
    return FigureHeights(
        bottom_y=bottom,
        top_y=top,
        hips_y=hips if hips is not None and bottom < hips < top else bottom + 0.53 * height,
        eye_y=eye,
        center_x=float(center_x),
        center_z=float(center_z),
        width_m=0.3 * height,
    )


def drawable_heights(drawable: object) -> FigureHeights:
    """Heights of a drawable: its ``character`` when it has one, else :data:`STAND_IN`."""
    character = getattr(drawable, "character", None)
    if character is None or not hasattr(character, "skeleton"):
        return STAND_IN
    return heights_of(character)
