"""Mesh a signed distance field with naive surface nets on a rectilinear grid.

One vertex per grid cell the surface crosses (the mean of the cell's edge crossings, then
projected onto the zero level set with a few Newton steps), one quad per crossed grid edge,
split into triangles along the shorter diagonal.  Normals come from the field's gradient, so
shading is smooth at any resolution.  The grid may be non-uniform per axis (finer where the
face needs detail).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from tools.character_builder.sdf import SDF
from woz_app.motion.pose import FloatArray

__all__ = ["RadialWarp", "TriMesh", "Warp", "graded_axis", "gradient", "mesh_sdf"]

IntArray = npt.NDArray[np.int64]
Warp = Callable[[FloatArray], FloatArray]


class RadialWarp:
    """A radial map from grid space to world space that is finest at ``centre``.

    Grid units are metres at the coarse spacing: a grid of spacing ``coarse`` in grid space
    becomes cells of about ``fine`` within ``radius`` of ``centre`` and ``coarse`` beyond
    ``radius + blend``.  ``axes`` stretch the fine region into an ellipsoid (distances are
    measured as ``|d / axes|``); the map stays radial, so it is still invertible.
    """

    def __init__(
        self,
        centre: tuple[float, float, float],
        radius: float,
        blend: float,
        fine: float,
        coarse: float,
        axes: tuple[float, float, float] = (1.0, 1.0, 1.0),
    ) -> None:
        self.centre = np.asarray(centre, dtype=np.float64)
        self.axes = np.asarray(axes, dtype=np.float64)
        rp = np.linspace(0.0, 1.0, 4001)
        t = np.clip((rp - radius) / blend, 0.0, 1.0)
        cell = fine + (coarse - fine) * t * t * (3.0 - 2.0 * t)
        ru = np.concatenate([[0.0], np.cumsum((np.diff(rp) / cell[1:]) * coarse)])
        self._rp = rp
        self._ru = ru

    def __call__(self, u: FloatArray) -> FloatArray:
        """Map grid points ``u`` (n, 3) to world points."""
        d = u - self.centre
        r = np.linalg.norm(d / self.axes, axis=1)
        rp = np.interp(r, self._ru, self._rp)
        scale = np.where(r > 1e-12, rp / np.maximum(r, 1e-12), self._rp[1] / self._ru[1])
        return np.asarray(self.centre + d * scale[:, None])

    def inverse(self, p: FloatArray) -> FloatArray:
        """Map world points back to grid space."""
        d = p - self.centre
        r = np.linalg.norm(d / self.axes, axis=1)
        ru = np.interp(r, self._rp, self._ru)
        scale = np.where(r > 1e-12, ru / np.maximum(r, 1e-12), 1.0)
        return np.asarray(self.centre + d * scale[:, None])


@dataclass
class TriMesh:
    """A triangle mesh: ``positions`` (n, 3) m, ``normals`` (n, 3) unit, ``faces`` (m, 3)."""

    positions: FloatArray
    normals: FloatArray
    faces: IntArray


def graded_axis(
    lo: float, hi: float, coarse: float, fine: float, fine_lo: float, fine_hi: float
) -> FloatArray:
    """Return grid coordinates from ``lo`` to ``hi`` (metres).

    The spacing is ``fine`` inside ``[fine_lo, fine_hi]`` and ``coarse`` outside.
    """
    parts: list[FloatArray] = []
    if fine_lo > lo:
        n = max(1, int(np.ceil((fine_lo - lo) / coarse)))
        parts.append(np.linspace(lo, fine_lo, n + 1)[:-1])
    a, b = max(lo, fine_lo), min(hi, fine_hi)
    n = max(1, int(np.ceil((b - a) / fine)))
    parts.append(np.linspace(a, b, n + 1)[:-1] if hi > fine_hi else np.linspace(a, b, n + 1))
    if hi > fine_hi:
        n = max(1, int(np.ceil((hi - fine_hi) / coarse)))
        parts.append(np.linspace(fine_hi, hi, n + 1))
    return np.concatenate(parts)


def gradient(sdf: SDF, p: FloatArray, h: float) -> FloatArray:
    """Return the central-difference gradient of ``sdf`` at points ``p`` with step ``h``."""
    n = p.shape[0]
    offs = np.eye(3) * h
    stacked = np.concatenate([p + offs[i] for i in range(3)] + [p - offs[i] for i in range(3)])
    v = sdf(stacked).reshape(6, n)
    return np.stack([(v[i] - v[i + 3]) / (2.0 * h) for i in range(3)], axis=1)


def mesh_sdf(
    sdf: SDF,
    xs: FloatArray,
    ys: FloatArray,
    zs: FloatArray,
    project_steps: int = 3,
    warp: Warp | None = None,
) -> TriMesh:
    """Mesh the zero level set of ``sdf`` sampled on the grid ``xs × ys × zs``.

    The grid must enclose the surface (the field should be positive on the grid boundary);
    triangles are wound counter-clockwise seen from outside.  With ``warp``, the grid lives in
    a warped space: node ``u`` samples the field at ``warp(u)`` (a smooth, invertible map), which
    concentrates vertices where the warp contracts.
    """
    if warp is not None:
        w = warp
        final = sdf

        def sdf_u(u: FloatArray) -> FloatArray:
            return final(w(u))

        mesh = mesh_sdf(sdf_u, xs, ys, zs, project_steps=0)
        verts = w(mesh.positions)
        return _finish(final, verts, mesh.faces, project_steps, _cell_sizes_warped(verts))
    nx, ny, nz = xs.size, ys.size, zs.size
    gx, gy, gz = np.meshgrid(xs, ys, zs, indexing="ij")
    nodes = np.stack([gx.ravel(), gy.ravel(), gz.ravel()], axis=1)
    f = sdf(nodes).reshape(nx, ny, nz)
    inside = f < 0.0

    cell_shape = (nx - 1, ny - 1, nz - 1)
    n_cells = int(np.prod(cell_shape))
    acc = np.zeros((n_cells, 3))
    cnt = np.zeros(n_cells)
    axes = (xs, ys, zs)
    grids = (gx, gy, gz)

    # edge crossings along each axis, accumulated into the (up to 4) cells around the edge
    for axis in range(3):
        sl0 = [slice(None)] * 3
        sl1 = [slice(None)] * 3
        sl0[axis] = slice(0, -1)
        sl1[axis] = slice(1, None)
        a = f[tuple(sl0)]
        b = f[tuple(sl1)]
        cross = (a < 0.0) != (b < 0.0)
        ii = np.argwhere(cross)
        if ii.size == 0:
            continue
        fa = a[cross]
        fb = b[cross]
        t = fa / (fa - fb)
        p0 = np.stack([grids[k][tuple(sl0)][cross] for k in range(3)], axis=1)
        p1 = np.stack([grids[k][tuple(sl1)][cross] for k in range(3)], axis=1)
        pts = p0 + (p1 - p0) * t[:, None]
        others = [k for k in range(3) if k != axis]
        for da in (0, -1):
            for db in (0, -1):
                c = ii.copy()
                c[:, others[0]] += da
                c[:, others[1]] += db
                ok = (
                    (c[:, others[0]] >= 0)
                    & (c[:, others[0]] < cell_shape[others[0]])
                    & (c[:, others[1]] >= 0)
                    & (c[:, others[1]] < cell_shape[others[1]])
                )
                flat = np.ravel_multi_index(tuple(c[ok].T), cell_shape)
                np.add.at(acc, flat, pts[ok])
                np.add.at(cnt, flat, 1.0)
    del axes

    active = cnt > 0
    vid = np.full(n_cells, -1, dtype=np.int64)
    vid[active] = np.arange(int(active.sum()))
    verts = acc[active] / cnt[active][:, None]

    # cell sizes for step limits / gradient steps
    cid = np.argwhere(active.reshape(cell_shape))
    size = np.stack(
        [np.diff(xs)[cid[:, 0]], np.diff(ys)[cid[:, 1]], np.diff(zs)[cid[:, 2]]], axis=1
    ).min(axis=1)

    quads: list[IntArray] = []
    flips: list[npt.NDArray[np.bool_]] = []
    for axis in range(3):
        others = [k for k in range(3) if k != axis]
        sl0 = [slice(None)] * 3
        sl1 = [slice(None)] * 3
        sl0[axis] = slice(0, -1)
        sl1[axis] = slice(1, None)
        ia = inside[tuple(sl0)]
        ib = inside[tuple(sl1)]
        cross = ia != ib
        ii = np.argwhere(cross)
        keep = (
            (ii[:, others[0]] >= 1)
            & (ii[:, others[0]] < [nx, ny, nz][others[0]] - 1)
            & (ii[:, others[1]] >= 1)
            & (ii[:, others[1]] < [nx, ny, nz][others[1]] - 1)
        )
        ii = ii[keep]
        flip = ia[cross][keep]
        corners = []
        for da, db in ((-1, -1), (0, -1), (0, 0), (-1, 0)):
            c = ii.copy()
            c[:, others[0]] += da
            c[:, others[1]] += db
            corners.append(vid[np.ravel_multi_index(tuple(c.T), cell_shape)])
        q = np.stack(corners, axis=1)
        quads.append(q)
        flips.append(flip if axis != 1 else ~flip)
    quad = np.concatenate(quads)
    flip_all = np.concatenate(flips)
    quad[flip_all] = quad[flip_all][:, ::-1]

    if project_steps == 0:
        return TriMesh(verts, np.zeros_like(verts), quad)
    return _finish(sdf, verts, quad, project_steps, size)


def _cell_sizes_warped(verts: FloatArray) -> FloatArray:
    return np.full(verts.shape[0], 0.004)


def _finish(
    sdf: SDF, verts: FloatArray, quad: IntArray, project_steps: int, size: FloatArray
) -> TriMesh:
    """Project quads' vertices onto the surface, compute normals, triangulate."""
    # project the vertices onto the surface
    for _ in range(project_steps):
        d = sdf(verts)
        g = gradient(sdf, verts, 1e-4)
        gg = np.maximum(np.einsum("ij,ij->i", g, g), 1e-12)
        step = (d / gg)[:, None] * g
        ln = np.linalg.norm(step, axis=1)
        lim = 0.5 * size
        scale = np.where(ln > lim, lim / np.maximum(ln, 1e-12), 1.0)
        verts = verts - step * scale[:, None]

    g = gradient(sdf, verts, 1e-4)
    normals = g / np.maximum(np.linalg.norm(g, axis=1), 1e-12)[:, None]

    # split quads along the shorter diagonal
    p = verts
    d02 = np.linalg.norm(p[quad[:, 0]] - p[quad[:, 2]], axis=1)
    d13 = np.linalg.norm(p[quad[:, 1]] - p[quad[:, 3]], axis=1)
    use02 = d02 <= d13
    t1 = np.where(use02[:, None], quad[:, [0, 1, 2]], quad[:, [0, 1, 3]])
    t2 = np.where(use02[:, None], quad[:, [0, 2, 3]], quad[:, [1, 2, 3]])
    faces = np.concatenate([t1, t2])
    faces = faces[(faces >= 0).all(axis=1)]
    # orient every triangle outward (against the field gradient)
    fn = np.cross(p[faces[:, 1]] - p[faces[:, 0]], p[faces[:, 2]] - p[faces[:, 0]])
    avg_n = normals[faces].sum(axis=1)
    bad = np.einsum("ij,ij->i", fn, avg_n) < 0
    faces[bad] = faces[bad][:, ::-1]
    area = np.linalg.norm(fn, axis=1)
    faces = faces[area > 1e-14]
    return TriMesh(verts, normals, faces)
