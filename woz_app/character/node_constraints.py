"""VRM node constraints (``VRMC_node_constraint`` 1.0): reading them and a pose stage.

:func:`read_node_constraints` parses them from the glTF nodes; :class:`NodeConstraintStage`
applies them after the behaviour (a secondary stage, after VRM lookAt, before spring bones).

A glTF node with the ``VRMC_node_constraint`` extension is the *destination* of one
constraint on its rotation, driven by a *source* node (``VRMC_node_constraint-1.0``):

* **rotation**: the source's local rotation change from its rest, copied onto the
  destination in the destination's local frame (Blender's Local–Local Copy Rotation):
  ``target = dstRest · (srcRest⁻¹ · src)``;
* **roll**: only the part of the source's rotation change that turns about the destination's
  ``rollAxis`` (``X``/``Y``/``Z`` of the destination's rest frame): the source's change is
  carried into the destination's rest frame through the two rest world rotations, its swing
  (the smallest rotation taking the axis to where the change sends it) is removed, and the
  twist left is applied: ``target = dstRest · twist`` (the spec's pseudocode, which assumes
  sibling nodes, is this when source and destination share a parent);
* **aim**: the smallest rotation that turns the destination's ``aimAxis`` (``PositiveX`` …
  ``NegativeZ``, at its rest local rotation under its current parent) towards the source's
  current world position.

Each result is slerped from the destination's rest local rotation with the constraint's
``weight`` (``[0, 1]``, default 1).  Constraints are evaluated in dependency order (a
constraint whose source, or for an aim an ancestor of either end, is itself constrained
comes after that constraint); a dependency cycle drops the constraints on it with a warning.

Reading is lenient, as VRM viewers are: a constraint of an unknown type, a missing or
invalid source, axis or weight is a warning (``Character.warnings``) and that node is left
unconstrained; the file still loads.  Constraints apply to any format whose nodes carry the
extension (in practice VRM 1.0).

The stage writes the destinations' rotations into the pose in the convention of
``docs/conventions.md`` (rest-relative, world-aligned: ``q = G · L⁻¹ · local · G⁻¹``), under
their humanoid bone name where the destination is a humanoid bone, else their node name, so
the renderer's ``L · G⁻¹ · q · G`` gives back the constrained local rotation.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Final, NamedTuple

import numpy as np

from woz_app.character.pose_stages import with_joint_rotations
from woz_app.character.skeleton import Skeleton
from woz_app.limits import Limits, current_limits
from woz_app.motion import quat
from woz_app.motion.arrays import FloatArray, IntArray
from woz_app.motion.pose import ChannelLayout, Pose

if TYPE_CHECKING:
    from woz_app.character.model import Character

__all__ = [
    "AIM_AXES",
    "EXTENSION",
    "ROLL_AXES",
    "NodeConstraint",
    "NodeConstraintStage",
    "constraint_order",
    "node_constraint_stages",
    "read_node_constraints",
]

EXTENSION: Final = "VRMC_node_constraint"
"""The glTF node extension name."""

ROLL_AXES: Final = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}
"""``rollAxis`` value → unit axis in the destination's rest frame."""

AIM_AXES: Final = {
    "PositiveX": (1.0, 0.0, 0.0),
    "NegativeX": (-1.0, 0.0, 0.0),
    "PositiveY": (0.0, 1.0, 0.0),
    "NegativeY": (0.0, -1.0, 0.0),
    "PositiveZ": (0.0, 0.0, 1.0),
    "NegativeZ": (0.0, 0.0, -1.0),
}
"""``aimAxis`` value → unit axis in the destination's local frame."""

_KINDS: Final = ("roll", "aim", "rotation")

Parents = Sequence[int] | IntArray | None
"""Parent node index per node (``-1``: a root), or ``None`` when the hierarchy is unknown."""


@dataclass(frozen=True)
class NodeConstraint:
    """One node constraint.

    Attributes
    ----------
    kind
        ``"roll"``, ``"aim"`` or ``"rotation"``.
    node
        The destination node index (the node carrying the extension).
    source
        The source node index (never ``node``).
    axis
        The ``rollAxis`` (``"X"``/``"Y"``/``"Z"``) or ``aimAxis`` (``"PositiveX"`` …); ``""``
        for a rotation constraint.
    weight
        ``[0, 1]``: 0 keeps the destination at rest, 1 applies the constraint fully.
    """

    kind: str
    node: int
    source: int
    axis: str = ""
    weight: float = 1.0


def _index(value: Any, n_nodes: int) -> int | None:
    if isinstance(value, int) and not isinstance(value, bool) and 0 <= value < n_nodes:
        return value
    return None


