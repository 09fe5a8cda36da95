"""VRM spring bones as data: :class:`SpringBones` and its readers (formats.md §2).

Two sources, one model:

* VRM 1.0 ``VRMC_springBone``: ``springs[].joints[]`` (each joint after the first is the
  *tail* of the one before; the last joint only marks a tail), ``colliders`` (a sphere or a
  capsule on a node), ``colliderGroups`` and a per-spring ``center`` node;
* VRM 0.x ``VRM.secondaryAnimation``: ``boneGroups`` whose ``bones`` are chain *roots*: every
  node below a root swings (UniVRM 0.x runtime: a node's tail is its first child, a leaf gets a
  tail 7 cm beyond itself along its parent→node direction), with one set of parameters per group
  (``stiffiness`` [sic], ``dragForce``, ``gravityPower``, ``gravityDir``, ``hitRadius``,
  ``center``) and ``colliderGroups`` of spheres (``offset``, ``radius``) on a node.

Spaces
------
Node indices are glTF node indices (= :class:`~woz_app.character.skeleton.Skeleton` nodes).
Collider offsets and tails are in their node's local frame, file units; ``gravity_dir`` is in
*character space* (+Y up, facing +Z).  VRM 0.x writes both in Unity coordinates without
converting them (UniVRM's VRM 0 → 1 migration): a 0.x gravity direction ``(x, y, z)`` is
``(-x, y, z)`` in character space (the model itself is turned 180° about +Y by its
``root_matrix``), and a 0.x collider offset is ``(x, y, -z)`` in the node's file frame (as
three-vrm reads it).

Hostile input
-------------
Every number must be finite and within ``max_coordinate``; radii, hit radii and stiffness must
not be negative; ``dragForce`` must lie in ``[0, 1]``; every index must be in range; joints and
colliders together are bounded by the limit ``max_spring_joints``.  Spring bones are
decoration: a bad section is *not* a failed load — :func:`read_spring_bones` appends one warning
naming the place and the model gets no spring bones.  A VRM 1.0 joint listed by two springs
(prohibited by the specification) cuts the later spring before it, with a warning; a VRM 0.x node
under two roots swings once (the first group wins).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from woz_app.character.errors import CharacterError
from woz_app.character.skeleton import node_depths
from woz_app.limits import Limits, current_limits
from woz_app.motion.arrays import IntArray

__all__ = [
    "Collider",
    "ColliderGroup",
    "SpringBones",
    "SpringChain",
    "SpringJoint",
    "parse_vrm0_secondary",
    "parse_vrm1_springs",
    "read_spring_bones",
]

Vec3 = tuple[float, float, float]

LEAF_TAIL_M = 0.07
"""Length of the tail a VRM 0.x leaf joint gets (metres, character space)."""


@dataclass(frozen=True)
class SpringJoint:
    """One simulated joint: ``node`` turns so that its tail follows the simulated tail.

    Attributes
    ----------
    node
        The node that rotates (the spec's *head*).
    tail
        The node whose rest position is the tail (a descendant of ``node``), or ``None``: a
        tail :data:`LEAF_TAIL_M` beyond ``node`` along its parent→node direction (VRM 0.x leaf).
    parent
        Index into the chain's ``joints`` of the joint above (its node is an ancestor of
        ``node``), ``-1`` for a joint hanging from the animated body.
    stiffness
        Pull back towards the rest direction (≥ 0; per step of 1/60 s, as in the spec).
    drag
        Loss of velocity per 1/60 s step, ``[0, 1]``.
    gravity_power, gravity_dir
        External force ``gravity_dir · gravity_power`` (``gravity_dir`` in character space,
        not normalised: the spec multiplies it as given).
    hit_radius
        Radius of the tail's sphere against colliders, file units at the node's scale (≥ 0).
    """

    node: int
    tail: int | None
    parent: int = -1
    stiffness: float = 1.0
    drag: float = 0.5
    gravity_power: float = 0.0
    gravity_dir: Vec3 = (0.0, -1.0, 0.0)
    hit_radius: float = 0.0


@dataclass(frozen=True)
class SpringChain:
    """A spring (VRM 1.0) or the tree below one VRM 0.x root: joints, parents first.

    Attributes
    ----------
    name
        The spring's name (0.x: the group's comment), possibly empty.
    joints
        Simulated joints; each ``parent`` index is smaller than its own.
    collider_groups
        Indices into :attr:`SpringBones.collider_groups` the tails collide with.
    center
        Node whose space inertia is evaluated in (``None``: world space).
    """

    name: str
    joints: tuple[SpringJoint, ...]
    collider_groups: tuple[int, ...] = ()
    center: int | None = None


@dataclass(frozen=True)
class Collider:
    """A sphere (``tail is None``) or a capsule from ``offset`` to ``tail`` on ``node``.

    ``offset`` and ``tail`` are in the node's local frame (file units); ``radius`` ≥ 0 in file
    units at the node's scale.
    """

    node: int
    offset: Vec3 = (0.0, 0.0, 0.0)
    radius: float = 0.0
    tail: Vec3 | None = None

    @property
    def shape(self) -> str:
        """``"sphere"`` or ``"capsule"``."""
        return "sphere" if self.tail is None else "capsule"


@dataclass(frozen=True)
class ColliderGroup:
    """Named set of indices into :attr:`SpringBones.colliders`."""

    name: str
    colliders: tuple[int, ...]


@dataclass(frozen=True)
class SpringBones:
    """A model's spring chains and colliders (empty: no spring bones)."""

    chains: tuple[SpringChain, ...] = ()
    colliders: tuple[Collider, ...] = ()
    collider_groups: tuple[ColliderGroup, ...] = ()

    @property
    def n_joints(self) -> int:
        """Number of simulated joints over all chains."""
        return sum(len(c.joints) for c in self.chains)

    def __bool__(self) -> bool:
        return self.n_joints > 0


