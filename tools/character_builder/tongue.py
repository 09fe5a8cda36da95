"""The tongue: a soft, flattened body on the floor of the mouth, with two morphs of its own.

The tongue is a tube of rings along its length (``u`` = 0 at the root in the throat, 1 at the
tip), each ring a flattened superellipse with a shallow groove along the middle of the top,
closed by a pole at the tip.  At rest it lies behind the lower incisors, its top a little below
their biting edge.  It is skinned to the jaw; its morphs (rest-space displacements, metres):

* ``tongueUp``: the front curls up so that, with the jaw as open as the ``DD``/``nn`` visemes
  open it, the tip rests behind the upper incisors;
* ``tongueOut``: the front slides forward and flattens so that, with the jaw as open as ``TH``
  opens it, the tip lies between the incisors, just past their edges.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import numpy as np

from tools.character_builder.eyes import vertex_normals
from tools.character_builder.head import MOUTH_Y
from tools.character_builder.mesher import TriMesh
from woz_app.motion.pose import FloatArray

__all__ = ["Tongue", "tongue", "tongue_deltas"]

_ROOT_Z: Final = 0.006
_TIP_Z: Final = 0.0500


def _ss(e0: float, e1: float, x: FloatArray) -> FloatArray:
    t = np.clip((x - e0) / (e1 - e0), 0.0, 1.0)
    return np.asarray(t * t * (3.0 - 2.0 * t))


@dataclass
class Tongue:
    """The tongue's mesh and where each vertex lies on it.

    ``u``: along the length (0 root .. 1 tip); ``side``: height in its ring (-1 underside ..
    1 top).
    """

    mesh: TriMesh
    u: FloatArray
    side: FloatArray


def _shape(u: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Return per ``u``: centre line ``(y, z)``, half width and half thickness."""
    z = _ROOT_Z + (_TIP_Z - _ROOT_Z) * u
    top = MOUTH_Y - 0.0036 - 0.013 * (1.0 - _ss(0.0, 0.45, u)) ** 2 - 0.0012 * (u - 0.45) ** 2
    width = 0.0162 * (1.0 - 0.42 * _ss(0.55, 1.0, u)) * (1.0 - 0.25 * (1.0 - _ss(0.0, 0.3, u)))
    thick = 0.0026 + 0.0075 * (1.0 - _ss(0.35, 0.95, u))
    return top - thick, z, width, thick


def tongue() -> Tongue:
    """Return the tongue at rest, outward-facing (tip pole last)."""
    rings, cols = 15, 16
    u = np.linspace(0.0, 1.0, rings + 1)[:-1] ** 0.85
    v = np.linspace(0.0, 2.0 * np.pi, cols, endpoint=False)
    uu, vv = np.meshgrid(u, v, indexing="ij")
    yc, z, w, t = _shape(uu)
    # the tip rounds off over the last few rings
    round_ = np.sqrt(np.clip(1.0 - ((uu - 0.86) / 0.14).clip(0.0, None) ** 2, 0.0, 1.0))
    cs, sn = np.cos(vv), np.sin(vv)
    x = w * round_ * np.sign(cs) * np.abs(cs) ** 0.7
    y = yc + t * round_ * np.sign(sn) * np.abs(sn) ** 0.8
    groove = 0.0007 * np.exp(-((x / 0.003) ** 2)) * (sn > 0) * _ss(0.2, 0.6, uu) * (1.0 - uu)
    y = y - groove
    zz = z + 0.004 * (1.0 - round_)
    pos = np.stack([x.ravel(), y.ravel(), zz.ravel()], axis=1)
    tip_y, _, _, _ = _shape(np.array([1.0]))
    pos = np.concatenate([pos, [[0.0, float(tip_y[0]), _TIP_Z + 0.0045]]])
    faces: list[tuple[int, int, int]] = []
    for r in range(rings - 1):
        for j in range(cols):
            a = r * cols + j
            b = r * cols + (j + 1) % cols
            faces += [(a, a + cols, b), (b, a + cols, b + cols)]
    pole = rings * cols
    last = (rings - 1) * cols
    faces += [(last + j, pole, last + (j + 1) % cols) for j in range(cols)]
    # close the root end too (deep in the throat)
    n_side = len(faces)
    faces += [
        (j, (j + 1) % cols, cols // 2) for j in range(cols) if j not in (cols // 2 - 1, cols // 2)
    ]
    f = np.asarray(faces, dtype=np.int64)
    centre_y, centre_z, _, _ = _shape(np.clip(uu.mean(axis=1), 0.0, 1.0))
    axis = np.stack([np.zeros(rings), centre_y, centre_z], axis=1)
    ring_of = np.minimum(f.min(axis=1) // cols, rings - 1)
    fn = np.cross(pos[f[:, 1]] - pos[f[:, 0]], pos[f[:, 2]] - pos[f[:, 0]])
    out = pos[f].mean(axis=1) - axis[ring_of]
    out[n_side:] = (0.0, 0.0, -1.0)  # the root cap faces back
    bad = np.einsum("ij,ij->i", fn, out) < 0.0
    f[bad] = f[bad][:, ::-1]
    side = np.concatenate([(np.sin(vv)).ravel(), [0.0]])
    return Tongue(
        TriMesh(pos, vertex_normals(pos, f), f), np.concatenate([uu.ravel(), [1.0]]), side
    )


def _curl(p: FloatArray, u: FloatArray, pivot_u: float, deg: float) -> FloatArray:
    """Rotate the points beyond ``pivot_u`` upwards about X, more towards the tip."""
    yc, z, _, _ = _shape(np.array([pivot_u]))
    pivot = np.array([0.0, float(yc[0]), float(z[0])])
    k = np.clip((u - pivot_u) / (1.0 - pivot_u), 0.0, 1.0) ** 1.3
    ang = -np.radians(deg) * k
    q = p - pivot
    c, s = np.cos(ang), np.sin(ang)
    out = q.copy()
    out[:, 1] = q[:, 1] * c - q[:, 2] * s
    out[:, 2] = q[:, 1] * s + q[:, 2] * c
    return np.asarray(out + pivot)


def tongue_deltas(name: str, t: Tongue) -> FloatArray:
    """Return the displacement ``(n, 3)`` of tongue morph ``name`` (``tongueUp``/``Out``)."""
    p = t.mesh.positions
    if name == "tongueUp":
        moved = _curl(p, t.u, 0.6, 26.0)
        front = _ss(0.3, 0.9, t.u)
        moved[:, 1] += 0.0095 * front
        moved[:, 2] += 0.0072 * front
        return np.asarray(moved - p)
    if name == "tongueOut":
        d = np.zeros_like(p)
        front = _ss(0.25, 1.0, t.u)
        d[:, 2] = 0.0125 * front
        d[:, 1] = 0.0064 * front
        # flatter towards the tip, so it fits between the teeth
        yc, _, _, _ = _shape(t.u)
        d[:, 1] -= (p[:, 1] - yc) * 0.3 * _ss(0.6, 1.0, t.u)
        return d
    raise KeyError(name)
