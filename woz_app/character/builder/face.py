"""The face rig: mouth slit, teeth, mouth cavity, brows and the morph target fields.

Morph targets are displacement *fields* of the rest position (metres), so every face piece
(skin, lips, brows, teeth, lids) that lies in a region moves consistently.  The jaw opens by
rotating the points below the lip line about the jaw hinge, weighted by :func:`jaw_mask`.
"""

from __future__ import annotations

from typing import Final

import numpy as np
import numpy.typing as npt

from woz_app.character.builder import sdf as S
from woz_app.character.builder.eyes import vertex_normals
from woz_app.character.builder.head import MOUTH_HALF_WIDTH, MOUTH_Y
from woz_app.character.builder.mesher import TriMesh, gradient
from woz_app.character.builder.rig import REST
from woz_app.motion.pose import FloatArray

__all__ = [
    "JAW_HINGE",
    "MORPHS",
    "brow_mesh",
    "cavity_mesh",
    "cut_mouth",
    "field_deltas",
    "jaw_mask",
    "teeth_mesh",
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
)
"""Morph target names, in target order (VRM presets first, then custom)."""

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


def jaw_mask(p: FloatArray) -> FloatArray:
    """How much each point follows the jaw (0..1)."""
    y, z = p[:, 1], p[:, 2]
    below = 1.0 - upper_lip(p)
    back = _ss(-0.04, 0.005, z)
    neck = _ss(1.405, 1.468, y + 0.4 * np.maximum(z, 0.0))
    return np.asarray(below * back * neck)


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


def field_deltas(name: str, p: FloatArray, jaw: FloatArray) -> FloatArray:
    """Return the displacement (n, 3) of morph ``name`` at rest points ``p`` (no lid motion).

    ``jaw`` is each point's jaw share (:func:`jaw_mask`, or 1 for the lower teeth).
    """
    up = upper_lip(p)
    lo = 1.0 - up
    zero = np.zeros_like(p)
    if name in ("blink", "blinkLeft", "blinkRight"):
        return zero
    if name == "aa":
        lift = zero.copy()
        lift[:, 1] = 0.0012 * up * _gauss(p, (0.0, MOUTH_Y + 0.003, 0.076), 0.009)
        return _jaw(p, 13.0, jaw) + _corners(p, -0.0015, 0.0, 0.0) + lift
    if name == "ih":
        return _jaw(p, 4.0, jaw) + _corners(p, 0.0025, 0.0008, -0.001)
    if name == "ee":
        return _jaw(p, 3.0, jaw) + _corners(p, 0.0045, 0.001, -0.002)
    if name == "oh":
        return _jaw(p, 9.0, jaw) + _corners(p, -0.0035, 0.0, 0.001) + _lips_forward(p, 0.0025, 0.0)
    if name == "ou":
        return (
            _jaw(p, 4.0, jaw) + _corners(p, -0.0065, 0.0, 0.0015) + _lips_forward(p, 0.0045, 0.001)
        )
    if name == "happy":
        return _corners(p, 0.0035, 0.0042, -0.0022) + _cheeks(p, 0.0022) + _jaw(p, 1.5, jaw)
    if name == "relaxed":
        return _corners(p, 0.0012, 0.0016, -0.0008) + _cheeks(p, 0.0008)
    if name == "sad":
        return _corners(p, -0.0008, -0.003, 0.0) + _brows(p, 0.0035, -0.0012)
    if name == "angry":
        return _brows(p, -0.0035, 0.0004, 0.0018) + _corners(p, -0.001, -0.001, 0.0)
    if name == "surprised":
        return _brows(p, 0.0055, 0.005) + _jaw(p, 8.0, jaw)
    if name == "lipsClosed":
        g = _gauss(p, (0.0, MOUTH_Y, 0.075), 0.007)
        d = zero.copy()
        d[:, 1] = (-0.0016 * up + 0.0019 * lo) * g
        d[:, 2] = -0.0012 * g
        return d
    if name == "lipBite":
        g = _gauss(p, (0.0, MOUTH_Y - 0.006, 0.074), 0.008)
        d = zero.copy()
        d[:, 1] = (0.0035 * lo + 0.0012 * up) * g
        d[:, 2] = -0.0065 * lo * g
        return d + _jaw(p, 1.0, jaw)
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


def kept_faces(n_before: int, mesh: TriMesh) -> npt.NDArray[np.bool_]:
    """Return the mask of the faces the last :func:`cut_mouth` on ``mesh`` kept."""
    mask = getattr(mesh, "kept", None)
    if mask is None or mask.shape[0] != n_before:
        return np.ones(n_before, dtype=bool)
    return np.asarray(mask, dtype=bool)