def _parse_one(node: int, spec: Any, n_nodes: int, warnings: list[str]) -> NodeConstraint | None:
    where = f"node {node}: {EXTENSION}"
    if not isinstance(spec, dict):
        warnings.append(f"{where} is not an object; ignored")
        return None
    version = spec.get("specVersion")
    if version != "1.0":
        shown = repr(version[:20]) if isinstance(version, str) else "missing"
        warnings.append(f"{where}.specVersion is {shown}, not '1.0'; read as 1.0")
    body = spec.get("constraint")
    if not isinstance(body, dict):
        warnings.append(f"{where}.constraint is missing; ignored")
        return None
    kinds = [k for k in _KINDS if k in body]
    if not kinds:
        names = ", ".join(repr(str(k)[:40]) for k in list(body)[:3]) or "none"
        warnings.append(f"{where}: unknown constraint type ({names}); ignored")
        return None
    if len(kinds) > 1:
        warnings.append(f"{where} has several constraints ({', '.join(kinds)}); '{kinds[0]}' used")
    kind = kinds[0]
    params = body[kind]
    if not isinstance(params, dict):
        warnings.append(f"{where}.constraint.{kind} is not an object; ignored")
        return None
    source = _index(params.get("source"), n_nodes)
    if source is None or source == node:
        why = "is the node itself" if source == node else "is not a node index"
        warnings.append(f"{where}.constraint.{kind}.source {why}; ignored")
        return None
    axis = ""
    if kind != "rotation":
        key, allowed = ("rollAxis", ROLL_AXES) if kind == "roll" else ("aimAxis", AIM_AXES)
        value = params.get(key)
        if not isinstance(value, str) or value not in allowed:
            warnings.append(f"{where}.constraint.{kind}.{key} is not one of {', '.join(allowed)}")
            return None
        axis = value
    weight = params.get("weight", 1.0)
    if isinstance(weight, bool) or not isinstance(weight, int | float) or not math.isfinite(weight):
        warnings.append(f"{where}.constraint.{kind}.weight is not a number; ignored")
        return None
    if not 0.0 <= weight <= 1.0:
        warnings.append(f"{where}.constraint.{kind}.weight {float(weight):g} clamped to [0, 1]")
        weight = min(max(float(weight), 0.0), 1.0)
    return NodeConstraint(kind, node, source, axis, float(weight))


def read_node_constraints(
    nodes: Sequence[Any],
    parents: Parents,
    warnings: list[str],
    *,
    limits: Limits | None = None,
) -> tuple[NodeConstraint, ...]:
    """Return the constraints of a glTF ``nodes`` array, in evaluation order.

    Parameters
    ----------
    nodes
        The glTF ``nodes`` JSON array (objects; anything else is skipped).
    parents
        Parent node index per node (``-1`` for a root), for the dependency order of aim
        constraints; ``None``: no ancestry (only direct source dependencies).
    warnings
        Appended to: one line per constraint ignored (never quoting the file's values
        beyond a short name).
    limits
        Default :func:`~woz_app.limits.current_limits`: more than ``max_node_constraints``
        constraints give none and a warning saying how to raise the limit.

    Returns
    -------
    tuple of NodeConstraint
        Valid constraints in dependency order (:func:`constraint_order`).
    """
    found: list[NodeConstraint] = []
    n_nodes = len(nodes)
    for i, node in enumerate(nodes):
        if not isinstance(node, dict):
            continue
        ext = node.get("extensions")
        if isinstance(ext, dict) and EXTENSION in ext:
            parsed = _parse_one(i, ext[EXTENSION], n_nodes, warnings)
            if parsed is not None:
                found.append(parsed)
    top = (limits or current_limits()).max_node_constraints
    if len(found) > top:
        how = Limits.how_to_raise("max_node_constraints")
        warnings.append(
            f"{len(found)} node constraints ({EXTENSION}), more than the limit "
            f"max_node_constraints={top}; none applied ({how})"
        )
        return ()
    return constraint_order(found, parents, warnings)


def _ancestors(node: int, parents: Parents) -> list[int]:
    """Return the strict ancestors of ``node``, nearest first (a parent cycle stops it)."""
    out: list[int] = []
    if parents is None:
        return out
    seen = {node}
    p = int(parents[node])
    while p >= 0 and p not in seen:
        out.append(p)
        seen.add(p)
        p = int(parents[p])
    return out


