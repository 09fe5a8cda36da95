"""CPU deformation: morph targets then linear blend skinning, vectorised with numpy/scipy.

:class:`Deformer` concatenates every primitive of a character into one float32 vertex buffer
and precomputes

* a sparse ``(n_vertices, n_slots)`` weight matrix: one slot per (skin, joint) and one per
  rigid (unskinned) mesh node, so a frame's blended matrices are one sparse × dense product;
* per morph target, the vertices it moves and their position/normal deltas (rows that are
  zero everywhere are dropped), so only active targets cost anything; with more than two
  active targets all deltas go through one sparse ``(6·n_vertices, n_targets)`` product
  instead (cheaper than many scattered adds; zero-weight columns cost one multiply
  per stored delta).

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
from woz_app.motion.arrays import FloatArray, IntArray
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


_BLOCK = 4096
"""Vertices per block of the blended-matrix transpose."""

_LOOP_TARGETS = 2
"""Up to this many active targets are added one by one; more go through one sparse product."""


@dataclass(frozen=True, eq=False)
class _Target:
    """Deltas of one target as ``(3, k)`` SoA over ``rows`` (a slice when dense enough)."""

    rows: IntArray | slice
    dpos: Float32Array
    dnrm: Float32Array | None


def _compact(rows: IntArray, dpos: Float32Array, dnrm: Float32Array | None) -> _Target:
    """Use a slice over the span of ``rows`` when at least half of it moves (faster adds)."""
    if rows.size and (rows[-1] - rows[0] + 1) <= 2 * rows.size:
        lo, hi = int(rows[0]), int(rows[-1]) + 1
        local = rows - lo
        p = np.zeros((3, hi - lo), np.float32)
        p[:, local] = dpos
        n = None
        if dnrm is not None:
            n = np.zeros((3, hi - lo), np.float32)
            n[:, local] = dnrm
        return _Target(slice(lo, hi), p, n)
    return _Target(rows, dpos, dnrm)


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
            self._targets[tid] = _compact(
                np.concatenate([p[0] for p in parts]),
                np.ascontiguousarray(np.concatenate([p[1] for p in parts]).T, dtype=np.float32),
                None
                if any(d is None for d in dn)
                else np.ascontiguousarray(
                    np.concatenate([d for d in dn if d is not None]).T, dtype=np.float32
                ),
            )
        self._morph = self._morph_matrix()
        self._by_name: dict[str, list[int]] = {}
        for (mi, ti), tid in self.target_ids.items():
            self._by_name.setdefault(character.meshes[mi].target_names[ti], []).append(tid)
        self._layout_cache: dict[ChannelLayout, list[tuple[int, str]]] = {}
        # (axis, position|normal, vertex): each axis row of both attributes is contiguous
        self._soa = np.ascontiguousarray(
            np.stack([self.base_positions.T, self.base_normals.T], axis=1), dtype=np.float32
        )
        self._out = np.empty((3, 2, self.n_vertices), np.float32)
        self._tmp2 = np.empty((2, self.n_vertices), np.float32)
        self._tmp = np.empty(self.n_vertices, np.float32)
        self._blended = np.empty((12, self.n_vertices), np.float32)

    def _morph_matrix(self) -> sp.csr_matrix:
        """Return the sparse ``(6 n, n_targets)`` delta matrix laid out like ``_soa``.

        Row ``axis · 2n + attribute · n + vertex`` (attribute 0 = position, 1 = normal).
        """
        n, t_count = self.n_vertices, max(self.n_targets, 1)
        rows: list[IntArray] = []
        cols: list[IntArray] = []
        vals: list[Float32Array] = []
        for tid, t in self._targets.items():
            r = np.arange(t.rows.start, t.rows.stop) if isinstance(t.rows, slice) else t.rows
            for attr, d in ((0, t.dpos), (1, t.dnrm)):
                if d is None:
                    continue
                for axis in range(3):
                    nz = np.flatnonzero(d[axis])
                    rows.append(axis * 2 * n + attr * n + r[nz])
                    cols.append(np.full(nz.size, tid, dtype=np.intp))
                    vals.append(d[axis][nz])
        return sp.csr_matrix(
            (
                np.concatenate(vals) if vals else np.zeros(0, np.float32),
                (
                    np.concatenate(rows) if rows else np.zeros(0, np.intp),
                    np.concatenate(cols) if cols else np.zeros(0, np.intp),
                ),
            ),
            shape=(6 * n, t_count),
            dtype=np.float32,
        )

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

        The returned arrays are ``(n, 3)`` views of internal structure-of-arrays buffers,
        reused by the next call; copy them to keep them.
        """
        weights = self.default_weights if target_weights is None else target_weights
        active = [(tid, float(weights[tid])) for tid in self._targets if weights[tid] != 0.0]
        n = self.n_vertices
        if len(active) > _LOOP_TARGETS:
            # many active targets: one sparse mat-vec for every position and normal delta
            w32 = np.zeros(self._morph.shape[1], np.float32)
            w32[: weights.size] = weights
            src = self._soa + (self._morph @ w32).reshape(3, 2, n)
        elif active:
            src = self._soa.copy()
            for tid, w in active:
                t = self._targets[tid]
                src[:, 0, t.rows] += np.float32(w) * t.dpos
                if t.dnrm is not None:
                    src[:, 1, t.rows] += np.float32(w) * t.dnrm
        else:
            src = self._soa
        # blended 3x4 per vertex, column-major, transposed to (12, n) so every row is contiguous
        rows_first = self._weights @ self.joint_matrices(node_globals)
        blended = self._blended
        for start in range(0, n, _BLOCK):  # blocked transpose: stays in cache
            blended[:, start : start + _BLOCK] = rows_first[start : start + _BLOCK].T
        out, tmp = self._out, self._tmp2
        for r in range(3):
            o = out[r]  # (2, n): row r of the positions and of the normals
            np.multiply(blended[r], src[0], out=o)
            np.multiply(blended[3 + r], src[1], out=tmp)
            o += tmp
            np.multiply(blended[6 + r], src[2], out=tmp)
            o += tmp
            out[r, 0] += blended[9 + r]
        nrm = out[:, 1]
        length = self._tmp
        np.multiply(nrm[0], nrm[0], out=length)
        length += nrm[1] * nrm[1]
        length += nrm[2] * nrm[2]
        np.sqrt(length, out=length)
        np.maximum(length, np.float32(1e-12), out=length)
        nrm /= length
        return out[:, 0].T, nrm.T

    def deform_pose(self, pose: Pose) -> tuple[Float32Array, Float32Array]:
        """Deform for a pose (joints by the convention, morphs/expressions; root not applied)."""
        globals_ = self.character.skeleton.pose_globals(pose)
        return self.deform(globals_, self.target_weights(pose))

    def primitive_view(self, arr: Float32Array, mesh: int, primitive: int) -> Float32Array:
        """Return the rows of a concatenated vertex array belonging to one primitive."""
        return arr[self.slices[(mesh, primitive)]]