class _Bad(CharacterError):
    """A spring section that is refused (turned into a warning by :func:`read_spring_bones`)."""


# ---------------------------------------------------------------------- checked values
class _Reader:
    def __init__(self, n_nodes: int, limits: Limits) -> None:
        self.n_nodes = n_nodes
        self.limits = limits
        self.count = 0

    def counted(self, value: Any, where: str) -> list[Any]:
        """Return ``value`` as a list (absent: empty), counted against ``max_spring_joints``."""
        if value is None:
            return []
        if not isinstance(value, list):
            raise _Bad(f"{where} is not an array")
        self.count += len(value)
        if self.count > self.limits.max_spring_joints:
            raise _Bad(
                self.limits.exceeded_message(
                    f"{where} brings the joints and colliders to {self.count}",
                    "max_spring_joints",
                )
            )
        return value

    def obj(self, value: Any, where: str) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise _Bad(f"{where} is not an object")
        return value

    def number(
        self, value: Any, where: str, *, low: float | None = None, high: float | None = None
    ) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise _Bad(f"{where} is not a number")
        try:
            x = float(value)
        except OverflowError:
            x = math.inf
        if not math.isfinite(x):
            raise _Bad(f"{where} is not finite")
        if abs(x) > self.limits.max_coordinate:
            raise _Bad(f"{where} is beyond max_coordinate={self.limits.max_coordinate}")
        if low is not None and x < low:
            raise _Bad(f"{where} is {x:g}; it must be at least {low:g}")
        if high is not None and x > high:
            raise _Bad(f"{where} is {x:g}; it must be at most {high:g}")
        return x

    def vec3(self, value: Any, where: str, default: Vec3) -> Vec3:
        if value is None:
            return default
        if not isinstance(value, list) or len(value) != 3:
            raise _Bad(f"{where} is not an array of 3 numbers")
        x, y, z = (self.number(v, f"{where}[{i}]") for i, v in enumerate(value))
        return (x, y, z)

    def xyz(self, value: Any, where: str, default: Vec3) -> Vec3:
        """Read a VRM 0.x ``{"x": …, "y": …, "z": …}`` object (missing parts: the default's)."""
        if value is None:
            return default
        o = self.obj(value, where)
        x, y, z = (
            self.number(o.get(k, d), f"{where}.{k}") for k, d in zip("xyz", default, strict=True)
        )
        return (x, y, z)

    def index(self, value: Any, size: int, where: str, what: str) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < size:
            shown = (
                str(value)
                if isinstance(value, int) and not isinstance(value, bool)
                else "not a whole number"
            )
            raise _Bad(f"{where} refers to {what} {shown}, but there are {size}")
        return value

    def node(self, value: Any, where: str) -> int:
        return self.index(value, self.n_nodes, where, "node")

    def name(self, value: Any) -> str:
        return value[:80] if isinstance(value, str) else ""


