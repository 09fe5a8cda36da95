"""Upper and lower teeth with their gums: rounded crowns set along a dental arch.

Each arch is an ellipse in the horizontal plane, ``x = A sin φ``, ``z = front - D (1 - cos φ)``;
the teeth are placed along it by their widths (incisors at the front, then canine and two
premolars each side; the molars stay hidden in the dark at the back).  A crown is a
superquadric (a rounded block: wide along the arch, thin towards the biting edge, a pointed cusp
on the canines), open at the root end, which the gum band covers.  The gum is a band swept
along the arch over the roots, dipping between the teeth (papillae).

The upper set follows the head, the lower set the jaw; the lower arch sits just inside and
below the upper one (a slight overbite), so the sets never meet when the jaw closes.  Metres,
rest space, facing +Z.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import numpy as np
import numpy.typing as npt

from tools.character_builder.eyes import vertex_normals
from tools.character_builder.head import MOUTH_Y
from tools.character_builder.mesher import TriMesh
from woz_app.motion.pose import FloatArray

__all__ = ["ARCHES", "Arch", "TeethSet", "Tooth", "teeth_set"]

IntArray = npt.NDArray[np.int64]


@dataclass(frozen=True)
class Tooth:
    """One crown's size (metres).

    Width along the arch, crown height, thickness (labial to lingual), cusp depth and how far
    its biting edge sits from the arch's edge line (towards the root).
    """

    width: float
    height: float
    thickness: float
    cusp: float = 0.0
    edge: float = 0.0


@dataclass(frozen=True)
class Arch:
    """A dental arch and its teeth (metres).

    Half width ``A``, depth ``D``, the front's ``z``, the biting edge's ``y``, and ``up``
    (+1: the crowns grow upwards from the edge, the upper set; -1 the lower set).
    """

    half_width: float
    depth: float
    front_z: float
    edge_y: float
    up: float
    teeth: tuple[Tooth, ...]

    def point(self, phi: FloatArray) -> FloatArray:
        """Return arch points ``(n, 3)`` at angles ``phi`` (rad; + towards +X), at y = 0."""
        return np.stack(
            [
                self.half_width * np.sin(phi),
                np.zeros_like(phi),
                self.front_z - self.depth * (1.0 - np.cos(phi)),
            ],
            axis=1,
        )

    def frame(self, phi: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Return unit ``(tangent towards +φ, outward normal)`` at ``phi``, both ``(n, 3)``."""
        t = np.stack(
            [
                self.half_width * np.cos(phi),
                np.zeros_like(phi),
                -self.depth * np.sin(phi),
            ],
            axis=1,
        )
        t /= np.linalg.norm(t, axis=1)[:, None]
        n = np.stack([-t[:, 2], np.zeros_like(phi), t[:, 0]], axis=1)
        return t, n

    def angle_at(self, s: FloatArray) -> FloatArray:
        """Return the angles at signed arc lengths ``s`` (m) from the front."""
        phi = np.linspace(0.0, 2.0, 2001)
        p = self.point(phi)
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
        return np.asarray(np.sign(s) * np.interp(np.abs(s), arc, phi))


_UPPER = (
    Tooth(0.0080, 0.0095, 0.0064),  # central incisor
    Tooth(0.0062, 0.0084, 0.0058, edge=0.0006),  # lateral incisor
    Tooth(0.0068, 0.0094, 0.0072, cusp=0.0009, edge=0.0001),  # canine
    Tooth(0.0062, 0.0078, 0.0080, cusp=0.0005, edge=0.0008),  # first premolar
    Tooth(0.0060, 0.0072, 0.0082, cusp=0.0004, edge=0.0012),  # second premolar
)
_LOWER = (
    Tooth(0.0052, 0.0085, 0.0056),
    Tooth(0.0056, 0.0085, 0.0058, edge=0.0002),
    Tooth(0.0064, 0.0090, 0.0068, cusp=0.0005, edge=0.0002),
    Tooth(0.0064, 0.0075, 0.0076, cusp=0.0004, edge=0.0012),
    Tooth(0.0068, 0.0070, 0.0080, cusp=0.0003, edge=0.0018),
)

