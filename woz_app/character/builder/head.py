"""The head of the bundled character as a signed distance field: skull, face, ears, neck, hair.

Landmarks (metres, world space; eyes at y = 1.578, chin at 1.455, crown of the hair at 1.70)
follow adult female proportions.  Eye pits are hollowed for separate eyeballs and lids
(:mod:`woz_app.character.builder.eyes`); the mouth slit is cut after meshing
(:mod:`woz_app.character.builder.face`).
"""

from __future__ import annotations

from typing import Final

import numpy as np
import numpy.typing as npt

from woz_app.character.builder import sdf as S
from woz_app.character.builder.body import Part, squashed
from woz_app.character.builder.mesher import graded_axis
from woz_app.character.builder.rig import REST
from woz_app.motion.pose import FloatArray

__all__ = ["EYE_RADIUS", "MOUTH_HALF_WIDTH", "MOUTH_Y", "hair_thickness", "head_part", "lip_region"]

EYE_RADIUS: Final = 0.0118
MOUTH_Y: Final = 1.5055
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


def _face_left() -> S.SDF:
    """Return the skin field for x ≥ 0 (mirrored to the right)."""
    e = REST["leftEye"]
    shapes = [
        SKULL,
        S.ellipsoid((0.0, 1.616, 0.008), (0.063, 0.059, 0.066)),  # forehead
        S.ellipsoid((0.0, 1.556, 0.01), (0.055, 0.048, 0.062)),  # midface
        S.ellipsoid((0.0, 1.513, 0.007), (0.044, 0.039, 0.06)),  # lower face
        S.ellipsoid((0.0, 1.48, 0.05), (0.019, 0.016, 0.024)),  # chin
        S.round_cone((0.047, 1.515, -0.014), (0.014, 1.476, 0.046), 0.01, 0.011),  # jaw line
        S.ellipsoid((0.044, 1.563, 0.04), (0.02, 0.013, 0.021)),  # cheekbone
        S.ellipsoid((0.031, 1.543, 0.045), (0.018, 0.02, 0.02)),  # cheek
        S.ellipsoid((0.0, 1.601, 0.052), (0.05, 0.012, 0.02)),  # brow ridge
        S.ellipsoid((0.049, 1.577, 0.045), (0.011, 0.017, 0.014)),  # orbital rim
    ]
    face = S.smooth_union(0.013, *shapes)
    # fill the orbit around the eyeball so that the lids sit in the face, then hollow the
    # socket the eyeball and lids live in
    face = S.smooth_union(0.008, face, S.ellipsoid(e, (0.0142, 0.0149, 0.012)))
    pit = S.sphere(e, EYE_RADIUS + 0.0017)
    face = S.smooth_subtract(0.009, face, pit)
    nose = S.smooth_union(
        0.008,
        S.round_cone((0.0, 1.59, 0.067), (0.0, 1.556, 0.0885), 0.0056, 0.0064),
        S.sphere((0.0, 1.5525, 0.0875), 0.0081),
        S.ellipsoid((0.0088, 1.5455, 0.0772), (0.0044, 0.005, 0.0052)),
        S.round_cone((0.0, 1.543, 0.0855), (0.0, 1.536, 0.0795), 0.0033, 0.0038),
    )
    nose = S.transformed(nose, (0.0, -0.0035, -0.001), np.eye(3))
    face = S.smooth_union(0.009, face, nose)
    nostril = S.ellipsoid((0.0055, 1.534, 0.0802), (0.0019, 0.0011, 0.0028))
    face = S.smooth_subtract(0.0012, face, nostril)
    upper = S.ellipsoid((0.0, 1.5115, 0.0665), (0.0212, 0.006, 0.0088))
    lower = S.ellipsoid((0.0, 1.5, 0.0645), (0.019, 0.0063, 0.0086))
    face = S.smooth_union(0.007, face, upper)
    face = S.smooth_union(0.007, face, lower)
    chin_groove = S.ellipsoid((0.0, 1.4905, 0.0728), (0.013, 0.0025, 0.003))
    face = S.smooth_subtract(0.004, face, chin_groove)
    face = S.smooth_union(0.004, face, _ear())
    neck = squashed(
        S.round_cone((0.0, 1.33, -0.03), (0.0, 1.52, -0.022), 0.056, 0.05),
        np.array([0.0, 1.43, -0.026]),
        (1.0, 1.0, 1.08),
    )
    return S.smooth_union(0.012, face, neck)


