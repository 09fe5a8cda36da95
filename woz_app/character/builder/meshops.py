"""Operations on meshed parts: material labels with clean borders, splitting, mirroring."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from woz_app.character.builder.mesher import TriMesh, gradient
from woz_app.character.builder.sdf import SDF
from woz_app.motion.pose import FloatArray

__all__ = ["boundary_vertices", "mirror_x", "snap_border"]

IntArray = npt.NDArray[np.int64]


def boundary_vertices(faces: IntArray, labels: IntArray, a: int, b: int) -> IntArray:
    """Return vertices used both by faces labelled ``a`` and by faces labelled ``b``."""
    n = int(faces.max()) + 1
    in_a = np.zeros(n, dtype=bool)
    in_b = np.zeros(n, dtype=bool)
    in_a[faces[labels == a].ravel()] = True
    in_b[faces[labels == b].ravel()] = True
    return np.flatnonzero(in_a & in_b)


def snap_border(
    mesh: TriMesh,
    field: SDF,
    verts: IntArray,
    g: Callable[[FloatArray], FloatArray],
    max_step: float = 0.002,
    iterations: int = 6,
) -> None:
    """Slide ``verts`` along the surface onto the level set ``g = 0`` (in place).

    Each step moves tangentially by Newton's rule on ``g`` (at most ``max_step`` metres), then
    back onto the surface of ``field``; normals are refreshed from the field.
    """
    if verts.size == 0:
        return
    p = mesh.positions[verts].copy()
    for _ in range(iterations):
        n = gradient(field, p, 1e-4)
        n /= np.maximum(np.linalg.norm(n, axis=1), 1e-12)[:, None]
        gg = gradient(g, p, 1e-4)
        gt = gg - np.einsum("ij,ij->i", gg, n)[:, None] * n
        val = g(p)
        step = (val / np.maximum(np.einsum("ij,ij->i", gt, gt), 1e-12))[:, None] * gt
        ln = np.linalg.norm(step, axis=1)
        step *= np.where(ln > max_step, max_step / np.maximum(ln, 1e-12), 1.0)[:, None]
        p -= step
        d = field(p)
        gf = gradient(field, p, 1e-4)
        p -= (d / np.maximum(np.einsum("ij,ij->i", gf, gf), 1e-12))[:, None] * gf
    n = gradient(field, p, 1e-4)
    mesh.positions[verts] = p
    mesh.normals[verts] = n / np.maximum(np.linalg.norm(n, axis=1), 1e-12)[:, None]


def mirror_x(mesh: TriMesh) -> TriMesh:
    """Return the mesh mirrored from +X to -X (winding flipped to stay outward)."""
    s = np.array([-1.0, 1.0, 1.0])
    return TriMesh(mesh.positions * s, mesh.normals * s, mesh.faces[:, ::-1].copy())
