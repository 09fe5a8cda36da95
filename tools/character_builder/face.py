"""The face rig: mouth slit, brows, the jaw and the morph target fields.

Morph targets are displacement *fields* of the rest position (metres), so every face piece
(skin, lips, brows, teeth, lids) that lies in a region moves consistently.  The jaw opens by
rotating the points below the lip line about the jaw hinge, weighted by :func:`jaw_mask`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import numpy as np
import numpy.typing as npt

from tools.character_builder import sdf as S
from tools.character_builder.eyes import vertex_normals
from tools.character_builder.head import MOUTH_HALF_WIDTH, MOUTH_Y
from tools.character_builder.mesher import TriMesh, gradient
from tools.character_builder.rig import REST
from woz_app.motion.pose import FloatArray

__all__ = [
    "JAW_DEG",
    "JAW_HINGE",
    "MORPHS",
    "TONGUE_MORPHS",
    "Slit",
    "brow_mesh",
    "cut_mouth",
    "field_deltas",
    "jaw_deltas",
    "jaw_mask",
    "lip_corners",
    "upper_lip",
]

MORPHS: Final[tuple[str, ...]] = (
    "blink",
    "blinkLeft",
    "blinkRight",
    "aa",
    "ih",
    "ou",
    "ee",
    "oh",
    "happy",
    "sad",
    "angry",
    "surprised",
    "relaxed",
    "lipsClosed",
    "lipBite",
    "browsUp",
    "browsConcern",
    "tongueOut",
    "tongueUp",
)
"""Morph target names, in target order (VRM presets first, then custom)."""

TONGUE_MORPHS: Final[tuple[str, ...]] = ("tongueOut", "tongueUp")
"""Morphs that move only the tongue (:mod:`tools.character_builder.tongue`)."""

JAW_DEG: Final[dict[str, float]] = {
    "aa": 13.0,
    "ih": 4.0,
    "ee": 3.0,
    "oh": 9.0,
    "ou": 4.0,
    "happy": 1.5,
    "surprised": 8.0,
    "lipBite": 1.0,
}
"""How far each morph opens the jaw (degrees about the jaw hinge; others keep it shut)."""

JAW_HINGE: Final = np.array([0.0, 1.548, -0.008])

_W = MOUTH_HALF_WIDTH


def _ss(e0: float | FloatArray, e1: float | FloatArray, x: FloatArray) -> FloatArray:
    t = np.clip((x - e0) / (e1 - e0), 0.0, 1.0)
    return np.asarray(t * t * (3.0 - 2.0 * t))


def _gauss(p: FloatArray, c: tuple[float, float, float], s: float) -> FloatArray:
    """Mirror-symmetric gaussian bump (|x| used) centred at ``c``."""
    q = p.copy()
    q[:, 0] = np.abs(q[:, 0])
    d2 = np.sum((q - np.asarray(c)) ** 2, axis=1)
    return np.asarray(np.exp(-d2 / (2.0 * s * s)))


def upper_lip(p: FloatArray) -> FloatArray:
    """1 above the lip line, 0 below (sharp inside the mouth, soft beyond the corners)."""
    x = np.abs(p[:, 0])
    b = 0.0005 + 0.012 * _ss(0.85 * _W, _W + 0.02, x)
    return _ss(MOUTH_Y - b, MOUTH_Y + b, p[:, 1])


def lip_corners(p: FloatArray) -> FloatArray:
    """How much of the jaw's opening the lower lip gives up near the mouth corners (0..1).

    The corners stay together while the middle of the mouth opens, so an open mouth is an
    oval, not a box: along the lip line the lower lip's opening is ``sqrt(1 - (x / x_c)²)`` of
    the middle's (``x_c`` just past the slit's end); the share falls off below the lip line
    into the chin and behind the lips.
    """
    x, y, z = np.abs(p[:, 0]), p[:, 1], p[:, 2]
    along = 1.0 - np.sqrt(np.clip(1.0 - (x / (0.93 * _W)) ** 2, 0.0, 1.0))
    near = np.exp(-(((y - MOUTH_Y) / 0.0085) ** 2)) * _ss(0.045, 0.062, z)
    return np.asarray(along * near)


def jaw_mask(p: FloatArray) -> FloatArray:
    """How much each point follows the jaw (0..1)."""
    y, z = p[:, 1], p[:, 2]
    below = 1.0 - upper_lip(p)
    back = _ss(-0.04, 0.005, z)
    neck = _ss(1.405, 1.468, y + 0.4 * np.maximum(z, 0.0))
    return np.asarray(below * back * neck * (1.0 - lip_corners(p)))


def _rot_x(points: FloatArray, centre: FloatArray, ang: FloatArray) -> FloatArray:
    """Rotate points about the X axis through ``centre`` by per-point angles (rad)."""
    q = points - centre
    c, s = np.cos(ang), np.sin(ang)
    out = q.copy()
    out[:, 1] = q[:, 1] * c - q[:, 2] * s
    out[:, 2] = q[:, 1] * s + q[:, 2] * c
    return np.asarray(out + centre)


def _jaw(p: FloatArray, deg: float, mask: FloatArray) -> FloatArray:
    return _rot_x(p, JAW_HINGE, np.radians(deg) * mask) - p


def jaw_deltas(name: str, p: FloatArray, share: FloatArray) -> FloatArray:
    """Return morph ``name``'s jaw rotation alone (n, 3) at rest points ``p``.

    For pieces inside the mouth that move only with the jaw (teeth, tongue): ``share`` is
    each point's share of the jaw (1 on the lower teeth, 0 on the upper).
    """
    return _jaw(p, JAW_DEG.get(name, 0.0), share)


def _corners(p: FloatArray, dx: float, dy: float, dz: float, s: float = 0.009) -> FloatArray:
    g = _gauss(p, (_W, MOUTH_Y, 0.066), s)
    d = np.zeros_like(p)
    d[:, 0] = np.sign(p[:, 0]) * dx * g
    d[:, 1] = dy * g
    d[:, 2] = dz * g
    return d


def _lips_forward(p: FloatArray, dz: float, squeeze: float) -> FloatArray:
    g = _gauss(p, (0.0, MOUTH_Y, 0.072), 0.011)
    d = np.zeros_like(p)
    d[:, 2] = dz * g
    d[:, 0] = -squeeze * p[:, 0] / _W * g
    return d


def _lift(p: FloatArray, up: FloatArray, dy: float) -> FloatArray:
    """Raise the middle of the upper lip by ``dy`` (m): an open mouth's top edge arches."""
    d = np.zeros_like(p)
    d[:, 1] = dy * up * _gauss(p, (0.0, MOUTH_Y + 0.003, 0.076), 0.011)
    return d


