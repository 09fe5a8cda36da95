"""The head of the bundled character as a signed distance field: skull, face, ears, neck, hair.

Landmarks (metres, world space; eyes at y = 1.578, mouth at 1.509, chin at about 1.458,
crown of the hair at about 1.70) follow adult female proportions.  Eye pits are hollowed for
separate eyeballs and lids (:mod:`tools.character_builder.eyes`); the mouth slit is cut
after meshing (:mod:`tools.character_builder.face`).
"""

from __future__ import annotations

from typing import Final

import numpy as np
import numpy.typing as npt

from tools.character_builder import sdf as S
from tools.character_builder.body import Part, squashed
from tools.character_builder.mesher import graded_axis
from tools.character_builder.rig import REST
from woz_app.motion.pose import FloatArray

__all__ = [
    "EYE_RADIUS",
    "MOUTH_HALF_WIDTH",
    "MOUTH_Y",
    "hair_thickness",
    "head_part",
    "lid_skin_field",
    "lip_region",
]

EYE_RADIUS: Final = 0.0118
MOUTH_Y: Final = 1.509
MOUTH_HALF_WIDTH: Final = 0.0235


def _smoothstep(e0: float, e1: float, x: FloatArray) -> FloatArray:
    t = np.clip((x - e0) / (e1 - e0), 0.0, 1.0)
    return np.asarray(t * t * (3.0 - 2.0 * t))


def mirrored(shape_left: S.SDF) -> S.SDF:
    """Return a field symmetric in X from one modelled for x ≥ 0."""

    def f(p: FloatArray) -> FloatArray:
        q = p.copy()
        q[:, 0] = np.abs(q[:, 0])
        return shape_left(q)

    return f


def _rot_x(deg: float) -> FloatArray:
    a = np.radians(deg)
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rot_y(deg: float) -> FloatArray:
    a = np.radians(deg)
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


SKULL = S.ellipsoid((0.0, 1.59, -0.024), (0.0735, 0.09, 0.097))


def _ear() -> S.SDF:
    """Left ear (x > 0), in its own tilted frame."""
    frame = _rot_y(-18.0) @ _rot_x(-12.0)
    c = np.array([0.07, 1.562, -0.014])
    shell = S.ellipsoid((0.0, 0.0, 0.0), (0.0075, 0.029, 0.0175))
    bowl = S.ellipsoid((0.0055, -0.004, 0.002), (0.0042, 0.02, 0.0105))
    lobe = S.ellipsoid((0.001, -0.022, 0.004), (0.005, 0.009, 0.0085))
    ear = S.smooth_union(0.004, S.smooth_subtract(0.002, shell, bowl), lobe)
    return S.transformed(ear, c, frame)