def _parent_list(parents: Sequence[int] | IntArray) -> IntArray:
    return np.asarray(parents, dtype=np.intp).reshape(-1)


# ---------------------------------------------------------------------- VRM 1.0
def parse_vrm1_springs(
    ext: Any,
    parents: Sequence[int] | IntArray,
    warnings: list[str],
    limits: Limits | None = None,
) -> SpringBones:
    """Read a ``VRMC_springBone`` object.

    Parameters
    ----------
    ext
        The extension object as in the file.
    parents
        Parent node index per node (``-1``: a scene root).
    warnings
        Survivable problems are appended (a joint used by two springs).
    limits
        Default: :func:`~woz_app.limits.current_limits`.

    Raises
    ------
    CharacterError
        The section is malformed or beyond ``max_spring_joints`` (the message names the place).
    """
    par = _parent_list(parents)
    r = _Reader(par.shape[0], limits or current_limits())
    root = r.obj(ext, "VRMC_springBone")
    colliders: list[Collider] = []
    for i, raw in enumerate(r.counted(root.get("colliders"), "VRMC_springBone.colliders")):
        where = f"VRMC_springBone.colliders[{i}]"
        c = r.obj(raw, where)
        node = r.node(c.get("node"), f"{where}.node")
        shape = r.obj(c.get("shape"), f"{where}.shape")
        if ("sphere" in shape) == ("capsule" in shape):
            raise _Bad(f"{where}.shape must hold exactly one of sphere and capsule")
        kind = "sphere" if "sphere" in shape else "capsule"
        s = r.obj(shape[kind], f"{where}.shape.{kind}")
        offset = r.vec3(s.get("offset"), f"{where}.shape.{kind}.offset", (0.0, 0.0, 0.0))
        radius = r.number(s.get("radius", 0.0), f"{where}.shape.{kind}.radius", low=0.0)
        tail = (
            r.vec3(s.get("tail"), f"{where}.shape.capsule.tail", (0.0, 0.0, 0.0))
            if kind == "capsule"
            else None
        )
        colliders.append(Collider(node, offset, radius, tail))
    groups = _groups_v1(r, root, len(colliders))
    depth = node_depths(par)
    budget = 4 * par.shape[0] + 64  # ancestor walks: bounded, whatever the file claims
    used: set[int] = set()
    chains: list[SpringChain] = []
    for si, raw in enumerate(r.counted(root.get("springs"), "VRMC_springBone.springs")):
        where = f"VRMC_springBone.springs[{si}]"
        s = r.obj(raw, where)
        cg = tuple(
            r.index(g, len(groups), f"{where}.colliderGroups[{k}]", "collider group")
            for k, g in enumerate(r.counted(s.get("colliderGroups"), f"{where}.colliderGroups"))
        )
        center = None if s.get("center") is None else r.node(s.get("center"), f"{where}.center")
        nodes: list[int] = []
        params: list[dict[str, Any]] = []
        for ji, jraw in enumerate(r.counted(s.get("joints"), f"{where}.joints")):
            jw = f"{where}.joints[{ji}]"
            j = r.obj(jraw, jw)
            node = r.node(j.get("node"), f"{jw}.node")
            if nodes:
                steps = int(depth[node] - depth[nodes[-1]])
                budget -= max(steps, 0)
                if budget < 0:
                    raise _Bad(f"{where}: joints walk the hierarchy too far")
                up = node
                for _ in range(max(steps, 0)):
                    up = int(par[up])
                if steps <= 0 or up != nodes[-1]:
                    raise _Bad(f"{jw}.node {node} is not below the joint before it")
            if node in used:
                warnings.append(
                    f"{jw}: node {node} already belongs to another spring; the spring is cut there"
                )
                break
            nodes.append(node)
            params.append(
                {
                    "stiffness": r.number(j.get("stiffness", 1.0), f"{jw}.stiffness", low=0.0),
                    "drag": r.number(j.get("dragForce", 0.5), f"{jw}.dragForce", low=0.0, high=1.0),
                    "gravity_power": r.number(j.get("gravityPower", 0.0), f"{jw}.gravityPower"),
                    "gravity_dir": r.vec3(
                        j.get("gravityDir"), f"{jw}.gravityDir", (0.0, -1.0, 0.0)
                    ),
                    "hit_radius": r.number(j.get("hitRadius", 0.0), f"{jw}.hitRadius", low=0.0),
                }
            )
        used.update(nodes)
        joints = tuple(
            SpringJoint(node=nodes[i], tail=nodes[i + 1], parent=i - 1, **params[i])
            for i in range(len(nodes) - 1)
        )
        if joints:
            chains.append(SpringChain(r.name(s.get("name")), joints, cg, center))
    return SpringBones(tuple(chains), tuple(colliders), tuple(groups))


