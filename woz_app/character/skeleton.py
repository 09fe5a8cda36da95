"""A character's node hierarchy with its skin joints and humanoid map: :class:`Skeleton`.

A :class:`Skeleton` holds **every node** of a model's scene (glTF nodes, or BVH joints), because
joints may hang below non-joint nodes (a root with a Z-up matrix, an armature object) and
unskinned meshes may hang below joints (a sword on a hand).  It singles out

* ``joints``: the skin joints, as node indices in *skin order* (the first skin's
  ``joints`` list, then the joints of further skins that are new, in their order);
* ``humanoid``: VRM humanoid bone name → node index.

Rest data are the file's local TRS per node.  ``root_matrix`` is a fixed transform above the
scene roots that takes the file's scene space to the *character space* of ``docs/conventions.md``
(+Y up, facing +Z): identity for glTF and VRM 1.0, a 180° turn about +Y for VRM 0.x (which faces
−Z).  All global matrices and rotations here are in character space.

Pose convention (``docs/conventions.md``): a Pose joint rotation ``q`` is rest-relative and
expressed in the joint's world-aligned rest frame; with ``G`` the node's global rest rotation and
``L`` its local rest rotation the local rotation applied is ``L · (G⁻¹ · q · G)``.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from woz_app.character.errors import CharacterError
from woz_app.errors import InputLimitError
from woz_app.limits import Limits, current_limits
from woz_app.motion import quat
from woz_app.motion.arrays import FloatArray, IntArray
from woz_app.motion.pose import ChannelLayout, Pose

__all__ = ["LocalTRS", "Skeleton", "node_depths"]


@dataclass(frozen=True, eq=False)
class LocalTRS:
    """Local transforms of every node of a skeleton (arrays owned by the holder).

    Attributes
    ----------
    translations
        ``(n_nodes, 3)`` metres, in the parent's frame.
    rotations
        ``(n_nodes, 4)`` unit quaternions ``(x, y, z, w)``.
    scales
        ``(n_nodes, 3)``.
    """

    translations: FloatArray
    rotations: FloatArray
    scales: FloatArray

    def copy(self) -> LocalTRS:
        """Return a deep copy (for writing animated values into)."""
        return LocalTRS(self.translations.copy(), self.rotations.copy(), self.scales.copy())


class Skeleton:
    """A node hierarchy with rest transforms, skin joints and a humanoid map.

    Parameters
    ----------
    names
        Unique node names, in node order.
    parents
        Parent node index per node, ``-1`` for a scene root.  Cycles are an error.
    translations, rotations, scales
        Rest local TRS per node: ``(n, 3)``, ``(n, 4)`` ``(x, y, z, w)``, ``(n, 3)``;
        rotations and scales default to identity and ones.
    joints
        Node indices of the skin joints in skin order (default: every node, as for BVH).
    humanoid
        VRM humanoid bone name → node index (default: none).
    root_matrix
        ``(4, 4)`` transform above the scene roots (file space → character space; default
        identity).
    limits
        The resource limits (default: :func:`~woz_app.limits.current_limits`): the rest global
        matrices must stay within ``max_coordinate``.

    Raises
    ------
    CharacterError
        On mismatched shapes, duplicate names, out-of-range indices, a parent cycle or
        non-finite rest data.
    InputLimitError
        A rest global matrix entry beyond ``max_coordinate`` (scales or translations that
        compound down a deep chain).
    """

    def __init__(
        self,
        names: Sequence[str],
        parents: npt.ArrayLike,
        translations: npt.ArrayLike,
        rotations: npt.ArrayLike | None = None,
        scales: npt.ArrayLike | None = None,
        *,
        joints: Iterable[int] | None = None,
        humanoid: Mapping[str, int] | None = None,
        root_matrix: npt.ArrayLike | None = None,
        limits: Limits | None = None,
    ) -> None:
        self.names: tuple[str, ...] = tuple(names)
        n = len(self.names)
        self.index: dict[str, int] = {name: i for i, name in enumerate(self.names)}
        if len(self.index) != n:
            raise CharacterError("skeleton: duplicate node names")
        self.parents: IntArray = np.asarray(parents, dtype=np.intp).reshape(-1)
        t = np.asarray(translations, dtype=np.float64).reshape(n, 3)
        r = (
            np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
            if rotations is None
            else quat.normalize(np.asarray(rotations, dtype=np.float64).reshape(n, 4))
        )
        s = np.ones((n, 3)) if scales is None else np.asarray(scales, np.float64).reshape(n, 3)
        self.rest = LocalTRS(t, r, s)
        if self.parents.shape != (n,) or np.any(self.parents < -1) or np.any(self.parents >= n):
            raise CharacterError("skeleton: parent indices out of range")
        self.joints: tuple[int, ...] = tuple(range(n)) if joints is None else tuple(joints)
        for j in self.joints:
            if not 0 <= j < n:
                raise CharacterError(f"skeleton: joint node {j} out of range (0..{n - 1})")
        self.humanoid: dict[str, int] = dict(humanoid or {})
        for bone, node in self.humanoid.items():
            if not 0 <= node < n:
                raise CharacterError(f"skeleton: humanoid bone '{bone}' node {node} out of range")
        self.root_matrix: FloatArray = (
            np.eye(4) if root_matrix is None else np.asarray(root_matrix, np.float64).reshape(4, 4)
        )
        for label, arr in (("translations", t), ("rotations", r), ("scales", s)):
            if not np.all(np.isfinite(arr)):
                raise CharacterError(f"skeleton: rest {label} contain non-finite numbers")
        self._levels = _depth_levels(self.parents)
        self.rest_local: FloatArray = quat.compose_trs(t, r, s)
        """``(n, 4, 4)`` rest local matrices."""
        self.rest_global: FloatArray = self.global_matrices(self.rest)
        """``(n, 4, 4)`` rest global matrices in character space."""
        _check_globals(self.rest_global, self.names, limits or current_limits())
        self.rest_global_rotation: FloatArray = quat.rotation_of(self.rest_global)
        """``(n, 4)`` rotation parts of the rest global matrices (``G`` of the convention)."""
        # L · G⁻¹ per node, so that local = (L·G⁻¹) · q · G
        self._pre: FloatArray = quat.mul(self.rest.rotations, quat.conj(self.rest_global_rotation))
        self._layout_cache: dict[ChannelLayout, tuple[IntArray, IntArray]] = {}

    # ------------------------------------------------------------------ names
    @property
    def n_nodes(self) -> int:
        """Number of nodes."""
        return len(self.names)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Names of the skin joints in skin order."""
        return tuple(self.names[j] for j in self.joints)

    @property
    def humanoid_names(self) -> dict[str, str]:
        """Humanoid bone name → node name."""
        return {bone: self.names[node] for bone, node in self.humanoid.items()}

    @property
    def joint_parents(self) -> IntArray:
        """Per joint (skin order), the index *into* ``joints`` of its nearest joint ancestor.

        ``-1`` where no ancestor is a joint.
        """
        pos = np.full(self.n_nodes, -1, dtype=np.intp)
        pos[list(self.joints)] = np.arange(len(self.joints))
        # nearest joint ancestor of every node, parents first (linear in the nodes)
        nearest = np.full(self.n_nodes, -1, dtype=np.intp)
        for nodes, parents in self._levels[1:]:
            nearest[nodes] = np.where(pos[parents] >= 0, parents, nearest[parents])
        found = nearest[list(self.joints)]
        return np.where(found >= 0, pos[found], -1).astype(np.intp)

    def node(self, name: str) -> int | None:
        """Return the node a Pose channel name drives: a humanoid bone first, then a node name."""
        found = self.humanoid.get(name)
        if found is not None:
            return found
        return self.index.get(name)

    def children(self, node: int) -> list[int]:
        """Return the child node indices of ``node`` (``-1``: the scene roots)."""
        return [int(i) for i in np.flatnonzero(self.parents == node)]

    # ------------------------------------------------------------------ evaluation
    def global_matrices(self, local: LocalTRS | FloatArray) -> FloatArray:
        """Return ``(n, 4, 4)`` global matrices in character space.

        Parameters
        ----------
        local
            Local TRS per node, or ``(n, 4, 4)`` local matrices.
        """
        mats = (
            quat.compose_trs(local.translations, local.rotations, local.scales)
            if isinstance(local, LocalTRS)
            else local
        )
        out = np.empty_like(mats)
        for level, (nodes, parents) in enumerate(self._levels):
            if level == 0:
                out[nodes] = self.root_matrix @ mats[nodes]
            else:
                out[nodes] = out[parents] @ mats[nodes]
        return out

    def _pose_index(self, layout: ChannelLayout) -> tuple[IntArray, IntArray]:
        cached = self._layout_cache.get(layout)
        if cached is None:
            chans: list[int] = []
            nodes: list[int] = []
            for i, name in enumerate(layout.joints):
                node = self.node(name)
                if node is not None:
                    chans.append(i)
                    nodes.append(node)
            cached = (np.asarray(chans, dtype=np.intp), np.asarray(nodes, dtype=np.intp))
            self._layout_cache[layout] = cached
        return cached

    def local_rotations(self, pose: Pose, base: FloatArray | None = None) -> FloatArray:
        """Return ``(n, 4)`` local rotations with the pose's joint rotations applied.

        Every joint the pose defines and this skeleton has (by humanoid bone name, else node
        name) gets ``L · (G⁻¹ · q · G)``; other nodes keep ``base`` (default: the rest
        rotations).  The pose's root channels are not applied here.
        """
        out = (self.rest.rotations if base is None else base).copy()
        chans, nodes = self._pose_index(pose.layout)
        if chans.size:
            defined = pose.joint_mask[chans]
            c, nd = chans[defined], nodes[defined]
            if c.size:
                q = pose.rotations[c]
                out[nd] = quat.mul(quat.mul(self._pre[nd], q), self.rest_global_rotation[nd])
        return out

    def local_from_pose(self, pose: Pose) -> LocalTRS:
        """Return the local TRS of every node for a pose (rest translations and scales)."""
        return LocalTRS(self.rest.translations, self.local_rotations(pose), self.rest.scales)

    def pose_globals(self, pose: Pose) -> FloatArray:
        """Return ``(n, 4, 4)`` global matrices (character space, root not applied)."""
        return self.global_matrices(self.local_from_pose(pose))

    def world_rotation_delta(self, node: int, local_rotations: FloatArray) -> FloatArray:
        """Return the world-aligned rotation ``Q`` with ``world(node) = Q · G_node`` (``(4,)``).

        For local rotations from :meth:`local_rotations` this is the product of the pose
        rotations down the chain (a check of the convention, also used by gaze).
        """
        mats = self.global_matrices(
            LocalTRS(self.rest.translations, local_rotations, self.rest.scales)
        )
        world = quat.rotation_of(mats[node])
        return quat.mul(world, quat.conj(self.rest_global_rotation[node]))

    def __repr__(self) -> str:
        return (
            f"Skeleton({self.n_nodes} nodes, {len(self.joints)} joints, "
            f"{len(self.humanoid)} humanoid bones)"
        )