def _purse(p: FloatArray, up: FloatArray, dy: float) -> FloatArray:
    """Draw the lips together towards the corners (m): a rounded mouth's opening is round."""
    x, y, z = np.abs(p[:, 0]), p[:, 1], p[:, 2]
    w = _ss(0.2 * _W, 0.8 * _W, x) * (1.0 - _ss(0.85 * _W, 1.2 * _W, x))
    w = w * np.exp(-(((y - MOUTH_Y) / 0.007) ** 2))
    w = w * _ss(0.05, 0.064, z)
    d = np.zeros_like(p)
    d[:, 1] = dy * w * ((1.0 - up) - 0.4 * up)
    return d


def _brows(p: FloatArray, inner: float, outer: float, squeeze: float = 0.0) -> FloatArray:
    gi = _gauss(p, (0.014, 1.603, 0.07), 0.0095)
    go = _gauss(p, (0.042, 1.606, 0.06), 0.012)
    d = np.zeros_like(p)
    d[:, 1] = inner * gi + outer * go
    d[:, 0] = -np.sign(p[:, 0]) * squeeze * gi
    return d


def _cheeks(p: FloatArray, up: float) -> FloatArray:
    g = _gauss(p, (0.034, 1.545, 0.055), 0.012)
    d = np.zeros_like(p)
    d[:, 1] = up * g
    d[:, 2] = 0.35 * up * g
    return d


