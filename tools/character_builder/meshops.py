"""Operations on meshed parts: material labels with clean borders, splitting, mirroring."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from tools.character_builder.mesher import TriMesh, gradient
from tools.character_builder.sdf import SDF
from woz_app.motion.pose import FloatArray

__all__ = ["boundary_loop", "boundary_vertices", "mirror_x", "refine_faces", "snap_border"]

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


def boundary_loop(faces: IntArray) -> IntArray:
    """Return the vertices of the mesh's one open border, in the faces' winding order.

    Each border edge ``a → b`` is used by exactly one triangle, in that direction; the loop
    follows ``a → b → …`` back to its start.

    Raises
    ------
    ValueError
        If the mesh has no border, more than one, or a border vertex with two outgoing edges.
    """
    half = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    key = np.sort(half, axis=1)
    _, inverse, count = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    border = half[count[inverse.ravel()] == 1]
    if border.size == 0:
        raise ValueError("the mesh has no open border")
    nxt: dict[int, int] = {}
    for a, b in border.tolist():
        if a in nxt:
            raise ValueError(f"border vertex {a} has two outgoing edges")
        nxt[a] = b
    start = int(border[:, 0].min())
    loop = [start]
    while nxt[loop[-1]] != start:
        loop.append(nxt[loop[-1]])
        if len(loop) > len(nxt):
            raise ValueError("the border does not close")
    if len(loop) != len(nxt):
        raise ValueError(f"the mesh has {len(nxt) - len(loop) + 1}+ open borders, not one")
    return np.asarray(loop, dtype=np.int64)


def refine_faces(
    mesh: TriMesh, field: SDF, marked: npt.NDArray[np.bool_], project_steps: int = 4
) -> TriMesh:
    """Return ``mesh`` with the ``marked`` triangles split in four, conformingly.

    Every edge of a marked triangle gets a midpoint, projected onto the zero level set of
    ``field`` (normals from its gradient).  A neighbour with two or three split edges is split
    in four too (repeated until none is left); one with a single split edge is halved, so the
    result has no T-junctions.  Windings are kept; existing vertices keep their indices and
    the new ones follow them in a deterministic order (sorted edges).
    """
    f = mesh.faces
    n_v = mesh.positions.shape[0]
    edges = np.sort(np.stack([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]], axis=1), axis=2)
    keys = edges[..., 0] * n_v + edges[..., 1]  # (m, 3): one key per edge of each face
    full = marked.copy()
    while True:
        split = np.unique(keys[full])
        count = np.isin(keys, split).sum(axis=1)
        grow = (~full) & (count >= 2)
        if not grow.any():
            break
        full |= grow
    split = np.unique(keys[full])
    a, b = split // n_v, split % n_v
    mid = 0.5 * (mesh.positions[a] + mesh.positions[b])
    for _ in range(project_steps):
        g = gradient(field, mid, 1e-4)
        mid = mid - (field(mid) / np.maximum(np.einsum("ij,ij->i", g, g), 1e-12))[:, None] * g
    g = gradient(field, mid, 1e-4)
    new_n = g / np.maximum(np.linalg.norm(g, axis=1), 1e-12)[:, None]
    mid_id = n_v + np.searchsorted(split, keys)  # valid where the edge is split
    is_split = np.isin(keys, split)
    out: list[IntArray] = [f[~is_split.any(axis=1)]]
    # four children: corner triangles and the middle one (edge k runs from corner k to k+1)
    q = full
    v0, v1, v2 = f[q, 0], f[q, 1], f[q, 2]
    m01, m12, m20 = mid_id[q, 0], mid_id[q, 1], mid_id[q, 2]
    out += [
        np.stack([v0, m01, m20], axis=1),
        np.stack([m01, v1, m12], axis=1),
        np.stack([m20, m12, v2], axis=1),
        np.stack([m01, m12, m20], axis=1),
    ]
    # halves: exactly one split edge, k; it runs from corner k to corner k+1
    one = (~full) & (is_split.sum(axis=1) == 1)
    for k in range(3):
        rows = one & is_split[:, k]
        c0, c1, c2 = f[rows, k], f[rows, (k + 1) % 3], f[rows, (k + 2) % 3]
        m = mid_id[rows, k]
        out += [np.stack([c0, m, c2], axis=1), np.stack([m, c1, c2], axis=1)]
    faces = np.concatenate(out).astype(np.int64)
    return TriMesh(
        np.concatenate([mesh.positions, mid]), np.concatenate([mesh.normals, new_n]), faces
    )
