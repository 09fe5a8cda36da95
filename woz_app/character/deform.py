"""CPU deformation: morph targets then linear blend skinning, vectorised with numpy/scipy.

:class:`Deformer` concatenates every primitive of a character into one float32 vertex buffer
and precomputes

* a sparse ``(n_vertices, n_slots)`` weight matrix: one slot per (skin, joint) and one per
  rigid (unskinned) mesh node, so a frame's blended matrices are one sparse × dense product;
* per morph target, the vertices it moves and their position/normal deltas (rows that are
  zero everywhere are dropped), so only active targets cost anything.

A frame is: base + Σ wₖ·Δₖ (active targets only) → blended ``3×4`` per vertex → positions and
normals (normals with the same matrices, renormalised; exact for rotations and uniform scale).

Morph weights from a :class:`~woz_app.motion.pose.Pose` (:meth:`Deformer.target_weights`):
start from each mesh's default weights; a pose morph named like a morph target sets that
target directly; a pose morph named like an expression adds its binds (VRM semantics: values
clamped to [0, 1], ``isBinary`` thresholds at 0.5, ``override*`` block/blend the blink, lookAt
and mouth groups; binary expressions that are overridden at all are suppressed).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import scipy.sparse as sp

from woz_app.character.model import Character, Float32Array, Override
from woz_app.character.quat import FloatArray, IntArray
from woz_app.motion.pose import ChannelLayout, Pose

__all__ = ["Deformer", "smooth_normals"]

_GROUPS = {
    "blink": ("blink", "blinkLeft", "blinkRight"),
    "lookAt": ("lookUp", "lookDown", "lookLeft", "lookRight"),
    "mouth": ("aa", "ih", "ou", "ee", "oh"),
}


def smooth_normals(positions: Float32Array, triangles: npt.NDArray[np.uint32]) -> Float32Array:
    """Return area-weighted unit vertex normals ``(n, 3)`` (``+Y`` for unused vertices)."""
    p = positions.astype(np.float64)
    normals = np.zeros_like(p)
    if triangles.size:
        tri = triangles.astype(np.intp)
        face = np.cross(p[tri[:, 1]] - p[tri[:, 0]], p[tri[:, 2]] - p[tri[:, 0]])
        for c in range(3):
            np.add.at(normals, tri[:, c], face)
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    normals = np.where(length > 1e-20, normals / np.where(length > 1e-20, length, 1.0), 0.0)
    normals[length[:, 0] <= 1e-20] = (0.0, 1.0, 0.0)
    return normals.astype(np.float32)


@dataclass(frozen=True, eq=False)
class _Target:
    rows: IntArray
    dpos: Float32Array
    dnrm: Float32Array | None


class Deformer:
    """Skin and morph one character on the CPU.

    Parameters
    ----------
    character
        The loaded character (not modified).

    Attributes
    ----------
    slices
        ``(mesh index, primitive index)`` → slice of the concatenated vertex buffer.
    target_ids
        ``(mesh index, target index)`` → row of :meth:`target_weights`.
    """

    def __init__(self, character: Character) -> None:
        self.character = character
        self.slices: dict[tuple[int, int], slice] = {}
        self.target_ids: dict[tuple[int, int], int] = {}
        positions: list[Float32Array] = []
        normals: list[Float32Array] = []
        rows: list[IntArray] = []
        cols: list[IntArray] = []
        vals: list[Float32Array] = []
        skin_offset: list[int] = []
        slot = 0
        for skin in character.skins:
            skin_offset.append(slot)
            slot += len(skin.joints)
        rigid_nodes: list[int] = []
        per_target: dict[int, list[tuple[IntArray, Float32Array, Float32Array | None]]] = {}
        default: list[float] = []
        start = 0
        for mi, mesh in enumerate(character.meshes):
            for ti in range(len(mesh.target_names)):
                self.target_ids[(mi, ti)] = len(default)
                default.append(float(mesh.default_weights[ti]))
            rigid_slot = -1
            if mesh.skin is None:
                rigid_slot = slot
                rigid_nodes.append(mesh.node)
                slot += 1
            for pi, prim in enumerate(mesh.primitives):
                n = prim.n_vertices
                self.slices[(mi, pi)] = slice(start, start + n)
                positions.append(prim.positions)
                normals.append(
                    prim.normals
                    if prim.normals is not None
                    else smooth_normals(prim.positions, prim.indices)
                )
                idx = np.arange(start, start + n, dtype=np.intp)
                if mesh.skin is not None and prim.joints is not None and prim.weights is not None:
                    k = prim.joints.shape[1]
                    rows.append(np.repeat(idx, k))
                    cols.append((prim.joints + skin_offset[mesh.skin]).reshape(-1))
                    vals.append(prim.weights.reshape(-1))
                else:
                    rows.append(idx)
                    cols.append(np.full(n, rigid_slot if rigid_slot >= 0 else 0, dtype=np.intp))
                    vals.append(np.ones(n, dtype=np.float32))
                for ti, target in enumerate(prim.targets[: len(mesh.target_names)]):
                    moved = np.any(target.positions != 0, axis=1)
                    if target.normals is not None:
                        moved |= np.any(target.normals != 0, axis=1)
                    local = np.flatnonzero(moved)
                    if local.size:
                        per_target.setdefault(self.target_ids[(mi, ti)], []).append(
                            (
                                local + start,
                                target.positions[local],
                                None if target.normals is None else target.normals[local],
                            )
                        )
                start += n
        self.n_vertices = start
        self.base_positions: Float32Array = (
            np.concatenate(positions).astype(np.float32)
            if positions
            else np.zeros((0, 3), np.float32)
        )
        self.base_normals: Float32Array = (
            np.concatenate(normals).astype(np.float32) if normals else np.zeros((0, 3), np.float32)
        )
        self.n_slots = max(slot, 1)
        w = sp.csr_matrix(
            (
                np.concatenate(vals) if vals else np.zeros(0, np.float32),
                (
                    np.concatenate(rows) if rows else np.zeros(0, np.intp),
                    np.concatenate(cols) if cols else np.zeros(0, np.intp),
                ),
            ),
            shape=(self.n_vertices, self.n_slots),
            dtype=np.float32,
        )
        w.sum_duplicates()
        w.eliminate_zeros()
        self._weights = w
        self._skins = [(np.asarray(s.joints), s.inverse_bind) for s in character.skins]
        self._rigid_nodes = np.asarray(rigid_nodes, dtype=np.intp)
        self.default_weights: FloatArray = np.asarray(default, dtype=np.float64)
        self._targets: dict[int, _Target] = {}
        for tid, parts in per_target.items():
            dn = [p[2] for p in parts]
            self._targets[tid] = _Target(
                np.concatenate([p[0] for p in parts]),
                np.concatenate([p[1] for p in parts]).astype(np.float32),
                None
                if any(d is None for d in dn)
                else np.concatenate([d for d in dn if d is not None]).astype(np.float32),
            )
        self._by_name: dict[str, list[int]] = {}
        for (mi, ti), tid in self.target_ids.items():
            self._by_name.setdefault(character.meshes[mi].target_names[ti], []).append(tid)
        self._layout_cache: dict[ChannelLayout, list[tuple[int, str]]] = {}
        self._pos = np.empty((self.n_vertices, 3), np.float32)
        self._nrm = np.empty((self.n_vertices, 3), np.float32)

    # ------------------------------------------------------------------ morph weights
    @property
    def n_targets(self) -> int:
        """Number of morph targets over every mesh (rows of :meth:`target_weights`)."""
        return int(self.default_weights.size)

    def _morph_plan(self, layout: ChannelLayout) -> list[tuple[int, str]]:
        plan = self._layout_cache.get(layout)
        if plan is None:
            exprs = self.character.expressions
            plan = []
            for i, name in enumerate(layout.morphs):
                if name in exprs:
                    plan.append((i, "expression"))
                elif name in self._by_name:
                    plan.append((i, "target"))
            self._layout_cache[layout] = plan
        return plan

    def target_weights(self, pose: Pose) -> FloatArray:
        """Return ``(n_targets,)`` morph target weights for a pose (see the module notes)."""
        out = self.default_weights.copy()
        exprs = self.character.expressions
        names = pose.layout.morphs
        values: dict[str, float] = {}
        for i, kind in self._morph_plan(pose.layout):
            if not pose.morph_mask[i]:
                continue
            name = names[i]
            w = float(pose.weights[i])
            if kind == "target":
                out[self._by_name[name]] = w
            else:
                v = min(max(w, 0.0), 1.0)
                if exprs[name].is_binary:
                    v = 1.0 if v > 0.5 else 0.0
                values[name] = v
        if not values:
            return out
        factor = dict.fromkeys(_GROUPS, 1.0)
        for g in _GROUPS:
            blend = 0.0
            for name, v in values.items():
                e = exprs[name]
                mode = {
                    "blink": e.override_blink,
                    "lookAt": e.override_look_at,
                    "mouth": e.override_mouth,
                }[g]
                if mode is Override.BLOCK and v > 0.0:
                    factor[g] = 0.0
                elif mode is Override.BLEND:
                    blend += v
            factor[g] = min(factor[g], 1.0 - min(max(blend, 0.0), 1.0))
        for g, members in _GROUPS.items():
            if factor[g] >= 1.0:
                continue
            for name in members:
                if name in values:
                    values[name] = 0.0 if exprs[name].is_binary else values[name] * factor[g]
        for name, v in values.items():
            if v == 0.0:
                continue
            for b in exprs[name].binds:
                out[self.target_ids[(b.mesh, b.index)]] += v * b.weight
        return out

    # ------------------------------------------------------------------ deformation
    def joint_matrices(self, node_globals: FloatArray) -> Float32Array:
        """Return the ``(n_slots, 12)`` float32 slot matrices (3×4, column-major) for globals."""
        parts = [node_globals[joints] @ ibm for joints, ibm in self._skins]
        if self._rigid_nodes.size:
            parts.append(node_globals[self._rigid_nodes])
        if not parts:
            parts.append(np.eye(4)[None])
        mats = np.concatenate(parts)
        return np.ascontiguousarray(
            mats[:, :3, :].transpose(0, 2, 1).reshape(-1, 12), dtype=np.float32
        )

    def deform(
        self, node_globals: FloatArray, target_weights: FloatArray | None = None
    ) -> tuple[Float32Array, Float32Array]:
        """Return deformed ``(positions, normals)``, each ``(n_vertices, 3)`` float32.

        Parameters
        ----------
        node_globals
            ``(n_nodes, 4, 4)`` global node matrices in character space (from
            :meth:`Skeleton.pose_globals` or :meth:`Skeleton.global_matrices`).
        target_weights
            ``(n_targets,)`` morph weights (default: the meshes' default weights).

        The returned arrays are reused by the next call; copy them to keep them.
        """
        base_p, base_n = self.base_positions, self.base_normals
        weights = self.default_weights if target_weights is None else target_weights
        active = [(tid, float(weights[tid])) for tid in self._targets if weights[tid] != 0.0]
        if active:
            src_p = base_p.copy()
            src_n = base_n.copy()
            for tid, w in active:
                t = self._targets[tid]
                src_p[t.rows] += np.float32(w) * t.dpos
                if t.dnrm is not None:
                    src_n[t.rows] += np.float32(w) * t.dnrm
        else:
            src_p, src_n = base_p, base_n
        blended = self._weights @ self.joint_matrices(node_globals)
        pos, nrm = self._pos, self._nrm
        x, y, z = src_p[:, 0:1], src_p[:, 1:2], src_p[:, 2:3]
        np.multiply(blended[:, 0:3], x, out=pos)
        pos += blended[:, 3:6] * y
        pos += blended[:, 6:9] * z
        pos += blended[:, 9:12]
        x, y, z = src_n[:, 0:1], src_n[:, 1:2], src_n[:, 2:3]
        np.multiply(blended[:, 0:3], x, out=nrm)
        nrm += blended[:, 3:6] * y
        nrm += blended[:, 6:9] * z
        length = np.sqrt(np.einsum("ij,ij->i", nrm, nrm))
        np.maximum(length, np.float32(1e-12), out=length)
        nrm /= length[:, None]
        return pos, nrm

    def deform_pose(self, pose: Pose) -> tuple[Float32Array, Float32Array]:
        """Deform for a pose (joints by the convention, morphs/expressions; root not applied)."""
        globals_ = self.character.skeleton.pose_globals(pose)
        return self.deform(globals_, self.target_weights(pose))

    def primitive_view(self, arr: Float32Array, mesh: int, primitive: int) -> Float32Array:
        """Return the rows of a concatenated vertex array belonging to one primitive."""
        return arr[self.slices[(mesh, primitive)]]
