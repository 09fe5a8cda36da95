"""Rolled edges (collar, hem) as parametric tubes that hide the coarse mesh's cut edges."""

from __future__ import annotations

import numpy as np

from tools.character_builder.eyes import vertex_normals
from tools.character_builder.mesher import TriMesh
from tools.character_builder.sdf import SDF
from woz_app.motion.pose import FloatArray

__all__ = ["neck_ring", "ring_tube", "section_ring"]


def section_ring(
    field: SDF, y: float, centre: tuple[float, float], n: int = 64, r_max: float = 0.4
) -> FloatArray:
    """Return ``n`` points of the field's surface in the plane ``Y = y``.

    Found by bisection along rays from ``centre`` (x, z) at equal angles.
    """
    ang = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    d = np.stack([np.sin(ang), np.zeros(n), np.cos(ang)], axis=1)
    c = np.array([centre[0], y, centre[1]])
    lo = np.zeros(n)
    hi = np.full(n, r_max)
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        inside = field(c + d * mid[:, None]) < 0.0
        lo = np.where(inside, mid, lo)
        hi = np.where(inside, hi, mid)
    return np.asarray(c + d * (0.5 * (lo + hi))[:, None])


def neck_ring(
    field: SDF,
    radius: float,
    centre: tuple[float, float],
    n: int = 48,
    y_range: tuple[float, float] = (1.3, 1.5),
) -> FloatArray:
    """Return ``n`` points where a vertical cylinder leaves the field's surface.

    The cylinder has ``radius`` about ``centre`` (x, z); each point is the highest inside
    point on its vertical line (scanned from the top in 0.5 mm steps), lightly smoothed.
    """
    ang = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    x = centre[0] + radius * np.sin(ang)
    z = centre[1] + radius * np.cos(ang)
    ys = np.arange(y_range[1], y_range[0], -0.0005)
    grid = np.stack([np.repeat(x, ys.size), np.tile(ys, n), np.repeat(z, ys.size)], axis=1)
    inside = (field(grid) < 0.0).reshape(n, ys.size)
    first = np.argmax(inside, axis=1)  # the first point inside, scanning down from the top
    y = ys[first]
    # light smoothing around the ring
    y = (np.roll(y, 1) + 2.0 * y + np.roll(y, -1)) / 4.0
    return np.stack([x, y, z], axis=1)


def ring_tube(ring: FloatArray, radius: float, segments: int = 8, outward: float = 0.0) -> TriMesh:
    """Return a closed tube of ``radius`` around the closed polyline ``ring``.

    Its centre line is pushed out from the ring's centroid by ``outward`` metres.
    """
    n = ring.shape[0]
    c = ring.mean(axis=0)
    radial = ring - c
    radial[:, 1] = 0.0
    radial /= np.linalg.norm(radial, axis=1)[:, None]
    centre_line = ring + radial * outward
    up = np.array([0.0, 1.0, 0.0])
    phi = np.linspace(0.0, 2.0 * np.pi, segments, endpoint=False)
    pts = centre_line[:, None, :] + radius * (
        np.cos(phi)[None, :, None] * radial[:, None, :]
        + np.sin(phi)[None, :, None] * up[None, None, :]
    )
    pos = pts.reshape(-1, 3)
    faces = []
    for i in range(n):
        for j in range(segments):
            a = i * segments + j
            b = i * segments + (j + 1) % segments
            a2 = ((i + 1) % n) * segments + j
            b2 = ((i + 1) % n) * segments + (j + 1) % segments
            faces.append((a, a2, b))
            faces.append((b, a2, b2))
    f = np.asarray(faces, dtype=np.int64)
    fn = np.cross(pos[f[:, 1]] - pos[f[:, 0]], pos[f[:, 2]] - pos[f[:, 0]])
    tube_c = np.repeat(centre_line, segments, axis=0)
    bad = np.einsum("ij,ij->i", fn, pos[f].mean(axis=1) - tube_c[f[:, 0]]) < 0
    f[bad] = f[bad][:, ::-1]
    return TriMesh(pos, vertex_normals(pos, f), f)