class _Marked:
    """Nearest ancestor-or-self of a node that is in ``marked`` (memoised, linear overall)."""

    def __init__(self, parents: Parents, marked: set[int]) -> None:
        self.parents = parents
        self.marked = marked
        self.memo: dict[int, int] = {}

    def nearest(self, node: int) -> int:
        """Return ``node`` if marked, else its nearest marked ancestor, else -1."""
        if self.parents is None:
            return node if node in self.marked else -1
        path: list[int] = []
        seen: set[int] = set()
        n = node
        found = -1
        while n >= 0:
            if n in self.memo:
                found = self.memo[n]
                break
            if n in self.marked:
                found = n
                break
            if n in seen:  # a parent cycle (the skeleton refuses those; be safe)
                break
            seen.add(n)
            path.append(n)
            n = int(self.parents[n])
        for m in path:
            self.memo[m] = found
        return found

    def above(self, node: int) -> list[int]:
        """Return the marked strict ancestors of ``node``, nearest first."""
        out: list[int] = []
        if self.parents is None or node < 0:
            return out
        n = self.nearest(int(self.parents[node]))
        while n >= 0 and n not in out:
            out.append(n)
            n = self.nearest(int(self.parents[n]))
        return out


def constraint_order(
    constraints: Sequence[NodeConstraint], parents: Parents, warnings: list[str]
) -> tuple[NodeConstraint, ...]:
    """Return ``constraints`` sorted so that each comes after those it depends on.

    A roll or rotation constraint depends on the constraint of its source node; an aim
    constraint also on those of the source's ancestors and the destination's ancestors
    (their rotations move the two positions).  Constraints on a dependency cycle, or
    depending on one, are dropped with a warning each; the others keep their file order
    where free.  Linear in the nodes plus, per aim, the constrained ancestors.
    """
    by_node = {c.node: c for c in constraints}
    marked = _Marked(parents, set(by_node))
    waiting: dict[int, int] = {}  # node → number of its dependencies not yet ordered
    users: dict[int, list[int]] = {}  # node → the constraints depending on it
    for c in constraints:
        nodes = [c.source]
        if c.kind == "aim":
            nodes += marked.above(c.source) + marked.above(c.node)
        deps = {n for n in nodes if n in by_node and n != c.node}
        waiting[c.node] = len(deps)
        for n in deps:
            users.setdefault(n, []).append(c.node)
    ready = deque(c.node for c in constraints if waiting[c.node] == 0)
    done: set[int] = set()
    order: list[NodeConstraint] = []
    while ready:
        node = ready.popleft()
        done.add(node)
        order.append(by_node[node])
        for user in users.get(node, ()):
            waiting[user] -= 1
            if waiting[user] == 0:
                ready.append(user)
    for c in constraints:
        if c.node not in done:
            warnings.append(
                f"node {c.node}: {EXTENSION} is on (or depends on) a dependency cycle; ignored"
            )
    return tuple(order)


Quat = quat.QuatTuple
Vec = quat.VecTuple


def _along(p: Vec, scale: float, d: Vec) -> Vec:
    """Return ``p + scale · d``."""
    return (p[0] + scale * d[0], p[1] + scale * d[1], p[2] + scale * d[2])


def _unit_vec(v: Vec) -> Vec | None:
    n = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    return None if n < 1e-9 else (v[0] / n, v[1] / n, v[2] / n)


class _World(NamedTuple):
    position: Vec
    rotation: Quat
    scale: float
    matrix: FloatArray | None = None  # only with non-uniform scales on the way