def _face_left(pit: bool = True, ears: bool = True) -> S.SDF:
    """Return the skin field for x ≥ 0 (mirrored to the right).

    ``pit=False`` leaves the orbit closed over the eyeball: the smooth surface the lids are
    laid onto (:func:`lid_skin_field`).
    """
    e = REST["leftEye"]
    # broad masses first (skull, forehead, cheeks, jaw), joined with generous blends so the
    # outline stays smooth; small features (brow, orbit, nose, lips) are added after
    masses = [
        SKULL,
        S.ellipsoid((0.0, 1.614, 0.01), (0.064, 0.06, 0.064)),  # forehead
        S.ellipsoid((0.0, 1.552, 0.012), (0.058, 0.05, 0.06)),  # midface
        S.ellipsoid((0.028, 1.541, 0.04), (0.031, 0.03, 0.03)),  # cheek pad
        S.ellipsoid((0.034, 1.52, 0.03), (0.02, 0.026, 0.028)),  # buccal fill
        S.ellipsoid((0.0, 1.511, 0.012), (0.051, 0.042, 0.056)),  # lower face
        S.round_cone((0.045, 1.522, -0.01), (0.021, 1.478, 0.04), 0.013, 0.012),  # jaw
        S.ellipsoid((0.0, 1.478, 0.049), (0.02, 0.018, 0.022)),  # chin
    ]
    face = S.smooth_union(0.02, *masses)
    face = S.smooth_union(0.012, face, S.ellipsoid((0.042, 1.566, 0.038), (0.021, 0.012, 0.02)))
    face = S.smooth_union(0.012, face, S.ellipsoid((0.0, 1.601, 0.05), (0.05, 0.013, 0.021)))
    # fill the orbit around the eyeball so that the lids sit in the face, then hollow the
    # socket the eyeball and lids live in
    face = S.smooth_union(0.008, face, S.ellipsoid(e, (0.0142, 0.0149, 0.012)))
    if pit:
        face = S.smooth_subtract(0.01, face, S.sphere(e, EYE_RADIUS + 0.0027))
    # nose: a narrow bridge widening to a soft tip, alae either side and a short columella
    nose = S.smooth_union(
        0.006,
        S.round_cone((0.0, 1.594, 0.064), (0.0, 1.552, 0.0835), 0.0052, 0.0066),
        S.ellipsoid((0.0, 1.5445, 0.0848), (0.0078, 0.0072, 0.0068)),
        S.ellipsoid((0.0098, 1.5395, 0.0735), (0.0052, 0.0056, 0.0058)),
        S.ellipsoid((0.0, 1.5385, 0.0815), (0.0032, 0.0034, 0.0042)),
    )
    face = S.smooth_union(0.008, face, nose)
    nostril = S.ellipsoid((0.0054, 1.5345, 0.0782), (0.0021, 0.0017, 0.0029))
    face = S.smooth_subtract(0.0012, face, nostril)
    # modest lips with a philtrum dip above the upper lip
    upper = S.ellipsoid((0.0, MOUTH_Y + 0.004, 0.0655), (0.0195, 0.0048, 0.0072))
    lower = S.ellipsoid((0.0, MOUTH_Y - 0.005, 0.0638), (0.0175, 0.0052, 0.0072))
    face = S.smooth_union(0.006, face, upper)
    face = S.smooth_union(0.006, face, lower)
    philtrum = S.ellipsoid((0.0, MOUTH_Y + 0.0155, 0.0725), (0.0028, 0.0065, 0.0012))
    face = S.smooth_subtract(0.003, face, philtrum)
    chin_groove = S.ellipsoid((0.0, MOUTH_Y - 0.0145, 0.0705), (0.012, 0.0022, 0.0026))
    face = S.smooth_subtract(0.004, face, chin_groove)
    if ears:
        face = S.smooth_union(0.004, face, _ear())
    neck = squashed(
        S.round_cone((0.0, 1.33, -0.03), (0.0, 1.52, -0.022), 0.056, 0.05),
        np.array([0.0, 1.43, -0.026]),
        (1.0, 1.0, 1.08),
    )
    return S.smooth_union(0.012, face, neck)


def lid_skin_field() -> S.SDF:
    """Return the skin field with the orbits closed (the surface the eyelids follow)."""
    return mirrored(_face_left(pit=False))


_HAIR_BASE: Final = mirrored(_face_left(ears=False))


_HAIR_CENTRE: Final = np.array([0.0, 1.575, -0.012])
_PARTING_X: Final = 0.021