def _groups_v1(r: _Reader, root: dict[str, Any], n_colliders: int) -> list[ColliderGroup]:
    groups: list[ColliderGroup] = []
    for gi, raw in enumerate(
        r.counted(root.get("colliderGroups"), "VRMC_springBone.colliderGroups")
    ):
        where = f"VRMC_springBone.colliderGroups[{gi}]"
        g = r.obj(raw, where)
        members = tuple(
            r.index(c, n_colliders, f"{where}.colliders[{k}]", "collider")
            for k, c in enumerate(r.counted(g.get("colliders"), f"{where}.colliders"))
        )
        groups.append(ColliderGroup(r.name(g.get("name")), members))
    return groups


# ---------------------------------------------------------------------- VRM 0.x
def parse_vrm0_secondary(
    sec: Any,
    children: Sequence[Sequence[int]],
    warnings: list[str],
    limits: Limits | None = None,
) -> SpringBones:
    """Read a VRM 0.x ``secondaryAnimation`` object.

    Parameters
    ----------
    sec
        The object as in the file.
    children
        Child node indices per node, in file order (a tail is the *first* child).
    warnings
        Survivable problems are appended.
    limits
        Default: :func:`~woz_app.limits.current_limits`.

    Raises
    ------
    CharacterError
        The section is malformed or beyond ``max_spring_joints``.
    """
    r = _Reader(len(children), limits or current_limits())
    root = r.obj(sec, "VRM.secondaryAnimation")
    colliders: list[Collider] = []
    groups: list[ColliderGroup] = []
    base = "VRM.secondaryAnimation"
    for gi, raw in enumerate(r.counted(root.get("colliderGroups"), f"{base}.colliderGroups")):
        where = f"{base}.colliderGroups[{gi}]"
        g = r.obj(raw, where)
        node = r.node(g.get("node"), f"{where}.node")
        members: list[int] = []
        for ci, craw in enumerate(r.counted(g.get("colliders"), f"{where}.colliders")):
            cw = f"{where}.colliders[{ci}]"
            c = r.obj(craw, cw)
            x, y, z = r.xyz(c.get("offset"), f"{cw}.offset", (0.0, 0.0, 0.0))
            radius = r.number(c.get("radius", 0.0), f"{cw}.radius", low=0.0)
            members.append(len(colliders))
            colliders.append(Collider(node, (x, y, -z), radius))
        groups.append(ColliderGroup(f"colliderGroup_{gi}", tuple(members)))
    claimed: set[int] = set()
    chains: list[SpringChain] = []
    for bi, raw in enumerate(r.counted(root.get("boneGroups"), f"{base}.boneGroups")):
        where = f"{base}.boneGroups[{bi}]"
        g = r.obj(raw, where)
        gx, gy, gz = r.xyz(g.get("gravityDir"), f"{where}.gravityDir", (0.0, -1.0, 0.0))
        params: dict[str, Any] = {
            "stiffness": r.number(g.get("stiffiness", 1.0), f"{where}.stiffiness", low=0.0),
            "drag": r.number(g.get("dragForce", 0.4), f"{where}.dragForce", low=0.0, high=1.0),
            "gravity_power": r.number(g.get("gravityPower", 0.0), f"{where}.gravityPower"),
            "gravity_dir": (-gx, gy, gz),
            "hit_radius": r.number(g.get("hitRadius", 0.02), f"{where}.hitRadius", low=0.0),
        }
        raw_center = g.get("center", -1)
        center = (
            None
            if isinstance(raw_center, int) and not isinstance(raw_center, bool) and raw_center == -1
            else r.node(raw_center, f"{where}.center")
        )
        cg = tuple(
            r.index(c, len(groups), f"{where}.colliderGroups[{k}]", "collider group")
            for k, c in enumerate(r.counted(g.get("colliderGroups"), f"{where}.colliderGroups"))
        )
        for ri, rootnode in enumerate(r.counted(g.get("bones"), f"{where}.bones")):
            start = r.node(rootnode, f"{where}.bones[{ri}]")
            joints = _subtree_joints(r, start, children, claimed, params, f"{where}.bones[{ri}]")
            if joints:
                chains.append(SpringChain(r.name(g.get("comment")), joints, cg, center))
    return SpringBones(tuple(chains), tuple(colliders), tuple(groups))