ARCHES: Final[dict[str, Arch]] = {
    "upper": Arch(0.0222, 0.026, 0.0624, MOUTH_Y - 0.0015, 1.0, _UPPER),
    "lower": Arch(0.0205, 0.025, 0.0585, MOUTH_Y - 0.0012, -1.0, _LOWER),
}
"""The two arches (see :class:`Arch`)."""

_ROOT: Final = 0.0025
"""How far a crown's open root end reaches past its gum line (m)."""
_GAP: Final = 0.99
"""A crown's width as a share of its place on the arch (the rest is the gap between teeth)."""


def _c(w: FloatArray, e: float) -> FloatArray:
    c = np.cos(w)
    return np.asarray(np.sign(c) * np.abs(c) ** e)


def _s(w: FloatArray, e: float) -> FloatArray:
    s = np.sin(w)
    return np.asarray(np.sign(s) * np.abs(s) ** e)


def _ss(e0: float, e1: float, x: FloatArray) -> FloatArray:
    t = np.clip((x - e0) / (e1 - e0), 0.0, 1.0)
    return np.asarray(t * t * (3.0 - 2.0 * t))


def _placements(arch: Arch) -> list[tuple[Tooth, float]]:
    """Return ``(tooth, signed arc length of its centre)`` for both sides of the arch."""
    out: list[tuple[Tooth, float]] = []
    s = 0.0
    for tooth in arch.teeth:
        centre = s + tooth.width / 2.0
        out += [(tooth, -centre), (tooth, centre)]
        s += tooth.width
    return out


def _crown(arch: Arch, tooth: Tooth, s_centre: float) -> TriMesh:
    """Return one crown (open at the root end), outward-facing."""
    rows, cols = 6, 12
    u = np.linspace(-np.pi / 2.0, 0.62, rows + 1)[1:]
    v = np.linspace(0.0, 2.0 * np.pi, cols, endpoint=False)
    ug, vg = np.meshgrid(u, v, indexing="ij")
    uu, vv = ug.ravel(), vg.ravel()
    total = tooth.height + _ROOT
    # height above the biting edge: 0 at the pole, ``total`` at the root end (u = 0.62)
    ly = (_s(uu, 0.45) + 1.0) / (_s(np.array([0.62]), 0.45)[0] + 1.0) * total
    radial = _c(uu, 0.45)
    thin = 0.42 + 0.58 * _ss(0.0, 0.55 * tooth.height, ly)
    narrow = 1.0 - 0.16 * _ss(0.5 * tooth.height, total, ly)
    lx = radial * _c(vv, 0.45) * (_GAP * tooth.width / 2.0) * narrow
    lz = radial * _s(vv, 0.45) * (tooth.thickness / 2.0) * thin
    # the labial face is flatter than the lingual one
    lz = np.where(lz > 0.0, lz * 0.8, lz)
    xn = lx / (_GAP * tooth.width / 2.0)
    cusp = tooth.cusp * (1.0 - np.abs(xn)) * (1.0 - _ss(0.0, 0.45 * tooth.height, ly))
    y_local = ly + tooth.edge - cusp
    pole_y = tooth.edge - tooth.cusp
    phi = arch.angle_at(np.array([s_centre]))
    base = arch.point(phi)[0]
    t, n = (a[0] for a in arch.frame(phi))
    up = np.array([0.0, arch.up, 0.0])
    local = np.concatenate([[[0.0, pole_y, 0.0]], np.stack([lx, y_local, lz], axis=1)])
    pos = (
        base
        + np.array([0.0, arch.edge_y, 0.0])
        + local[:, :1] * t
        + local[:, 1:2] * up
        + local[:, 2:3] * n
    )
    faces: list[tuple[int, int, int]] = [(0, 1 + (j + 1) % cols, 1 + j) for j in range(cols)]
    for r in range(rows - 1):
        for j in range(cols):
            a = 1 + r * cols + j
            b = 1 + r * cols + (j + 1) % cols
            faces += [(a, b, a + cols), (b, b + cols, a + cols)]
    f = np.asarray(faces, dtype=np.int64)
    centre = base + np.array([0.0, arch.edge_y, 0.0]) + up * (tooth.height / 2.0)
    fn = np.cross(pos[f[:, 1]] - pos[f[:, 0]], pos[f[:, 2]] - pos[f[:, 0]])
    out = pos[f].mean(axis=1) - centre
    out -= np.einsum("ij,j->i", out, up)[:, None] * up  # outward across the crown's axis
    at_pole = (f == 0).any(axis=1)
    out[at_pole] = -up
    bad = np.einsum("ij,ij->i", fn, out) < 0.0
    f[bad] = f[bad][:, ::-1]
    return TriMesh(pos, vertex_normals(pos, f), f)


