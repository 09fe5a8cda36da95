"""The inside of the mouth: inner lips and the mouth cavity, grown from the lips' slit.

The head's skin is closed except for the mouth slit (:func:`face.cut_mouth`).  The cavity
continues the skin through that slit: ring after ring, starting at the slit's border loop, the
surface rolls in behind the lips (the inner lips), widens into the vestibule in front of the
teeth and the mouth cavity round them, and closes at the back of the throat.  The skin and the
cavity are then one closed surface whose outside includes the air in the mouth, so the
cavity's triangles face into the mouth and an open mouth never shows the back of the head.

Units are metres in the character's rest space (facing +Z, mouth line at ``MOUTH_Y``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import numpy as np
import numpy.typing as npt

from tools.character_builder.head import MOUTH_Y
from woz_app.motion.pose import FloatArray

__all__ = ["CAVITY_RINGS", "LIP_RINGS", "MouthBag", "mouth_bag"]

IntArray = npt.NDArray[np.int64]

LIP_RINGS: Final = 2
"""Rings after the slit that are the inner lips (lip material); the rest are the cavity."""

# Inner-lip rings, offsets from the slit border: (back on the upper lip, back on the lower lip,
# away from the mouth line) in metres; the vertical offset fades to nothing at the mouth
# corners so they stay closed.  The lower lip rolls back further, onto the lower teeth.
_LIP: Final = ((0.0018, 0.0032, 0.0012), (0.0058, 0.0094, 0.0036))

# Cavity rings (ellipses about the mouth axis): blend from the inner lip (0) to the ellipse
# (1), half width, height above and depth below the mouth line, depth (Z) of the upper and
# lower halves, and how much further back the sides lie than the middle (following the
# dental arches, so the inner lips stay close to the teeth).
_RINGS: Final = (
    # blend, half w, up,     down,   z up,   z down, side back
    (0.65, 0.0205, 0.0075, 0.0085, 0.0660, 0.0612, 0.0040),
    (1.0, 0.0230, 0.0125, 0.0150, 0.0648, 0.0610, 0.0120),
    (1.0, 0.0258, 0.0165, 0.0195, 0.0600, 0.0570, 0.0120),
    (1.0, 0.0272, 0.0175, 0.0210, 0.0500, 0.0490, 0.0080),
    (1.0, 0.0272, 0.0170, 0.0205, 0.0360, 0.0360, 0.0060),
    (1.0, 0.0250, 0.0145, 0.0180, 0.0220, 0.0220, 0.0040),
    (1.0, 0.0190, 0.0105, 0.0130, 0.0110, 0.0110, 0.0020),
    (1.0, 0.0100, 0.0055, 0.0070, 0.0050, 0.0050, 0.0010),
)
_THROAT: Final = (0.0, MOUTH_Y - 0.002, 0.003)
"""The pole that closes the cavity at the back."""

CAVITY_RINGS: Final = len(_LIP) + len(_RINGS)
"""Rings of new vertices after the slit border (the pole not counted)."""

_SHADE: Final = (0.78, 0.62, 0.5, 0.36, 0.22, 0.14, 0.1, 0.08, 0.07, 0.06, 0.06, 0.06)
"""Brightness of each ring (slit border first, then every ring, then the pole): the cavity
darkens with depth, as if lit only through the lips."""


@dataclass
class MouthBag:
    """The cavity's new vertices and triangles, attached to the slit border.

    ``faces`` index the border loop as ``0 .. n-1`` (the loop's order) and the new vertices as
    ``n ..``; ``lips`` marks the triangles of the inner lips (the others are the cavity).
    ``ring`` is each new vertex's ring (1 .. :data:`CAVITY_RINGS`, the pole
    ``CAVITY_RINGS + 1``); ``shade`` its brightness (0..1); ``jaw`` its share of the jaw and
    ``up`` its share of the upper lip (see :func:`tools.character_builder.face.field_deltas`).
    """

    positions: FloatArray
    faces: IntArray
    lips: npt.NDArray[np.bool_]
    ring: IntArray
    shade: FloatArray
    jaw: FloatArray
    up: FloatArray


def _angles(loop: FloatArray, side: FloatArray) -> FloatArray:
    """Return each border vertex's angle about the mouth axis (``side`` +1 on the upper lip)."""
    half = float(np.abs(loop[:, 0]).max()) * 1.0001
    c = loop[:, 0] / half
    return np.asarray(np.arctan2(side * np.sqrt(np.clip(1.0 - c * c, 0.0, 1.0)), c))