class NodeConstraintStage:
    """Apply node constraints to a pose (see the module docstring).

    Parameters
    ----------
    skeleton
        The character's skeleton (rest rotations, hierarchy, humanoid names).
    constraints
        In evaluation order (as :func:`read_node_constraints` returns them).  A destination
        whose node name is taken by a humanoid bone of another node (no channel can reach it)
        is skipped.

    Cost: a few scalar quaternion products per roll or rotation constraint (about 10–20 µs
    each); an aim also composes the transforms down the chains above its source and its
    destination's parent (shared between aims, recomputed after a constraint that changed a
    rotation).  Non-uniform scales on those chains switch to 4×4 matrices for positions.
    Stateless; ``t`` is ignored.
    """

    name = "node constraints"

    def __init__(self, skeleton: Skeleton, constraints: Sequence[NodeConstraint]) -> None:
        self.skeleton = skeleton
        bones = {node: bone for bone, node in skeleton.humanoid.items()}
        kept: list[NodeConstraint] = []
        names: list[str] = []
        for c in constraints:
            name = bones.get(c.node, skeleton.names[c.node])
            if skeleton.node(name) == c.node and name not in names:
                kept.append(c)
                names.append(name)
        self.constraints: tuple[NodeConstraint, ...] = tuple(kept)
        self._names: tuple[str, ...] = tuple(names)
        # the channel a source node is driven by (humanoid bone, else node name)
        self._source_names = tuple(bones.get(c.source, skeleton.names[c.source]) for c in kept)
        self._rest = [quat.as_tuple(q) for q in skeleton.rest.rotations]
        self._g = [quat.as_tuple(q) for q in skeleton.rest_global_rotation]
        self._axis: list[Vec] = [
            ROLL_AXES[c.axis] if c.kind == "roll" else AIM_AXES.get(c.axis, (0.0, 0.0, 1.0))
            for c in kept
        ]
        # roll: the source's local change carried into the destination's rest frame by M
        self._carry: list[Quat] = [
            quat.mul_tuple(quat.conj_tuple(self._g[c.node]), self._g[c.source]) for c in kept
        ]
        self._root_rotation = quat.as_tuple(quat.rotation_of(skeleton.root_matrix))
        # aim: the nodes whose world transforms an aim needs, and the channel driving each
        chain_nodes: set[int] = set()
        for c in kept:
            if c.kind == "aim":
                for end in (c.source, int(skeleton.parents[c.node])):
                    while end >= 0 and end not in chain_nodes:  # linear over all aims
                        chain_nodes.add(end)
                        end = int(skeleton.parents[end])
        self._chain_nodes = tuple(sorted(chain_nodes))
        self._t: list[Vec] = [
            (float(v[0]), float(v[1]), float(v[2])) for v in skeleton.rest.translations
        ]
        scales = skeleton.rest.scales
        root = skeleton.root_matrix[:3, :3]
        root_scale = float(np.linalg.norm(root[:, 0]))
        self._similar = bool(
            np.allclose(root.T @ root, root_scale**2 * np.eye(3), atol=1e-9)
            and all(np.allclose(scales[n], scales[n][0], atol=1e-9) for n in self._chain_nodes)
        )
        self._s = [float(v[0]) for v in scales]
        m = skeleton.root_matrix
        self._root = _World(
            (float(m[0, 3]), float(m[1, 3]), float(m[2, 3])),
            self._root_rotation,
            root_scale,
            None if self._similar else m,
        )
        self._chain_names = tuple(bones.get(n, skeleton.names[n]) for n in self._chain_nodes)
        self._index: dict[ChannelLayout, tuple[list[int], list[int], dict[int, int]]] = {}

    def channels(self) -> tuple[tuple[str, ...], tuple[str, ...]]:
        """Return the destinations' channel names (humanoid bone, else node name)."""
        return self._names, ()

    def reset(self) -> None:
        """Nothing to forget (the stage is stateless)."""

    def _channel_index(self, layout: ChannelLayout) -> tuple[list[int], list[int], dict[int, int]]:
        found = self._index.get(layout)
        if found is None:
            found = (
                [layout.joint_index.get(n, -1) for n in self._names],
                [layout.joint_index.get(n, -1) for n in self._source_names],
                {
                    node: layout.joint_index.get(name, -1)
                    for node, name in zip(self._chain_nodes, self._chain_names, strict=True)
                },
            )
            if len(self._index) < 16:
                self._index[layout] = found
        return found

    def _pose_local(self, pose: Pose, node: int, chan: int) -> Quat:
        """Return the local rotation the pose gives ``node`` (``L·G⁻¹·q·G``; rest if undefined)."""
        if chan < 0 or not pose.joint_mask[chan]:
            return self._rest[node]
        g = self._g[node]
        return quat.mul_tuple(
            quat.mul_tuple(self._rest[node], quat.conj_tuple(g)),
            quat.mul_tuple(quat.as_tuple(pose.rotations[chan]), g),
        )

    def _world(
        self,
        node: int,
        pose: Pose,
        done: dict[int, Quat],
        chans: dict[int, int],
        memo: dict[int, _World],
    ) -> _World:
        """Return ``node``'s world position, rotation and (uniform) scale for ``pose``.

        With non-uniform scales somewhere on the chain the position comes from 4×4 matrices
        and the rotation ignores the scales.
        """
        found = memo.get(node)
        if found is not None:
            return found
        sk = self.skeleton
        chain: list[int] = []  # from ``node`` up to the first known transform
        n = node
        while n >= 0 and n not in memo:
            chain.append(n)
            n = int(sk.parents[n])
        world = memo[n] if n >= 0 else self._root
        for n in reversed(chain):
            q = done.get(n)
            if q is None:
                q = self._pose_local(pose, n, chans.get(n, -1))
            if self._similar:
                t = self._t[n]
                step = quat.rotate_tuple(world.rotation, t)
                world = _World(
                    _along(world.position, world.scale, step),
                    quat.mul_tuple(world.rotation, q),
                    world.scale * self._s[n],
                )
            else:
                assert world.matrix is not None
                mat = world.matrix @ quat.compose_trs(
                    sk.rest.translations[n], np.array(q), sk.rest.scales[n]
                )
                world = _World(
                    (float(mat[0, 3]), float(mat[1, 3]), float(mat[2, 3])),
                    quat.mul_tuple(world.rotation, q),
                    1.0,
                    mat,
                )
            memo[n] = world
        return world

    def _solve(self, pose: Pose) -> dict[int, Quat]:
        """Return destination node → constrained local rotation, in evaluation order."""
        _, src_chans, chain_chans = self._channel_index(pose.layout)
        sk = self.skeleton
        done: dict[int, Quat] = {}
        memo: dict[int, _World] = {}
        for k, c in enumerate(self.constraints):
            dst_rest = self._rest[c.node]
            if c.kind == "aim":
                parent = int(sk.parents[c.node])
                top = (
                    self._root if parent < 0 else self._world(parent, pose, done, chain_chans, memo)
                )
                src = self._world(c.source, pose, done, chain_chans, memo).position
                p = top.rotation
                aim_from = _unit_vec(quat.rotate_tuple(quat.mul_tuple(p, dst_rest), self._axis[k]))
                if top.matrix is not None:
                    at = top.matrix @ np.append(sk.rest.translations[c.node], 1.0)
                    dst = (float(at[0]), float(at[1]), float(at[2]))
                else:
                    step = quat.rotate_tuple(p, self._t[c.node])
                    dst = _along(top.position, top.scale, step)
                to = _unit_vec((src[0] - dst[0], src[1] - dst[1], src[2] - dst[2]))
                if aim_from is None or to is None:
                    target = dst_rest
                else:
                    target = quat.mul_tuple(
                        quat.mul_tuple(quat.conj_tuple(p), quat.arc_tuple(aim_from, to)),
                        quat.mul_tuple(p, dst_rest),
                    )
            else:
                local = done.get(c.source)
                if local is None:
                    local = self._pose_local(pose, c.source, src_chans[k])
                delta = quat.mul_tuple(quat.conj_tuple(self._rest[c.source]), local)
                if c.kind == "roll":
                    m = self._carry[k]
                    delta = quat.mul_tuple(quat.mul_tuple(m, delta), quat.conj_tuple(m))
                    axis = self._axis[k]
                    swing = quat.arc_tuple(axis, quat.rotate_tuple(delta, axis))
                    delta = quat.mul_tuple(quat.conj_tuple(swing), delta)
                target = quat.mul_tuple(dst_rest, delta)
            value = quat.slerp_tuple(dst_rest, target, c.weight)
            done[c.node] = value
            if memo and value != dst_rest:
                memo.clear()  # world transforms below it may have moved
        return done

    def local_rotations(self, pose: Pose) -> FloatArray:
        """Return ``(n_nodes, 4)`` local rotations of ``pose`` with the constraints applied."""
        local = self.skeleton.local_rotations(pose)
        for node, q in self._solve(pose).items():
            local[node] = q
        return local

    def apply(self, pose: Pose, t: float) -> Pose:
        """Return ``pose`` with the destinations' rotations constrained (``pose`` unchanged)."""
        if not self.constraints:
            return pose
        solved = self._solve(pose)
        dst_chans, _, _ = self._channel_index(pose.layout)
        rotations = pose.rotations.copy()
        mask = pose.joint_mask.copy()
        for c, chan in zip(self.constraints, dst_chans, strict=True):
            if chan < 0:
                continue
            g = self._g[c.node]
            # q = G · L⁻¹ · local · G⁻¹
            rotations[chan] = quat.mul_tuple(
                quat.mul_tuple(g, quat.conj_tuple(self._rest[c.node])),
                quat.mul_tuple(solved[c.node], quat.conj_tuple(g)),
            )
            mask[chan] = True
        return with_joint_rotations(pose, rotations, mask)


def node_constraint_stages(character: Character) -> list[NodeConstraintStage]:
    """Return ``[NodeConstraintStage]`` for a character with node constraints, else ``[]``."""
    constraints = getattr(character, "constraints", ())
    if not constraints:
        return []
    stage = NodeConstraintStage(character.skeleton, constraints)
    return [stage] if stage.constraints else []
