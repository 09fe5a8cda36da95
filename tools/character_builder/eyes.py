"""Eyeballs (sclera, iris, pupil) and eyelids of the bundled character.

An eyeball is a sphere whose pole points forward (+Z), cut into rings so that pupil, iris and
sclera are separate primitives with round borders.  The lids are one sheet per eye, built on
spheres about the eye centre a little larger than the eyeball, with an almond-shaped opening
between the upper and lower margins; the blink morph rotates the upper lid about the eye's
horizontal axis, which keeps every lid vertex outside the eyeball.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from tools.character_builder.head import EYE_RADIUS
from tools.character_builder.mesher import TriMesh, gradient
from tools.character_builder.sdf import SDF
from woz_app.motion.pose import FloatArray

__all__ = ["LID_GAP", "EyeParts", "eye_parts", "tuck_lids", "vertex_normals"]

LID_GAP = 0.00035
"""The smallest distance (m) between a lid and the eyeball surface."""

_PUPIL = np.radians(10.5)
_IRIS = np.radians(29.5)
_RING = np.radians(26.0)


def vertex_normals(p: FloatArray, faces: npt.NDArray[np.int64]) -> FloatArray:
    """Return area-weighted unit vertex normals."""
    fn = np.cross(p[faces[:, 1]] - p[faces[:, 0]], p[faces[:, 2]] - p[faces[:, 0]])
    n = np.zeros_like(p)
    for k in range(3):
        np.add.at(n, faces[:, k], fn)
    return np.asarray(n / np.maximum(np.linalg.norm(n, axis=1), 1e-12)[:, None])


def _grid_faces(rows: int, cols: int, wrap: bool) -> np.ndarray:
    out = []
    cmax = cols if wrap else cols - 1
    for r in range(rows - 1):
        for c in range(cmax):
            a = r * cols + c
            b = r * cols + (c + 1) % cols
            out.append((a, a + cols, b))
            out.append((b, a + cols, b + cols))
    return np.asarray(out, dtype=np.int64)


def _band(
    centre: FloatArray, a0: float, a1: float, rows: int, cols: int = 32, cap: bool = False
) -> TriMesh:
    """Return a band of the eyeball between polar angles a0 < a1 from the forward pole."""
    ang = np.linspace(a0, a1, rows)
    phi = np.linspace(0.0, 2.0 * np.pi, cols, endpoint=False)
    aa, pp = np.meshgrid(ang, phi, indexing="ij")
    d = np.stack([np.sin(aa) * np.cos(pp), np.sin(aa) * np.sin(pp), np.cos(aa)], axis=-1)
    d = d.reshape(-1, 3)
    faces = _grid_faces(rows, cols, wrap=True)
    if cap:
        d = np.concatenate([[[0.0, 0.0, 1.0]], d])
        fan = [(0, 1 + c, 1 + (c + 1) % cols) for c in range(cols)]
        faces = np.concatenate([np.asarray(fan, dtype=np.int64), faces + 1])
    pos = centre + EYE_RADIUS * d
    m = TriMesh(pos, d.copy(), faces)
    # triangles must face outward
    fn = np.cross(pos[faces[:, 1]] - pos[faces[:, 0]], pos[faces[:, 2]] - pos[faces[:, 0]])
    bad = np.einsum("ij,ij->i", fn, d[faces[:, 0]]) < 0
    m.faces[bad] = m.faces[bad][:, ::-1]
    return m


@dataclass
class EyeParts:
    """The meshes of one eye: eyeball bands by material and the lid sheet."""

    bands: list[tuple[str, TriMesh]]
    lids: TriMesh
    lid_upper: np.ndarray
    """Per lid vertex: True on the upper lid."""
    lid_s: FloatArray
    """Per lid vertex: 0 at the margin .. 1 at the outer edge."""
    centre: FloatArray
    """The eye centre (m)."""
    lid_close: FloatArray
    """Per lid vertex: rotation about the eye's X axis (radians, + = downwards) that closes
    the eye fully (upper lid; small lift for the lower lid)."""
    lid_tuck: FloatArray
    """Per lid vertex: 0 on the lid's own sphere .. 1 laid under the skin (:func:`tuck_lids`)."""


def _tuck(s: FloatArray, h: FloatArray, upper: bool) -> FloatArray:
    """How far (0..1) a lid vertex is laid onto the skin.

    ``s`` is 0 at the margin .. 1 at the outer edge, ``h`` the horizontal angle (rad, +
    lateral); beyond the eye corners the sheet is laid onto the skin from the margin on.
    """
    t = np.clip((s - 0.08) / 0.45, 0.0, 1.0) if upper else np.clip((s - 0.03) / 0.3, 0.0, 1.0)
    lat, med = np.radians(58.0), np.radians(50.0)
    u = np.clip(np.where(h >= 0, (h - lat) / np.radians(16.0), (-h - med) / np.radians(16.0)), 0, 1)
    return np.asarray(np.maximum(t * t * (3.0 - 2.0 * t), u * u * (3.0 - 2.0 * u)))