def field_deltas(
    name: str, p: FloatArray, jaw: FloatArray, up: FloatArray | None = None
) -> FloatArray:
    """Return the displacement (n, 3) of morph ``name`` at rest points ``p`` (no lid motion).

    ``jaw`` is each point's jaw share (:func:`jaw_mask`); ``up`` its upper-lip share
    (default :func:`upper_lip` of ``p``).
    """
    up = upper_lip(p) if up is None else up
    lo = 1.0 - up
    zero = np.zeros_like(p)
    if name in ("blink", "blinkLeft", "blinkRight") or name in TONGUE_MORPHS:
        return zero
    jd = JAW_DEG.get(name, 0.0)
    if name == "aa":
        return _jaw(p, jd, jaw) + _corners(p, -0.0015, 0.0, 0.0) + _lift(p, up, 0.0022)
    if name == "ih":
        return _jaw(p, jd, jaw) + _corners(p, 0.0025, 0.0008, -0.001)
    if name == "ee":
        return _jaw(p, jd, jaw) + _corners(p, 0.0045, 0.001, -0.002)
    if name == "oh":
        return (
            _jaw(p, jd, jaw)
            + _corners(p, -0.0045, 0.0, 0.001)
            + _lips_forward(p, 0.0028, 0.0)
            + _lift(p, up, 0.0016)
            + _purse(p, up, 0.0015)
        )
    if name == "ou":
        return (
            _jaw(p, jd, jaw)
            + _corners(p, -0.0085, 0.0, 0.0015)
            + _lips_forward(p, 0.005, 0.0015)
            + _lift(p, up, 0.0012)
            + _purse(p, up, 0.003)
        )
    if name == "happy":
        return _corners(p, 0.0035, 0.0042, -0.0022) + _cheeks(p, 0.0022) + _jaw(p, jd, jaw)
    if name == "relaxed":
        return _corners(p, 0.0012, 0.0016, -0.0008) + _cheeks(p, 0.0008)
    if name == "sad":
        return _corners(p, -0.0008, -0.003, 0.0) + _brows(p, 0.0035, -0.0012)
    if name == "angry":
        return _brows(p, -0.0035, 0.0004, 0.0018) + _corners(p, -0.001, -0.001, 0.0)
    if name == "surprised":
        return _brows(p, 0.0055, 0.005) + _jaw(p, jd, jaw)
    if name == "lipsClosed":
        g = _gauss(p, (0.0, MOUTH_Y, 0.075), 0.007)
        d = zero.copy()
        d[:, 1] = (-0.0016 * up + 0.0019 * lo) * g
        d[:, 2] = -0.0012 * g
        return d
    if name == "lipBite":
        # the lower lip rolls up and back under the upper incisors; the upper lip lifts a
        # little to show them resting on it
        g = _gauss(p, (0.0, MOUTH_Y - 0.006, 0.074), 0.008)
        gu = _gauss(p, (0.0, MOUTH_Y + 0.004, 0.074), 0.0095)
        d = zero.copy()
        d[:, 1] = 0.0030 * lo * g + 0.0024 * up * gu
        d[:, 2] = -0.0052 * lo * g
        return d + _jaw(p, jd, jaw)
    if name == "browsUp":
        return _brows(p, 0.0055, 0.0055)
    if name == "browsConcern":
        return _brows(p, 0.0045, -0.0005, 0.0015)
    raise KeyError(name)


LID_CLOSE: Final[dict[str, float]] = {
    "blink": 1.0,
    "blinkLeft": 1.0,
    "blinkRight": 1.0,
    "happy": 0.18,
    "relaxed": 0.32,
    "sad": 0.14,
    "angry": 0.16,
    "surprised": -0.22,
    "browsUp": -0.08,
}
"""Fraction of the closing rotation each morph applies to the upper lids (- opens wider)."""

LOWER_LID: Final[dict[str, float]] = {"happy": 1.6, "relaxed": 0.5, "angry": 0.6}
"""Multiples of the lower lid's lift each morph applies."""