def _subtree_joints(
    r: _Reader,
    start: int,
    children: Sequence[Sequence[int]],
    claimed: set[int],
    params: dict[str, Any],
    where: str,
) -> tuple[SpringJoint, ...]:
    """Every unclaimed node below ``start`` (itself included) as a joint, parents first."""
    joints: list[SpringJoint] = []
    stack: list[tuple[int, int]] = [(start, -1)]
    while stack:
        node, parent = stack.pop()
        if node in claimed:
            continue
        claimed.add(node)
        r.count += 1
        if r.count > r.limits.max_spring_joints:
            raise _Bad(
                r.limits.exceeded_message(
                    f"{where} brings the spring joints to {r.count}", "max_spring_joints"
                )
            )
        kids = [int(c) for c in children[node]]
        index = len(joints)
        joints.append(
            SpringJoint(node=node, tail=kids[0] if kids else None, parent=parent, **params)
        )
        stack.extend((c, index) for c in reversed(kids))
    return tuple(joints)


# ---------------------------------------------------------------------- entry point
def read_spring_bones(
    extensions: Mapping[str, Any],
    fmt: str,
    nodes: Sequence[Mapping[str, Any]],
    parents: Sequence[int] | IntArray,
    warnings: list[str],
    limits: Limits | None = None,
) -> SpringBones:
    """Return the spring bones of a model (empty for plain glTF or a refused section).

    Parameters
    ----------
    extensions
        The glTF top-level ``extensions``.
    fmt
        ``"vrm1"`` (reads ``VRMC_springBone``), ``"vrm0"`` (reads ``VRM.secondaryAnimation``);
        anything else gives no spring bones.
    nodes
        The glTF ``nodes`` (their ``children`` give the file order of children; already
        validated by the loader).
    parents
        Parent node index per node.
    warnings
        A refused section appends one warning (``"spring bones ignored: …"``).
    """
    try:
        if fmt == "vrm1" and "VRMC_springBone" in extensions:
            return parse_vrm1_springs(extensions["VRMC_springBone"], parents, warnings, limits)
        if fmt == "vrm0":
            vrm = extensions.get("VRM")
            sec = vrm.get("secondaryAnimation") if isinstance(vrm, dict) else None
            if sec is not None:
                children = [list(n.get("children") or []) for n in nodes]
                return parse_vrm0_secondary(sec, children, warnings, limits)
    except _Bad as exc:
        warnings.append(f"spring bones ignored: {exc}")
    return SpringBones()