def tuck_lids(parts: EyeParts, skin: SDF, depth: float = 0.0007) -> None:
    """Lay the lid sheet's outer rows onto the skin (in place).

    Row by row from the margin, the lid blends from its sphere about the eye onto the skin
    surface, ending ``depth`` metres under it; the normals blend the same way towards the
    skin's, so the lid meets the face with a soft crease and no visible border.
    """
    m = parts.lids
    p = m.positions
    w = parts.lid_tuck
    q = p.copy()
    for _ in range(10):
        g = gradient(skin, q, 1e-4)
        d = skin(q) + depth
        q = q - (d / np.maximum(np.einsum("ij,ij->i", g, g), 1e-12))[:, None] * g
    g = gradient(skin, q, 1e-4)
    ns = g / np.maximum(np.linalg.norm(g, axis=1), 1e-12)[:, None]
    moved = p + (q - p) * w[:, None]
    # never closer to the eye than the lid's own sphere
    c = parts.centre
    r0 = np.linalg.norm(p - c, axis=1)
    r1 = np.linalg.norm(moved - c, axis=1)
    floor = r0 * (1.0 - w) + (EYE_RADIUS + 2.0 * LID_GAP) * w
    moved = c + (moved - c) * (np.maximum(r1, floor) / r1)[:, None]
    m.positions = np.asarray(moved)
    n_own = vertex_normals(m.positions, m.faces)
    wn = np.clip(3.0 * w, 0.0, 1.0)[:, None]
    n = n_own * (1.0 - wn) + ns * wn
    m.normals = np.asarray(n / np.maximum(np.linalg.norm(n, axis=1), 1e-12)[:, None])


def _margin(h: FloatArray, upper: bool) -> FloatArray:
    """Elevation (rad) of a lid margin at horizontal angle ``h`` (rad, + lateral)."""
    lat, med = np.radians(60.0), np.radians(52.0)
    t = np.where(h >= 0, h / lat, -h / med)
    t = np.clip(t, 0.0, 1.0)
    if upper:
        peak = np.radians(23.0) + np.radians(2.5) * np.tanh(-h * 2.0)
        return np.asarray(np.radians(1.0) + peak * (1.0 - t**2) ** 0.9)
    return np.asarray(np.radians(1.6) - np.radians(19.0) * (1.0 - t**2) ** 0.8)


def eye_parts(centre: FloatArray, side: float) -> EyeParts:
    """Build one eye at ``centre``; ``side`` is +1 for the left eye (+X), -1 for the right."""
    c = np.asarray(centre, dtype=np.float64)
    bands = [
        ("pupil", _band(c, 0.0, _PUPIL, 3, cap=True)),
        ("iris", _band(c, _PUPIL, _RING, 4)),
        ("irisRing", _band(c, _RING, _IRIS, 2)),
        ("sclera", _band(c, _IRIS, np.radians(104.0), 8)),
    ]
    cols = 34
    rows = 10
    h_lat, h_med = np.radians(124.0), np.radians(104.0)
    h = np.linspace(-h_med, h_lat, cols)
    pos_all, up_all, s_all, close_all, tuck_all = [], [], [], [], []
    faces_all = []
    base = 0
    for upper in (True, False):
        e_m = _margin(h, upper)
        e_far = np.radians(88.0) if upper else np.radians(-86.0)
        s = np.linspace(0.0, 1.0, rows)
        ss, hh = np.meshgrid(s, h, indexing="ij")
        em = np.broadcast_to(e_m, ss.shape)
        e = em + (e_far - em) * ss**1.4
        lip = np.where(ss == 0.0, 1.0, 0.0)
        r = (
            EYE_RADIUS
            + LID_GAP
            + (0.0 if not upper else 0.00025)
            + 0.0012 * (1.0 - lip)
            + 0.0042 * ss**2
        )
        hx = hh * side
        d = np.stack([np.sin(hx) * np.cos(e), np.sin(e), np.cos(hx) * np.cos(e)], axis=-1)
        pts = c + (r[..., None] * d)
        pos_all.append(pts.reshape(-1, 3))
        up_all.append(np.full(pts.shape[0] * pts.shape[1], upper))
        s_all.append(ss.ravel())
        tuck_all.append(_tuck(ss, hh, upper).ravel())
        # closing rotation per column: bring the upper margin down to the lower margin
        e_low = _margin(h, False)
        if upper:
            ang_u = np.arctan2(np.sin(e_m), np.cos(hx[0]) * np.cos(e_m))
            ang_l = np.arctan2(np.sin(e_low), np.cos(hx[0]) * np.cos(e_low))
            full = (ang_u - ang_l) - np.radians(0.5)
            # the outer rows end under the skin (see :func:`tuck_lids`) and stay put
            fall = 1.0 - _tuck(ss, hh, upper)
            close_all.append((full[None, :] * fall).ravel())
        else:
            close_all.append(
                (-np.radians(3.0) * (1.0 - _tuck(ss, hh, upper))).ravel()
                * np.broadcast_to(np.ones(cols), ss.shape).ravel()
            )
        f = _grid_faces(rows, cols, wrap=False) + base
        faces_all.append(f)
        base += rows * cols
    pos = np.concatenate(pos_all)
    faces = np.concatenate(faces_all)
    # orient outward (away from the eye centre)
    fn = np.cross(pos[faces[:, 1]] - pos[faces[:, 0]], pos[faces[:, 2]] - pos[faces[:, 0]])
    out = pos[faces].mean(axis=1) - c
    bad = np.einsum("ij,ij->i", fn, out) < 0
    faces[bad] = faces[bad][:, ::-1]
    lids = TriMesh(pos, vertex_normals(pos, faces), faces)
    return EyeParts(
        bands,
        lids,
        np.concatenate(up_all),
        np.concatenate(s_all),
        c,
        np.concatenate(close_all),
        np.concatenate(tuck_all),
    )
