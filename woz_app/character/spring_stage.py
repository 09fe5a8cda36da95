"""VRM spring bones as a secondary :class:`~woz_app.character.pose_stages.PoseStage`.

:class:`SpringBoneStage` simulates a character's :class:`~woz_app.character.spring_bones.
SpringBones` with the Verlet scheme of the VRMC_springBone 1.0 specification (its
non-normative "SpringBone Algorithm"), per joint, from the root of each chain down:

1. ``next = cur + (cur − prev)·(1 − drag) + R·axis·stiffness·Δt + gravityDir·gravityPower·Δt``,
   with ``R`` the world rotation of the joint's *driving* local rotation under its parent's
   *current* (already simulated) world rotation, ``axis`` the rest direction to the tail;
2. ``next`` is put back at the bone length from the joint's head;
3. each collider of the chain's groups (sphere, or capsule: the segment ``offset → tail``) whose
   radius plus the joint's ``hitRadius`` reaches ``next`` pushes it out to touch with the length
   kept (the specification's push then length constraint, solved exactly: the nearest point
   where the two spheres meet; the deepest collider first, two rounds);
4. the joint turns from its rest direction to ``next`` (``L · fromTo(axis, to)``), which moves
   the heads of the joints below it.

Time
----
The state advances in fixed steps of ``step`` seconds (default :data:`REFERENCE_STEP` = 1/60 s,
the frame rate spring parameters are authored at in UniVRM and three-vrm, whose per-frame
formulas are frame-rate dependent) on a grid starting at the first time the stage sees after
a reset.  A different ``step`` rescales the parameters so that the same continuous motion is
approximated: per step, inertia ``(1 − drag)^(step/ref)`` and forces ``· step²/ref``.

* The *driving* data a step needs — the world transforms of the nodes the chains hang from, of
  the collider nodes and of the center nodes — are **interpolated linearly** between the two
  samples that bracket the step (translation and scale lerp; rotation lerp made orthonormal
  again, within about 1e-6 rad of a slerp for the few degrees between samples).  A driver that
  moves linearly in time (a head translating at constant speed) therefore gives the same steps,
  and the same poses at common times, whatever rate the stage is sampled at.  The driving pose's
  own rotations of the spring joints (and of nodes skipped between two joints) are **held** at
  the newest sample.
* The pose at a time ``t`` between two grid steps is the last committed step blended by the
  fraction ``α`` towards one *provisional* step taken with the drivers at ``t`` (not committed;
  fused with the walk that turns the joints, so its heads are the displayed ones), so a 90 Hz
  desk sees smooth motion from a 60 Hz simulation with no added lag.
* The first call after construction or :meth:`reset` puts every tail at its driven rest
  position (the returned pose is the driving pose); an earlier ``t`` than the last starts over;
  a jump forward of more than ``max_gap`` seconds simulates only the last ``max_gap`` seconds,
  with the new pose held (a paused desk does not simulate minutes).

World space includes the pose's root channels (``T(root_position)·R(root_rotation)``), so
walking and turning swing the hair.  Lengths: the hit and collider radii are scaled by their
node's world scale (the unit factor included); stiffness and gravity are metres per step as the
specification writes them.

Cost
----
Joints are walked level by level (all joints at one depth, over all chains, in one set of numpy
operations), so the cost grows with the depth of the deepest chain, not with the number of
chains.  Node scales are taken as uniform (the mean of a node's scale); non-uniform scales on
spring joints are not modelled.

Not implemented: VRMC_springBone_extended_collider (inside and plane colliders), UniVRM's
runtime options (wind, external forces), chains hanging from a joint of *another* chain follow
that joint's driven (not simulated) transform.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

import numpy as np

from woz_app.character.model import Character
from woz_app.character.pose_stages import PoseStage, with_joint_rotations
from woz_app.character.skeleton import LocalTRS
from woz_app.character.spring_bones import LEAF_TAIL_M
from woz_app.motion import quat
from woz_app.motion.arrays import FloatArray, IntArray
from woz_app.motion.pose import BoolArray, ChannelLayout, Pose

__all__ = ["MAX_GAP_S", "REFERENCE_STEP", "SpringBoneStage", "spring_bone_stages"]

REFERENCE_STEP: Final = 1.0 / 60.0
"""The step (seconds) the per-step formulas of the specification are taken at."""
MAX_GAP_S: Final = 2.0
"""Longest stretch of time (seconds) one call simulates; more is cut to this."""
_EPS: Final = 1e-12


_EYE: Final = np.eye(3)

Frames = tuple[FloatArray, FloatArray, FloatArray]
"""World frames as ``(rotation (n, 3, 3), position (n, 3), uniform scale (n, 1))``."""


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    out: FloatArray = a[:, [1, 2, 0]] * b[:, [2, 0, 1]] - a[:, [2, 0, 1]] * b[:, [1, 2, 0]]
    return out


def _mv(m: FloatArray, v: FloatArray) -> FloatArray:
    """Matrix–vector products of stacks ``(k, 3, 3)`` and ``(k, 3)``."""
    out: FloatArray = (m @ v[:, :, None])[:, :, 0]
    return out


def _place(frames: Frames, index: IntArray, local: FloatArray) -> FloatArray:
    """World positions of points ``local`` (``(k, 3)``) in the frames ``index``."""
    rot, pos, sc = frames
    return pos[index] + sc[index] * _mv(rot[index], local)


class _Drivers:
    """World frames of the driving nodes at one sample: rotation, position, uniform scale."""

    __slots__ = ("frames",)

    def __init__(self, frames: Frames) -> None:
        self.frames = frames

    def at(self, other: _Drivers, w: float) -> Frames:
        """Frames a fraction ``w`` of the way from ``self`` to ``other``.

        Positions and scales are lerped; rotations are lerped and made orthonormal again
        by two Newton steps of the polar decomposition (``R ← 1.5·R − 0.5·R·Rᵀ·R``), which
        for the few degrees between two samples agrees with a slerp to about 1e-6 rad and
        keeps equal ends exactly equal.
        """
        if w >= 1.0:
            return other.frames
        if w <= 0.0:
            return self.frames
        r0, p0, s0 = self.frames
        r1, p1, s1 = other.frames
        r = r0 + (r1 - r0) * w
        for _ in range(2):
            r = 1.5 * r - 0.5 * (r @ np.swapaxes(r, 1, 2) @ r)
        return r, p0 + (p1 - p0) * w, s0 + (s1 - s0) * w


def _constrain(nxt: FloatArray, head: FloatArray, length: FloatArray) -> FloatArray:
    """Put each ``nxt`` at ``length`` from its ``head`` (same direction)."""
    d = nxt - head
    norm = np.sqrt(np.einsum("ij,ij->i", d, d))[:, None]
    out: FloatArray = head + d * (length / np.maximum(norm, _EPS))
    return out


def _collide(
    nxt: FloatArray,
    head: FloatArray,
    length: FloatArray,
    pairs: tuple[IntArray, IntArray],
    colliders: tuple[FloatArray, FloatArray, FloatArray],
    hit: FloatArray,
) -> tuple[FloatArray, bool]:
    """Move the tails that reach into a collider onto its surface, keeping the bone length.

    ``pairs`` ``(pj, pc)``: tail ``pj`` against collider ``pc``; ``colliders``: the segment
    ends ``(k, 3)`` (equal for a sphere) and radii; ``hit``: the tails' radii; ``length``
    ``(k, 1)``.  Per tail only the deepest collider counts; it is treated as a sphere around
    its closest point, and the tail goes to the nearest point of the circle where that sphere
    (its radius plus the hit radius) meets the bone's sphere around ``head`` — the
    specification's push-out followed by its length constraint, solved in one go.  A bone
    wholly inside a collider points straight away from it.  Returns the new tails and
    whether any moved.
    """
    pj, pc = pairs
    cw, ct, cr = colliders
    x = nxt[pj]
    a = cw[pc]
    ab = ct[pc] - a
    ab2 = np.einsum("ij,ij->i", ab, ab)
    s = np.clip(np.einsum("ij,ij->i", x - a, ab) / np.maximum(ab2, _EPS), 0.0, 1.0)
    closest = a + ab * s[:, None]
    delta = x - closest
    pen = cr[pc] + hit[pj] - np.sqrt(np.einsum("ij,ij->i", delta, delta))
    inside = pen > 0.0
    if not inside.any():
        return nxt, False
    deepest = np.full(nxt.shape[0], -np.inf)
    np.maximum.at(deepest, pj, pen)
    sel = np.flatnonzero(inside & (pen >= deepest[pj]))
    _, first = np.unique(pj[sel], return_index=True)
    sel = sel[first]
    j = pj[sel]
    h = head[j]
    big_r = cr[pc[sel]] + hit[j]
    ell = length[j, 0]
    e = closest[sel] - h
    dist = np.sqrt(np.einsum("ij,ij->i", e, e))
    e = e / np.maximum(dist, _EPS)[:, None]
    along = (ell * ell + dist * dist - big_r * big_r) / (2.0 * np.maximum(dist, _EPS))
    rho2 = ell * ell - along * along
    rel = x[sel] - h
    perp = rel - e * np.einsum("ij,ij->i", rel, e)[:, None]
    pn = np.sqrt(np.einsum("ij,ij->i", perp, perp))
    lost = pn < 1e-12  # the tail right above the centre: any side will do
    if lost.any():
        side = np.where(np.abs(e[lost, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
        perp[lost] = _cross(e[lost], side)
        pn[lost] = np.linalg.norm(perp[lost], axis=1)
    perp /= pn[:, None]
    swallowed = (rho2 < 0.0) | (dist < _EPS)
    placed = h + e * along[:, None] + perp * np.sqrt(np.maximum(rho2, 0.0))[:, None]
    if swallowed.any():
        placed[swallowed] = h[swallowed] - e[swallowed] * ell[swallowed, None]
    out = nxt.copy()
    out[j] = placed
    return out, True


@dataclass(frozen=True, eq=False)
class _Level:
    """The constants of the joints at one depth (rows ``a:b`` of the stage's arrays)."""

    a: int
    b: int
    up: IntArray  # driver index (level 0) or parent joint index per joint
    t_n: FloatArray  # (k, 3) rest translations
    axis: FloatArray  # (k, 3) rest directions to the tails, local
    axis_skew: FloatArray  # (k, 3, 3) cross-product matrices of ``axis``
    perp: FloatArray  # (k, 3) a unit vector perpendicular to ``axis``
    damp: FloatArray  # (k, 1) inertia factor per step
    kst: FloatArray  # (k, 1) stiffness displacement per step
    grav: FloatArray  # (k, 3) gravity displacement per step
    blen: FloatArray  # (k, 1) bone length per unit of parent scale
    hit: FloatArray  # (k,) hit radius per unit of parent scale
    s_mean: FloatArray  # (k, 1) the joint node's own (mean) scale
    pairs: tuple[IntArray, IntArray]  # (joint within the level, collider)
    fixed: BoolArray | None  # joints without a tail (never turned)
    indirect: bool  # some joint's parent joint is not its glTF parent
    cslot: IntArray  # (k,) center slot per joint (0: world)


class SpringBoneStage:
    """Spring bone simulation of one character (see the module docstring).

    Parameters
    ----------
    character
        A character whose ``spring_bones`` are not empty.
    step
        Fixed simulation step in seconds (> 0).
    max_gap
        Longest stretch of time one call simulates, in seconds.
    """

    name = "spring bones"

    def __init__(
        self, character: Character, *, step: float = REFERENCE_STEP, max_gap: float = MAX_GAP_S
    ) -> None:
        if not (math.isfinite(step) and step > 0.0 and math.isfinite(max_gap) and max_gap > 0):
            raise ValueError("SpringBoneStage: step and max_gap must be positive seconds")
        skel = character.skeleton
        self._skel = skel
        self.step = float(step)
        self.max_gap = float(max_gap)
        springs = character.spring_bones
        # ---------------------------------------------------------------- flatten, by depth
        flat: list[tuple[int, int, int]] = []  # (chain, joint in chain, flat parent)
        for ci, chain in enumerate(springs.chains):
            base = len(flat)
            for ji, joint in enumerate(chain.joints):
                flat.append((ci, ji, base + joint.parent if joint.parent >= 0 else -1))
        depth = np.zeros(len(flat), dtype=np.intp)
        for i, (_, _, p) in enumerate(flat):
            depth[i] = depth[p] + 1 if p >= 0 else 0
        order = np.argsort(depth, kind="stable").astype(np.intp)
        where = np.empty_like(order)
        where[order] = np.arange(order.size)
        joints = [springs.chains[flat[i][0]].joints[flat[i][1]] for i in order]
        chains = [flat[i][0] for i in order]
        n = len(joints)
        self.n_joints = n
        self._node: IntArray = np.array([j.node for j in joints], dtype=np.intp)
        self._parent: IntArray = np.array(
            [where[flat[i][2]] if flat[i][2] >= 0 else -1 for i in order], dtype=np.intp
        )
        sorted_depth = depth[order]
        bounds = np.searchsorted(sorted_depth, np.arange(int(sorted_depth.max(initial=0)) + 2))
        self._levels: list[tuple[int, int]] = [
            (int(bounds[d]), int(bounds[d + 1]))
            for d in range(len(bounds) - 1)
            if bounds[d + 1] > bounds[d]
        ]
        # ---------------------------------------------------------------- rest geometry
        rg = skel.rest_global
        gparent = skel.parents[self._node]
        self._t_n: FloatArray = skel.rest.translations[self._node].copy()
        self._s_n: FloatArray = skel.rest.scales[self._node].copy()
        self._s_mean: FloatArray = np.abs(self._s_n).mean(axis=1)
        tail_local = np.zeros((n, 3))
        for k, joint in enumerate(joints):
            inv = np.linalg.inv(rg[joint.node])
            if joint.tail is not None:
                tail_local[k] = (inv @ rg[joint.tail])[:3, 3]
            else:  # VRM 0.x leaf: 7 cm beyond the node, along parent → node
                here = rg[joint.node][:3, 3]
                gp = int(gparent[k])
                there = rg[gp][:3, 3] if gp >= 0 else skel.root_matrix[:3, 3]
                d = here - there
                norm = float(np.linalg.norm(d))
                d = (
                    d / norm
                    if norm > 1e-9
                    else rg[joint.node][:3, 1]
                    / max(float(np.linalg.norm(rg[joint.node][:3, 1])), 1e-12)
                )
                tail_local[k] = inv[:3, :3] @ (d * LEAF_TAIL_M)
        length = np.linalg.norm(tail_local, axis=1)
        self._active = length > 1e-9
        self._axis: FloatArray = np.where(
            self._active[:, None], tail_local / np.maximum(length, 1e-12)[:, None], [[0, 1, 0]]
        )
        self._tail_local = tail_local
        ax = self._axis
        zero = np.zeros(n)
        self._axis_skew: FloatArray = np.stack(
            [
                np.stack([zero, -ax[:, 2], ax[:, 1]], axis=1),
                np.stack([ax[:, 2], zero, -ax[:, 0]], axis=1),
                np.stack([-ax[:, 1], ax[:, 0], zero], axis=1),
            ],
            axis=1,
        ).reshape(n, 3, 3)
        other = np.where(np.abs(ax[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
        perp = _cross(ax, other) if n else np.zeros((0, 3))
        self._perp: FloatArray = perp / np.maximum(np.linalg.norm(perp, axis=1), 1e-12)[:, None]
        # bone length per unit of the head's world scale
        self._blen: FloatArray = length * self._s_mean
        # ---------------------------------------------------------------- parameters
        ratio = self.step / REFERENCE_STEP
        force = self.step * ratio  # ref·F at the reference step, F·step²/ref otherwise
        drag = np.array([j.drag for j in joints])
        self._damp: FloatArray = np.power(1.0 - np.clip(drag, 0.0, 1.0), ratio)
        self._kst: FloatArray = np.array([j.stiffness for j in joints]) * force
        self._grav: FloatArray = (
            np.array([j.gravity_dir for j in joints]).reshape(n, 3)
            * np.array([j.gravity_power for j in joints])[:, None]
            * force
        )
        self._hit: FloatArray = np.array([j.hit_radius for j in joints])
        # ---------------------------------------------------------------- drivers
        drivers: list[int] = []  # node indices; -1 = above the scene roots

        def driver(node: int) -> int:
            if node not in drivers:
                drivers.append(node)
            return drivers.index(node)

        a0, b0 = self._levels[0] if self._levels else (0, 0)
        self._anchor = np.array([driver(int(gparent[k])) for k in range(a0, b0)], dtype=np.intp)
        cols = springs.colliders
        self._c_node = np.array([driver(c.node) for c in cols], dtype=np.intp)
        self._c_off: FloatArray = np.array([c.offset for c in cols], dtype=np.float64).reshape(
            -1, 3
        )
        self._c_tail: FloatArray = np.array(
            [c.tail if c.tail is not None else c.offset for c in cols], dtype=np.float64
        ).reshape(-1, 3)
        self._c_rad: FloatArray = np.array([c.radius for c in cols], dtype=np.float64)
        centers = sorted({c.center for c in springs.chains if c.center is not None})
        self._center_d = np.array([driver(c) for c in centers], dtype=np.intp)
        center_slot = {c: i + 1 for i, c in enumerate(centers)}
        slots = [springs.chains[c].center for c in chains]
        self._cslot: IntArray = np.array(
            [0 if c is None else center_slot[c] for c in slots], dtype=np.intp
        )
        self._has_center = bool(np.any(self._cslot > 0))
        self._drivers: IntArray = np.array(drivers, dtype=np.intp)
        # collider pairs per level: (joint offset within the level, collider)
        per_chain: list[list[int]] = []
        for chain in springs.chains:
            members: dict[int, None] = {}
            for g in chain.collider_groups:
                members.update(dict.fromkeys(springs.collider_groups[g].colliders))
            per_chain.append(list(members))
        self._pairs: list[tuple[IntArray, IntArray]] = []
        for a, b in self._levels:
            pj = [k - a for k in range(a, b) for _ in per_chain[chains[k]]]
            pc = [c for k in range(a, b) for c in per_chain[chains[k]]]
            self._pairs.append((np.array(pj, dtype=np.intp), np.array(pc, dtype=np.intp)))
        # joints whose parent joint is not their node's glTF parent (nodes skipped between)
        indirect = np.array(
            [self._parent[k] >= 0 and gparent[k] != self._node[self._parent[k]] for k in range(n)],
            dtype=bool,
        )
        self._indirect_k: IntArray = np.flatnonzero(indirect).astype(np.intp)
        self._level_indirect = [bool(np.any(indirect[a:b])) for a, b in self._levels]
        skipped: list[int] = []
        for kk in self._indirect_k.tolist():
            up = int(gparent[kk])
            while up >= 0 and up != self._node[self._parent[kk]]:
                skipped.append(up)
                up = int(skel.parents[up])
        self._key_nodes: IntArray = np.concatenate(
            [self._node, np.array(skipped, dtype=np.intp)]
        ).astype(np.intp)
        self._level_fixed: list[BoolArray | None] = [
            None if np.all(self._active[a:b]) else ~self._active[a:b] for a, b in self._levels
        ]
        # ---------------------------------------------------------------- channels
        bone_of = {node: bone for bone, node in skel.humanoid.items()}
        self._names: tuple[str, ...] = tuple(
            bone_of.get(int(nd), skel.names[int(nd)]) for nd in self._node
        )
        grot = skel.rest_global_rotation[self._node]
        # pose q = G · L⁻¹ · local · G⁻¹
        self._pre: FloatArray = quat.mul(grot, quat.conj(skel.rest.rotations[self._node]))
        self._post: FloatArray = quat.conj(grot)
        self._index_cache: dict[ChannelLayout, IntArray] = {}
        self._held: tuple[FloatArray, FloatArray, Frames | None] | None = None
        self._lv: list[_Level] = [
            _Level(
                a=a,
                b=b,
                up=self._anchor if li == 0 else self._parent[a:b],
                t_n=self._t_n[a:b],
                axis=self._axis[a:b],
                axis_skew=self._axis_skew[a:b],
                perp=self._perp[a:b],
                damp=self._damp[a:b, None],
                kst=self._kst[a:b, None],
                grav=self._grav[a:b],
                blen=self._blen[a:b, None],
                hit=self._hit[a:b] * self._s_mean[a:b],
                s_mean=self._s_mean[a:b, None],
                pairs=self._pairs[li],
                fixed=self._level_fixed[li],
                indirect=self._level_indirect[li],
                cslot=self._cslot[a:b],
            )
            for li, (a, b) in enumerate(self._levels)
        ]
        self.reset()

    # ------------------------------------------------------------------ protocol
    def channels(self) -> tuple[tuple[str, ...], tuple[str, ...]]:
        """Return the spring joints' channel names (humanoid bone name, else node name)."""
        return self._names, ()

    def reset(self) -> None:
        """Forget the simulation; the next call starts from the driven rest pose."""
        self._t0: float | None = None
        self._last_t = 0.0
        self._k = 0
        self._cur = np.zeros((self.n_joints, 3))
        self._prev = np.zeros((self.n_joints, 3))
        self._drv_prev: _Drivers | None = None
        self._t_prev = 0.0

    def apply(self, pose: Pose, t: float) -> Pose:
        """Return ``pose`` with the spring joints' rotations at time ``t`` (seconds)."""
        t = float(t)
        if not math.isfinite(t) or self.n_joints == 0:
            return pose
        skel = self._skel
        local = skel.local_rotations(pose)
        globals_ = skel.global_matrices(LocalTRS(skel.rest.translations, local, skel.rest.scales))
        root = np.eye(4)
        if pose.has_root:
            root[:3, :3] = quat.to_matrix(pose.root_rotation)
            root[:3, 3] = pose.root_position
        drv = self._driver_state(globals_, root)
        held_l = local[self._node]
        key = local[self._key_nodes]
        if self._held is None or not np.array_equal(self._held[0], key):
            # the driving rotations of the spring joints (and of the nodes skipped between
            # them): usually the same call after call
            self._held = (key, quat.to_matrix(held_l), self._relative(globals_))
        _, held_m, rel = self._held
        h = self.step
        if self._t0 is None or t < self._last_t or self._drv_prev is None:
            self.reset()
            self._t0 = t
            self._init_tails(globals_, root, drv)
        else:
            t0 = self._t0
            k_target = math.floor((t - t0) / h + 1e-7)
            if t - self._last_t > self.max_gap:
                keep = math.floor(self.max_gap / h)
                self._k = max(self._k, k_target - keep)
                self._drv_prev = drv
                self._t_prev = t0 + self._k * h
            span = t - self._t_prev
            for k in range(self._k + 1, k_target + 1):
                w = 1.0 if span <= 0.0 else ((t0 + k * h) - self._t_prev) / span
                self._walk(self._drv_prev.at(drv, w), held_m, rel, alpha=None)
            self._k = max(self._k, k_target)
        self._last_t = t
        self._drv_prev = drv
        self._t_prev = t
        assert self._t0 is not None
        alpha = min(max((t - self._t0) / h - self._k, 0.0), 1.0)
        q_ft = self._walk(drv.frames, held_m, rel, alpha=alpha)
        return self._write(pose, quat.mul(held_l, q_ft))

    # ------------------------------------------------------------------ internals
    def _driver_state(self, globals_: FloatArray, root: FloatArray) -> _Drivers:
        nodes = self._drivers
        m = np.empty((nodes.size, 4, 4))
        above = nodes < 0
        m[~above] = root @ globals_[nodes[~above]]
        m[above] = root @ self._skel.root_matrix
        lin = m[:, :3, :3]
        s = np.sqrt(np.einsum("kij,kij->k", lin, lin) / 3.0)
        return _Drivers((lin / s[:, None, None], m[:, :3, 3].copy(), s[:, None]))

    def _relative(self, globals_: FloatArray) -> Frames | None:
        """Per joint: parent joint's node → this node's glTF parent (identity if direct)."""
        k = self._indirect_k
        if k.size == 0:
            return None
        rot = np.tile(_EYE, (self.n_joints, 1, 1))
        pos = np.zeros((self.n_joints, 3))
        sc = np.ones((self.n_joints, 1))
        above = globals_[self._node[self._parent[k]]]
        below = globals_[self._skel.parents[self._node[k]]]
        m = np.linalg.inv(above) @ below
        s = np.linalg.norm(m[:, :3, :3], axis=1).mean(axis=1)
        rot[k] = m[:, :3, :3] / s[:, None, None]
        pos[k] = m[:, :3, 3]
        sc[k, 0] = s
        return rot, pos, sc

    def _center_frames(self, frames: Frames) -> Frames:
        """Center frames with the world (identity) in slot 0."""
        rot, pos, sc = frames
        d = self._center_d
        return (
            np.concatenate([_EYE[None], rot[d]]),
            np.concatenate([np.zeros((1, 3)), pos[d]]),
            np.concatenate([np.ones((1, 1)), sc[d]]),
        )

    def _init_tails(self, globals_: FloatArray, root: FloatArray, drv: _Drivers) -> None:
        world = root @ globals_[self._node]
        tails = np.einsum("kij,kj->ki", world[:, :3, :3], self._tail_local) + world[:, :3, 3]
        if self._has_center:
            crot, cpos, csc = self._center_frames(drv.frames)
            c = self._cslot
            tails = np.einsum("kji,kj->ki", crot[c], tails - cpos[c]) / csc[c]
        self._cur = tails
        self._prev = tails.copy()
        self._drv_prev = drv
        self._t_prev = self._t0 if self._t0 is not None else 0.0
        self._k = 0

    def _walk(
        self, frames: Frames, held_m: FloatArray, rel: Frames | None, *, alpha: float | None
    ) -> FloatArray:
        """One walk down the levels with the driving ``frames``.

        ``alpha is None``: one simulation step, stored; returns an empty array.  Else: the
        pose at the fraction ``alpha`` of the way to the next step (a provisional step, not
        stored); returns ``(n, 4)`` local from-to quaternions, joint order.
        """
        n = self.n_joints
        step = alpha is None
        frac = 0.0 if alpha is None else alpha
        moving = step or frac > 1e-9
        w_rot = np.empty((n, 3, 3))
        w_pos = np.empty((n, 3))
        w_sc = np.empty((n, 1))
        q_out = np.empty((0, 4)) if step else np.empty((n, 4))
        cols: tuple[FloatArray, FloatArray, FloatArray] | None = None
        if moving and self._c_rad.size:
            cols = (
                _place(frames, self._c_node, self._c_off),
                _place(frames, self._c_node, self._c_tail),
                self._c_rad * frames[2][self._c_node, 0],
            )
        centers = self._center_frames(frames) if self._has_center else None
        new_cur = self._cur.copy() if step else self._cur
        new_prev = self._prev.copy() if step else self._prev
        cur_all, prev_all = self._cur, self._prev
        last = len(self._lv) - 1
        for li, lv in enumerate(self._lv):
            a, b = lv.a, lv.b
            if li == 0:
                ix = lv.up
                pr, pp, ps = frames[0][ix], frames[1][ix], frames[2][ix]
            else:
                ix = lv.up
                pr, pp, ps = w_rot[ix], w_pos[ix], w_sc[ix]
                if rel is not None and lv.indirect:
                    pp = pp + ps * _mv(pr, rel[1][a:b])
                    pr = pr @ rel[0][a:b]
                    ps = ps * rel[2][a:b]
            head = pp + ps * _mv(pr, lv.t_n)
            ri = pr @ held_m[a:b]
            cur = cur_all[a:b]
            if centers is not None:
                cs = lv.cslot
                crot, cpos, csc = centers[0][cs], centers[1][cs], centers[2][cs]
                cur_w = cpos + csc * _mv(crot, cur)
            else:
                cur_w = cur
            if moving:
                moved = cur + (cur - prev_all[a:b]) * lv.damp
                if centers is not None:
                    moved = cpos + csc * _mv(crot, moved)
                nxt = moved + _mv(ri, lv.axis) * lv.kst + lv.grav
                length = lv.blen * ps
                nxt = _constrain(nxt, head, length)
                if cols is not None and lv.pairs[0].size:
                    hit = lv.hit * ps[:, 0]
                    for _ in range(2):  # a second round for a capsule's moved closest point
                        nxt, pushed = _collide(nxt, head, length, lv.pairs, cols, hit)
                        if not pushed:
                            break
                if step:
                    stored = nxt
                    if centers is not None:
                        stored = _mv(np.swapaxes(crot, 1, 2), nxt - cpos) / csc
                    new_prev[a:b] = cur
                    new_cur[a:b] = stored
                    tail = nxt
                else:
                    tail = cur_w + (nxt - cur_w) * frac
            else:
                tail = cur_w
            # the tail direction in the joint's driven frame, then the turn from the rest axis
            # (a tail on the head gives a zero direction, hence the identity)
            dl = ((tail - head)[:, None, :] @ ri)[:, 0, :]
            nl = np.sqrt(np.einsum("ij,ij->i", dl, dl))
            bl = dl / np.maximum(nl, _EPS)[:, None]
            q = np.empty((b - a, 4))
            q[:, :3] = _mv(lv.axis_skew, bl)
            q[:, 3] = 1.0 + np.einsum("ij,ij->i", lv.axis, bl)
            flip = q[:, 3] < 1e-9
            if flip.any():  # opposite to the rest axis: half a turn about a perpendicular
                q[flip, :3] = lv.perp[flip]
                q[flip, 3] = 0.0
            if lv.fixed is not None:
                q[lv.fixed] = (0.0, 0.0, 0.0, 1.0)
            q /= np.sqrt(np.einsum("ij,ij->i", q, q))[:, None]
            if not step:
                q_out[a:b] = q
            if li < last:
                w_rot[a:b] = ri @ quat.to_matrix(q)
                w_pos[a:b] = head
                w_sc[a:b] = ps * lv.s_mean
        if step:
            self._cur, self._prev = new_cur, new_prev
        return q_out

    def _write(self, pose: Pose, local: FloatArray) -> Pose:
        layout = pose.layout.extended(self._names)
        if layout != pose.layout:
            pose = pose.with_layout(layout)
        idx = self._index_cache.get(layout)
        if idx is None:
            idx = np.array([layout.joint_index[nm] for nm in self._names], dtype=np.intp)
            if len(self._index_cache) < 16:
                self._index_cache[layout] = idx
        rotations = pose.rotations.copy()
        mask = pose.joint_mask.copy()
        rotations[idx] = quat.mul(quat.mul(self._pre, local), self._post)
        mask[idx] = True
        return with_joint_rotations(pose, rotations, mask)


def spring_bone_stages(character: Character) -> list[PoseStage]:
    """Return ``[SpringBoneStage(character)]``, or ``[]`` when it has no spring bones."""
    if not character.spring_bones:
        return []
    return [SpringBoneStage(character)]