def node_depths(parents: npt.ArrayLike) -> IntArray:
    """Return each node's depth (roots 0) for a parent array (``-1`` = root).

    Iterative and linear in the number of nodes, whatever the order of the nodes or the depth
    of the tree.

    Raises
    ------
    CharacterError
        A parent index out of range, or a parent cycle.
    """
    par = np.asarray(parents, dtype=np.intp).reshape(-1)
    n = par.shape[0]
    if n and (par.min() < -1 or par.max() >= n):
        raise CharacterError("skeleton: parent indices out of range")
    depth = np.full(n, -1, dtype=np.intp)
    for i in range(n):
        if depth[i] >= 0:
            continue
        chain: list[int] = []
        on_chain: set[int] = set()
        j = i
        while j >= 0 and depth[j] < 0:
            if j in on_chain:
                raise CharacterError(f"skeleton: node {i} is part of a parent cycle")
            on_chain.add(j)
            chain.append(j)
            j = int(par[j])
        d = -1 if j < 0 else int(depth[j])
        for k in reversed(chain):
            d += 1
            depth[k] = d
    return depth


def _depth_levels(parents: IntArray) -> list[tuple[IntArray, IntArray]]:
    """Group nodes by depth: ``[(nodes, their parents), ...]`` from the roots down."""
    depth = node_depths(parents)
    if depth.size == 0:
        return []
    order = np.argsort(depth, kind="stable")
    bounds = np.searchsorted(depth[order], np.arange(int(depth.max()) + 2))
    levels: list[tuple[IntArray, IntArray]] = []
    for d in range(int(depth.max()) + 1):
        nodes = order[bounds[d] : bounds[d + 1]].astype(np.intp)
        levels.append((nodes, parents[nodes]))
    return levels


def _check_globals(mats: FloatArray, names: Sequence[str], limits: Limits) -> None:
    """Raise when rest global matrices are non-finite or beyond ``max_coordinate``."""
    if mats.size == 0:
        return
    finite = np.all(np.isfinite(mats), axis=(1, 2))
    if not np.all(finite):
        node = int(np.flatnonzero(~finite)[0])
        raise CharacterError(
            f"skeleton: the rest transform of node '{names[node][:80]}' is not finite "
            "(scales or translations compound beyond the range of numbers)"
        )
    size = np.max(np.abs(mats), axis=(1, 2))
    if float(size.max()) > limits.max_coordinate:
        node = int(np.argmax(size))
        raise InputLimitError(
            f"skeleton: the rest transform of node '{names[node][:80]}' has an entry of "
            f"{float(size[node]):g}, more than the limit max_coordinate={limits.max_coordinate}; "
            + Limits.how_to_raise("max_coordinate")
        )