def hair_thickness(p: FloatArray) -> FloatArray:
    """Return the hair thickness (m) over the skull at points ``p``.

    About 14-24 mm on the crown, tapering to 0 along the hairline and above the ears; 0 on
    the face.
    """
    x, y, z = np.abs(p[:, 0]), p[:, 1], p[:, 2]
    # the face window: hairline at the forehead (y ≈ 1.632) sweeping back to the temples
    front = np.maximum(
        (y - 1.627 + 0.02 * (x / 0.06) ** 2 - 0.004 * np.tanh(p[:, 0] / 0.02)) / 0.03,
        (0.03 - z) / 0.03,
    )
    ear = (
        np.sqrt(((x - 0.07) / 0.05) ** 2 + ((y - 1.555) / 0.034) ** 2 + ((z + 0.008) / 0.03) ** 2)
        - 1.0
    )
    side = (z - 0.012) / -0.02  # hair only behind the temples at ear height
    low = np.minimum((y - 1.5) / 0.03, np.maximum((y - 1.575) / 0.01, (-0.035 - z) / 0.015))
    temple = np.maximum(side, (y - 1.60) / 0.012)
    mask = np.minimum.reduce(
        [
            np.clip(front, 0.0, 1.0),
            np.clip(ear * 3.0, 0.0, 1.0),
            np.clip(temple, 0.0, 1.0),
            np.clip(low, 0.0, 1.0),
        ]
    )
    crown = 0.014 + 0.01 * _smoothstep(1.58, 1.67, y) - 0.005 * _smoothstep(1.57, 1.5, y)
    return np.asarray(mask * mask * (3.0 - 2.0 * mask) * crown)


def bob_thickness(p: FloatArray) -> FloatArray:
    """Return the thickness (m) of a chin-length bob over the skull behind the temples.

    It grows smoothly from nothing in front of the ears to about 2 cm at the back and sides
    (covering the ears) and ends just above the jaw line, so it leaves no crease on the skin.
    """
    y, z = p[:, 1], p[:, 2]
    grow = _smoothstep(0.035, -0.02, z)
    bottom = _smoothstep(1.5, 1.52, y + 0.25 * np.maximum(z + 0.02, 0.0))
    return np.asarray(0.019 * grow * bottom)


def hair_field(p: FloatArray) -> FloatArray:
    """Return the hair volume: the skull grown by the hair and bob thickness."""
    t = np.maximum(hair_thickness(p), bob_thickness(p))
    return np.asarray(SKULL(p) - t)


def head_field() -> tuple[S.SDF, S.SDF]:
    """Return ``(whole head field, skin-only field)``."""
    face = mirrored(_face_left())

    def skin(p: FloatArray) -> FloatArray:
        # the neck ends (closed) inside the sweater
        return np.asarray(np.maximum(face(p), 1.36 - p[:, 1]))

    return S.smooth_union(0.006, skin, hair_field), skin


def hair_region(p: FloatArray) -> FloatArray:
    """Return > 0 on the hair, < 0 on the skin (zero along the hairline)."""
    _, skin = head_field()
    del skin
    return np.asarray(np.maximum(hair_thickness(p), bob_thickness(p)) - 0.0012)


def lip_region(p: FloatArray) -> FloatArray:
    """Return > 0 inside the red of the lips (vermilion), < 0 outside (metres, roughly)."""
    x, y, z = np.abs(p[:, 0]), p[:, 1], p[:, 2]
    xn = x / MOUTH_HALF_WIDTH
    span = np.clip(1.0 - xn**2, 0.0, 1.0)
    top = MOUTH_Y + 0.0105 * span**0.55 + 0.0012 * np.exp(-(((x - 0.0055) / 0.0035) ** 2))
    top = top - 0.0013 * np.exp(-((x / 0.0025) ** 2))
    bot = MOUTH_Y - 0.0115 * span**0.7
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