def _ss(e0: float, e1: float, x: FloatArray) -> FloatArray:
    t = np.clip((x - e0) / (e1 - e0), 0.0, 1.0)
    return np.asarray(t * t * (3.0 - 2.0 * t))


def mouth_bag(loop: FloatArray, loop_jaw: FloatArray, loop_up: FloatArray) -> MouthBag:
    """Return the cavity grown from the slit border ``loop`` (n, 3), in the skin's winding.

    ``loop`` is ordered as the skin's triangles run along their border (each border edge
    ``a → b`` is an edge of a skin triangle), so the new triangles use it as ``b → a``.
    ``loop_jaw`` and ``loop_up`` (n,) are each border vertex's jaw and upper-lip shares; the
    inner lips keep them and the cavity blends them into a smooth top-to-bottom share (jaw 1
    on the floor, 0 on the palate).
    """
    n = loop.shape[0]
    side = np.where(loop_up >= 0.5, 1.0, -1.0)
    theta = _angles(loop, side)
    c, s = np.cos(theta), np.sin(theta)
    half = float(np.abs(loop[:, 0]).max())
    span = np.sqrt(np.clip(1.0 - (loop[:, 0] / half) ** 2, 0.0, 1.0))
    rings: list[FloatArray] = []
    inner = loop.copy()
    for back_up, back_down, away in _LIP:
        back = np.where(side > 0.0, back_up, back_down)
        q = loop.copy()
        q[:, 0] *= 1.0 - 0.6 * back / half
        q[:, 1] += side * away * span**0.6
        q[:, 2] -= back
        rings.append(q)
        inner = q
    for blend, hw, rise, fall, z_up, z_down, side_back in _RINGS:
        h = np.where(s >= 0.0, rise, fall)
        z = np.where(s >= 0.0, z_up, z_down) - side_back * c * c
        ell = np.stack([hw * c, MOUTH_Y + h * s, z], axis=1)
        rings.append(inner + (ell - inner) * blend)
    ring_pos = np.concatenate(rings)
    positions = np.concatenate([ring_pos, np.asarray([_THROAT])])
    n_rings = len(rings)
    pole = n * (n_rings + 1)
    faces: list[tuple[int, int, int]] = []
    lips: list[bool] = []
    for k in range(n_rings):
        for i in range(n):
            j = (i + 1) % n
            a0, b0 = k * n + i, k * n + j
            a1, b1 = a0 + n, b0 + n
            # the skin runs a0 → b0 along this edge, so the cavity runs b0 → a0
            faces += [(b0, a0, a1), (b0, a1, b1)]
            lips += [k < LIP_RINGS] * 2
    for i in range(n):
        j = (i + 1) % n
        faces.append((n_rings * n + j, n_rings * n + i, pole))
        lips.append(False)
    ring = np.concatenate([np.full(n, k + 1) for k in range(n_rings)] + [[n_rings + 1]])
    shade = np.asarray(_SHADE, dtype=np.float64)[ring]
    # jaw share: the inner lips follow their border vertex; deeper, a smooth share by height
    smooth = _ss(-0.45, 0.45, -np.tile(s, n_rings))
    keep = np.repeat([1.0] * len(_LIP) + [max(0.0, 1.0 - 0.5 * k) for k in range(len(_RINGS))], n)
    jaw = np.concatenate([np.tile(loop_jaw, n_rings) * keep + smooth * (1.0 - keep), [0.5]])
    up = np.concatenate([np.tile(loop_up, n_rings) * keep + (1.0 - smooth) * (1.0 - keep), [0.5]])
    return MouthBag(
        positions,
        np.asarray(faces, dtype=np.int64),
        np.asarray(lips, dtype=bool),
        ring.astype(np.int64),
        shade,
        jaw,
        up,
    )