def cut_mouth(mesh: TriMesh) -> None:
    """Remove the triangles that straddle the lip line, opening the mouth slit (in place).

    The mask of kept faces is left in ``mesh.kept`` (see :func:`kept_faces`).
    """
    p = mesh.positions
    f = mesh.faces
    y = p[f][:, :, 1]
    x = np.abs(p[f][:, :, 0]).max(axis=1)
    z = p[f][:, :, 2].min(axis=1)
    straddle = (y.max(axis=1) > MOUTH_Y) & (y.min(axis=1) < MOUTH_Y)
    cut = straddle & (x < 0.93 * _W) & (z > 0.055)
    mesh.faces = f[~cut]
    mesh.kept = ~cut  # type: ignore[attr-defined]
    # close the lips at rest: bring the slit's edge vertices to the lip line
    edge = np.unique(f[cut])
    xe = np.abs(p[edge, 0])
    pull = np.clip((0.98 * _W - xe) / (0.1 * _W), 0.0, 1.0)
    target = MOUTH_Y + np.sign(p[edge, 1] - MOUTH_Y) * 0.00025
    p[edge, 1] += (target - p[edge, 1]) * pull


def teeth_mesh(lower: bool) -> TriMesh:
    """Return an arc of teeth behind the lips (upper follows the head, lower the jaw)."""
    ang = np.linspace(-0.95, 0.95, 21)
    rows = np.linspace(0.0, 1.0, 4)
    rad = 0.0235
    cz = 0.037
    top, bot = (
        (MOUTH_Y - 0.0035, MOUTH_Y - 0.0125) if lower else (MOUTH_Y + 0.0115, MOUTH_Y + 0.003)
    )
    pts = []
    for layer, dr in enumerate((0.0, -0.004)):
        for r in rows:
            y = top + (bot - top) * r
            for a in ang:
                pts.append((np.sin(a) * (rad + dr) * 1.05, y, cz + np.cos(a) * (rad + dr)))
        del layer
    pos = np.asarray(pts)
    n_a = ang.size
    faces = []
    for layer in range(2):
        base = layer * rows.size * n_a
        for i in range(rows.size - 1):
            for j in range(n_a - 1):
                a = base + i * n_a + j
                faces.append((a, a + 1, a + n_a))
                faces.append((a + 1, a + n_a + 1, a + n_a))
    f = np.asarray(faces, dtype=np.int64)
    fn = np.cross(pos[f[:, 1]] - pos[f[:, 0]], pos[f[:, 2]] - pos[f[:, 0]])
    out = pos[f].mean(axis=1) - np.array([0.0, 0.0, cz])
    out[:, 1] = 0.0
    half = f.shape[0] // 2
    sign = np.ones(f.shape[0])
    sign[half:] = -1.0
    bad = np.einsum("ij,ij->i", fn, out) * sign < 0
    f[bad] = f[bad][:, ::-1]
    return TriMesh(pos, vertex_normals(pos, f), f)


def cavity_mesh() -> TriMesh:
    """Return a dark ellipsoid behind the lips, seen through the open mouth."""
    n_lat, n_lon = 10, 20
    th = np.linspace(0.05, np.pi - 0.05, n_lat)
    ph = np.linspace(0.0, 2.0 * np.pi, n_lon, endpoint=False)
    tt, pp = np.meshgrid(th, ph, indexing="ij")
    d = np.stack([np.sin(tt) * np.cos(pp), np.cos(tt), np.sin(tt) * np.sin(pp)], axis=-1)
    d = d.reshape(-1, 3)
    c = np.array([0.0, MOUTH_Y - 0.004, 0.03])
    r = np.array([0.024, 0.017, 0.028])
    pos = c + d * r
    faces = []
    for i in range(n_lat - 1):
        for j in range(n_lon):
            a = i * n_lon + j
            b = i * n_lon + (j + 1) % n_lon
            faces.append((a, a + n_lon, b))
            faces.append((b, a + n_lon, b + n_lon))
    f = np.asarray(faces, dtype=np.int64)
    fn = np.cross(pos[f[:, 1]] - pos[f[:, 0]], pos[f[:, 2]] - pos[f[:, 0]])
    bad = np.einsum("ij,ij->i", fn, pos[f].mean(axis=1) - c) < 0
    f[bad] = f[bad][:, ::-1]
    return TriMesh(pos, vertex_normals(pos, f), f)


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