def _gum(arch: Arch) -> TriMesh:
    """Return the gum band over the roots of ``arch`` (open along the gum line and the ends)."""
    total = sum(t.width for t in arch.teeth)
    s = np.linspace(-total - 0.0008, total + 0.0008, 49)
    # per sample: the tooth it lies on and where in it (-0.5 .. 0.5)
    bounds = np.concatenate([[0.0], np.cumsum([t.width for t in arch.teeth])])
    k = np.clip(np.searchsorted(bounds, np.abs(s), side="right") - 1, 0, len(arch.teeth) - 1)
    frac = (np.abs(s) - (bounds[k] + bounds[k + 1]) / 2.0) / (bounds[k + 1] - bounds[k])
    height = np.array([arch.teeth[i].height + arch.teeth[i].edge for i in k])
    half_t = np.array([arch.teeth[i].thickness / 2.0 for i in k])
    papilla = np.clip(2.0 * np.abs(frac), 0.0, 1.0) ** 2
    line = height - 0.0012 - 0.0016 * papilla  # gum line above the biting edge
    profile = (
        (0.80, 0.0, -0.0002),  # (share of the half thickness, extra out, height above line)
        (0.80, 0.0007, 0.0012),
        (0.80, 0.0010, 0.0040),
        (0.0, 0.0, 0.0085),
        (-1.0, -0.0010, 0.0040),
        (-1.0, -0.0007, 0.0012),
        (-1.0, 0.0, -0.0002),
    )
    phi = arch.angle_at(s)
    base = arch.point(phi)
    _, n = arch.frame(phi)
    pts = []
    for share, extra, above in profile:
        out = share * half_t + extra
        y = arch.edge_y + arch.up * (line + above)
        pts.append(base + out[:, None] * n + y[:, None] * np.array([0.0, 1.0, 0.0]))
    pos = np.stack(pts, axis=1).reshape(-1, 3)  # sample-major: (sample, profile point)
    m = len(profile)
    faces: list[tuple[int, int, int]] = []
    for i in range(s.size - 1):
        for j in range(m - 1):
            a = i * m + j
            faces += [(a, a + m, a + 1), (a + 1, a + m, a + m + 1)]
    f = np.asarray(faces, dtype=np.int64)
    mid = np.repeat(base + np.outer(arch.edge_y + arch.up * (line + 0.003), [0.0, 1.0, 0.0]), m, 0)
    fn = np.cross(pos[f[:, 1]] - pos[f[:, 0]], pos[f[:, 2]] - pos[f[:, 0]])
    bad = np.einsum("ij,ij->i", fn, pos[f].mean(axis=1) - mid[f[:, 0]]) < 0.0
    f[bad] = f[bad][:, ::-1]
    return TriMesh(pos, vertex_normals(pos, f), f)


@dataclass
class TeethSet:
    """One arch's crowns and gum as one mesh; ``gum`` marks the gum's triangles."""

    mesh: TriMesh
    gum: npt.NDArray[np.bool_]
    crown_height: FloatArray
    """Per vertex: height above the biting edge (m; 0 at the edge, larger towards the root;
    gum vertices get their height too)."""


def teeth_set(name: str) -> TeethSet:
    """Return the ``"upper"`` or ``"lower"`` arch (crowns first, then the gum)."""
    arch = ARCHES[name]
    meshes = [_crown(arch, tooth, s) for tooth, s in _placements(arch)]
    gum = _gum(arch)
    pos, nrm, faces, is_gum = [], [], [], []
    base = 0
    for m, g in [(m, False) for m in meshes] + [(gum, True)]:
        pos.append(m.positions)
        nrm.append(m.normals)
        faces.append(m.faces + base)
        is_gum.append(np.full(m.faces.shape[0], g))
        base += m.positions.shape[0]
    p = np.concatenate(pos)
    mesh = TriMesh(p, np.concatenate(nrm), np.concatenate(faces))
    height = (p[:, 1] - arch.edge_y) * arch.up
    return TeethSet(mesh, np.concatenate(is_gum), height)