@dataclass(frozen=True)
class Slit:
    """What :func:`cut_mouth` did.

    The mask of the faces it kept, the slit's edge vertices and their side (+1 on the upper
    lip, -1 on the lower).
    """

    kept: npt.NDArray[np.bool_]
    edge: npt.NDArray[np.int64]
    side: FloatArray

    def mask_points(self, p: FloatArray) -> FloatArray:
        """Return ``p`` with the edge vertices moved 1.5 mm off the lip line to their side.

        The lips meet (even overlap a little) at rest, so a vertex's side of the mouth is not
        its height: evaluate :func:`jaw_mask` and :func:`upper_lip` at these points instead.
        """
        q = p.copy()
        y = q[self.edge, 1]
        q[self.edge, 1] = np.where(
            self.side > 0.0, np.maximum(y, MOUTH_Y + 0.0015), np.minimum(y, MOUTH_Y - 0.0015)
        )
        return q


def cut_mouth(mesh: TriMesh) -> Slit:
    """Remove the triangles that straddle the lip line, opening the mouth slit (in place).

    The slit's edge vertices are brought to the lip line, where the lips meet with 0.4 mm of
    overlap (the upper edge just below the lower one), so the closed mouth shows no gap.
    """
    p = mesh.positions
    f = mesh.faces
    y = p[f][:, :, 1]
    x = np.abs(p[f][:, :, 0]).max(axis=1)
    z = p[f][:, :, 2].min(axis=1)
    straddle = (y.max(axis=1) > MOUTH_Y) & (y.min(axis=1) < MOUTH_Y)
    cut = straddle & (x < 0.93 * _W) & (z > 0.055)
    mesh.faces = f[~cut]
    edge = np.unique(f[cut])
    side = np.where(p[edge, 1] > MOUTH_Y, 1.0, -1.0)
    xe = np.abs(p[edge, 0])
    pull = np.clip((0.98 * _W - xe) / (0.1 * _W), 0.0, 1.0)
    target = MOUTH_Y - side * 0.0002
    p[edge, 1] += (target - p[edge, 1]) * pull
    return Slit(~cut, edge.astype(np.int64), side)


def brow_mesh(skin: S.SDF, side: float) -> TriMesh:
    """Return a tapered brow ribbon on the skin above one eye (``side`` +1 left)."""
    e = REST["leftEye"]
    u = np.linspace(0.0, 1.0, 18)
    v = np.linspace(-1.0, 1.0, 5)
    x = 0.011 + u * 0.044
    y = e[1] + 0.02 + 0.0055 * np.sin(np.pi * (u * 0.8 + 0.1)) - 0.003 * u
    width = 0.003 * (1.0 - 0.65 * u) + 0.0006
    pts = []
    for i in range(u.size):
        for vv in v:
            pts.append((x[i], y[i] + vv * width[i] - 0.001 * vv * vv, 0.09))
    p = np.asarray(pts)
    # drop onto the skin along -Z, then lift off it a little
    for _ in range(12):
        d = skin(p)
        g = gradient(skin, p, 1e-4)
        p -= (d / np.maximum(np.einsum("ij,ij->i", g, g), 1e-12))[:, None] * g
    g = gradient(skin, p, 1e-4)
    n = g / np.linalg.norm(g, axis=1)[:, None]
    bulge = (1.0 - (np.tile(v, u.size)) ** 2) * 0.0009 + 0.00025
    p = p + n * bulge[:, None]
    nv = v.size
    faces = []
    for i in range(u.size - 1):
        for j in range(nv - 1):
            a = i * nv + j
            faces.append((a, a + nv, a + 1))
            faces.append((a + 1, a + nv, a + nv + 1))
    f = np.asarray(faces, dtype=np.int64)
    fn = np.cross(p[f[:, 1]] - p[f[:, 0]], p[f[:, 2]] - p[f[:, 0]])
    bad = np.einsum("ij,ij->i", fn, n[f[:, 0]]) < 0
    f[bad] = f[bad][:, ::-1]
    if side < 0:
        p = p * np.array([-1.0, 1.0, 1.0])
        f = f[:, ::-1].copy()
    return TriMesh(p, vertex_normals(p, f), f)