def hair_thickness(p: FloatArray) -> FloatArray:
    """Return the thickness (m) of the hair, a chin-length bob with a side parting.

    The face window is an ellipse-like region in azimuth/elevation about the head centre:
    the hairline (≈ 31° above it at the centre, sweeping down at the temples, a little higher
    on the parting side) and the temples behind which the bob falls to just above the jaw
    line, covering the ears.  The thickness ramps up over ~9° (≈ 14 mm) from the hairline so
    the hair grows out of the skin without a step; 17-27 mm elsewhere, fuller on the crown
    and at the ends, with a shallow groove along the parting.
    """
    q = p - _HAIR_CENTRE
    x, y = p[:, 0], p[:, 1]
    az = np.abs(np.arctan2(q[:, 0], q[:, 2]))
    el = np.arctan2(q[:, 1], np.hypot(q[:, 0], q[:, 2]))
    top = np.radians(31.0) - np.radians(13.0) * (az / np.radians(62.0)) ** 2
    top = top + np.radians(2.5) * np.tanh(x / 0.02)
    front = (el - top) / np.radians(9.0)
    temple = (az - np.radians(62.0)) / np.radians(10.0)
    mask = _smoothstep(0.0, 1.0, np.maximum(front, temple))
    ends = _smoothstep(1.497, 1.515, y + 0.25 * np.maximum(p[:, 2] + 0.02, 0.0))
    full = (
        0.017
        + 0.005 * _smoothstep(1.6, 1.69, y)
        + 0.005 * _smoothstep(1.6, 1.53, y)
        + 0.002 * _smoothstep(0.0, -0.03, x - _PARTING_X)  # the swept side is fuller
    )
    groove = (
        0.004
        * np.exp(-(((x - _PARTING_X) / 0.008) ** 2))
        * _smoothstep(1.63, 1.675, y)
        * _smoothstep(-0.07, -0.01, p[:, 2])
    )
    return np.asarray(np.maximum(mask * ends * full - groove, 0.0))


def hair_field(p: FloatArray) -> FloatArray:
    """Return the hair volume: the head (without ears) grown by the hair thickness."""
    return np.asarray(_HAIR_BASE(p) - hair_thickness(p))


def head_field() -> tuple[S.SDF, S.SDF]:
    """Return ``(whole head field, skin-only field)``."""
    face = mirrored(_face_left())

    def skin(p: FloatArray) -> FloatArray:
        # the neck ends (closed) inside the sweater
        return np.asarray(np.maximum(face(p), 1.36 - p[:, 1]))

    skin_skull = S.smooth_union(0.006, skin, SKULL)

    def whole(p: FloatArray) -> FloatArray:
        # the hair grows out of the same surface, so a hard union leaves no crease; the skull
        # blended under the skin fills the brow and the inner eye corners a little
        return np.asarray(np.minimum(skin_skull(p), np.maximum(hair_field(p), 1.36 - p[:, 1])))

    return whole, skin


def hair_region(p: FloatArray) -> FloatArray:
    """Return > 0 on the hair, < 0 on the skin (zero along the hairline)."""
    return np.asarray(hair_thickness(p) - 0.0012)


def lip_region(p: FloatArray) -> FloatArray:
    """Return > 0 inside the red of the lips (vermilion), < 0 outside (metres, roughly)."""
    x, y, z = np.abs(p[:, 0]), p[:, 1], p[:, 2]
    xn = x / MOUTH_HALF_WIDTH
    span = np.clip(1.0 - xn**2, 0.0, 1.0)
    top = MOUTH_Y + 0.0066 * span**0.35 + 0.001 * np.exp(-(((x - 0.0055) / 0.0035) ** 2))
    top = top - 0.0011 * np.exp(-((x / 0.0025) ** 2))
    bot = MOUTH_Y - 0.0086 * span**0.5
    inside = np.minimum.reduce([top - y, y - bot, 0.4 * (MOUTH_HALF_WIDTH - x)])
    return np.asarray(np.where(z > 0.055, inside, -0.01))


def head_part() -> Part:
    """Return the head (skin, lips, hair) and neck as one meshable part."""
    field, _ = head_field()
    xs = graded_axis(-0.1, 0.1, 0.0042, 0.0021, -0.052, 0.052)
    ys = graded_axis(1.335, 1.7, 0.0042, 0.0021, 1.47, 1.625)
    zs = graded_axis(-0.135, 0.118, 0.0042, 0.0021, 0.035, 0.118)

    def material(c: FloatArray) -> npt.NDArray[np.int64]:
        out = np.zeros(c.shape[0], dtype=np.int64)
        out[lip_region(c) > 0.0] = 1
        out[hair_region(c) > 0.0] = 2
        return out

    return Part("head", field, [("head", field)], (xs, ys, zs), material, ("skin", "lips", "hair"))
