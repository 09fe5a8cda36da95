"""A simple figure from primitives: the stand-in character until a character file is loaded.

About 1.7 m tall, built from capsules and spheres, facing +Z.  It follows the root channels
(through :class:`~woz_app.render.scene.CharacterScene`), bends its upper body by
``spine · chest · upperChest`` about the hips, turns its head by ``neck · head`` about the neck
and swings each arm by its ``*UpperArm`` rotation about the shoulder.  Joint rotations are
rest-relative in world-aligned rest frames (``docs/conventions.md``), and the figure's rest
frames are aligned with character space, so a joint's quaternion is its node's local rotation.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import cast

import numpy as np
import pyrender
import trimesh

from woz_app.motion import Pose, quat
from woz_app.motion.arrays import FloatArray

__all__ = ["PrimitiveFigure"]

HIPS = (0.0, 0.95, 0.0)
NECK = (0.0, 1.45, 0.0)
SHOULDERS = {"left": (0.21, 1.39, 0.0), "right": (-0.21, 1.39, 0.0)}
"""Character-space pivots in metres; the character's left is +X (it faces +Z)."""

_COLORS = {
    "skin": (0.87, 0.69, 0.58, 1.0),
    "shirt": (0.20, 0.46, 0.52, 1.0),
    "trousers": (0.23, 0.25, 0.32, 1.0),
    "dark": (0.08, 0.08, 0.1, 1.0),
}


def _material(name: str) -> pyrender.MetallicRoughnessMaterial:
    return pyrender.MetallicRoughnessMaterial(
        baseColorFactor=_COLORS[name], metallicFactor=0.0, roughnessFactor=0.7
    )


def _capsule(a: Sequence[float], b: Sequence[float], radius: float) -> trimesh.Trimesh:
    """Return a capsule whose axis runs from ``a`` to ``b`` (metres)."""
    pa, pb = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    axis = pb - pa
    length = float(np.linalg.norm(axis))
    mesh = trimesh.creation.capsule(height=length, radius=radius, count=[16, 16])
    align_vectors = cast("Callable[..., FloatArray]", trimesh.geometry.align_vectors)
    align = align_vectors([0.0, 0.0, 1.0], axis / length)
    mesh.apply_transform(align)
    mesh.apply_translation((pa + pb) / 2)
    return mesh


def _sphere(center: Sequence[float], radius: float) -> trimesh.Trimesh:
    mesh: trimesh.Trimesh = trimesh.creation.icosphere(subdivisions=3, radius=radius)
    mesh.apply_translation(center)
    return mesh


def _node(
    name: str, parts: dict[str, list[trimesh.Trimesh]], pivot: Sequence[float]
) -> pyrender.Node:
    """Return a node at ``pivot``; its meshes, given in character space, are shifted into it."""
    primitives = []
    for material, meshes in parts.items():
        merged = trimesh.util.concatenate(meshes)
        merged.apply_translation(-np.asarray(pivot, dtype=np.float64))
        primitives.extend(
            pyrender.Mesh.from_trimesh(merged, material=_material(material)).primitives
        )
    matrix = np.eye(4)
    matrix[:3, 3] = pivot
    return pyrender.Node(name=name, mesh=pyrender.Mesh(primitives, name=name), matrix=matrix)


class PrimitiveFigure:
    """The stand-in character (a :class:`~woz_app.render.scene.Drawable`)."""

    def __init__(self) -> None:
        hx, hy, hz = HIPS
        self._hips = _node(
            "figure_hips",
            {
                "trousers": [
                    _capsule((0.1, 0.08, 0.0), (0.1, 0.88, 0.0), 0.075),
                    _capsule((-0.1, 0.08, 0.0), (-0.1, 0.88, 0.0), 0.075),
                    _capsule((-0.08, hy - 0.02, 0.0), (0.08, hy - 0.02, 0.0), 0.105),
                ],
                "dark": [
                    _capsule((0.1, 0.04, 0.02), (0.1, 0.04, 0.12), 0.045),
                    _capsule((-0.1, 0.04, 0.02), (-0.1, 0.04, 0.12), 0.045),
                ],
            },
            (0.0, 0.0, 0.0),
        )
        self._upper = _node(
            "figure_upper_body",
            {
                "shirt": [
                    _capsule((hx, hy + 0.08, hz), (0.0, 1.32, 0.0), 0.16),
                    _capsule((-0.19, 1.38, 0.0), (0.19, 1.38, 0.0), 0.07),
                ]
            },
            HIPS,
        )
        self._head = _node(
            "figure_head",
            {
                "skin": [
                    _capsule(NECK, (0.0, 1.52, 0.0), 0.045),
                    _sphere((0.0, 1.6, 0.0), 0.11),
                    _sphere((0.0, 1.59, 0.105), 0.02),
                ],
                "dark": [
                    _sphere((0.04, 1.625, 0.093), 0.013),
                    _sphere((-0.04, 1.625, 0.093), 0.013),
                ],
            },
            NECK,
        )
        self._arms: dict[str, pyrender.Node] = {}
        for side, (sx, sy, sz) in SHOULDERS.items():
            self._arms[side] = _node(
                f"figure_{side}_arm",
                {
                    "shirt": [_capsule((sx, sy, sz), (sx * 1.12, 1.1, sz), 0.055)],
                    "skin": [_capsule((sx * 1.12, 1.1, sz), (sx * 1.15, 0.86, sz + 0.03), 0.045)],
                },
                (sx, sy, sz),
            )
        self._hips.children.append(self._upper)
        self._upper.children.append(self._head)
        self._upper.children.extend(self._arms.values())

    @property
    def nodes(self) -> Sequence[pyrender.Node]:
        """The one top-level node (the hips) with the rest of the figure below it."""
        return (self._hips,)

    def update(self, pose: Pose) -> None:
        """Bend the upper body, head and arms by the pose's joint rotations."""
        upper = _compose(pose, ("spine", "chest", "upperChest"))
        self._set(self._upper, upper, pivot_parent=HIPS, parent_pivot=(0.0, 0.0, 0.0))
        head = _compose(pose, ("neck", "head"))
        self._set(self._head, head, pivot_parent=NECK, parent_pivot=HIPS)
        for side, node in self._arms.items():
            arm = _compose(pose, (f"{side}Shoulder", f"{side}UpperArm"))
            self._set(node, arm, pivot_parent=SHOULDERS[side], parent_pivot=HIPS)

    @staticmethod
    def _set(
        node: pyrender.Node,
        rotation: FloatArray,
        pivot_parent: Sequence[float],
        parent_pivot: Sequence[float],
    ) -> None:
        m = np.eye(4)
        m[:3, :3] = rotation
        m[:3, 3] = np.asarray(pivot_parent, dtype=np.float64) - np.asarray(parent_pivot)
        node.matrix = m


def _compose(pose: Pose, joints: Sequence[str]) -> FloatArray:
    """Return the product of the joints' rotation matrices, parent first."""
    out = np.eye(3)
    for joint in joints:
        out = out @ quat.to_matrix(pose.rotation(joint))
    return out
