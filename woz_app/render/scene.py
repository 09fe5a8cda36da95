"""The pyrender scene of one view: floor, three-point lighting, camera and a character.

The character is a :class:`Drawable`: anything with the pyrender ``nodes`` it wants added and
an ``update(pose)`` that poses them.  Until a character file is loaded this is the
:class:`~woz_app.render.figure.PrimitiveFigure`; the skinned characters
(``woz_app.render.character_mesh``) implement the same protocol.

Interface for drawables
-----------------------
* ``nodes``: the drawable's **top-level** pyrender nodes, in *character space* (origin between
  the feet on the floor, facing +Z).  :class:`CharacterScene` adds them once, as children of its
  character root node, whose matrix it sets from the pose's root channels
  (``T(root_position) · R(root_rotation)``, see ``docs/conventions.md``); a drawable therefore
  never applies the root itself.
* ``update(pose)``: called on the render thread (the GL thread, i.e. Qt's main thread in the
  desk) once per frame before drawing; it poses joints and morphs by setting node matrices or
  replacing mesh data.
* One drawable belongs to one scene and one GL context: pyrender keeps GL objects (VAOs,
  buffers) on its primitives, so the desk view and the participant view each get their own
  drawable from the same factory (see :func:`woz_app.render.loading.load_drawable`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol, runtime_checkable

import numpy as np
import pyrender
import trimesh

from woz_app.motion import Pose, quat
from woz_app.motion.arrays import FloatArray
from woz_app.render.framing import FLOOR_EXTENT_M, clip_planes, drawable_heights
from woz_app.render.orbit import OrbitCamera

__all__ = [
    "CharacterScene",
    "Drawable",
    "Lighting",
    "ensure_mesh_bounds",
    "floor_side",
    "root_matrix",
]


@runtime_checkable
class Drawable(Protocol):
    """Something :class:`CharacterScene` can draw and pose (see the module docstring)."""

    @property
    def nodes(self) -> Sequence[pyrender.Node]:
        """Top-level nodes in character space; added to the scene once."""
        ...

    def update(self, pose: Pose) -> None:
        """Pose the nodes for this frame (root channels excluded)."""
        ...


def root_matrix(pose: Pose) -> FloatArray:
    """Return the character's world transform ``T(root_position) · R(root_rotation)``."""
    m = np.eye(4)
    m[:3, :3] = quat.to_matrix(pose.root_rotation)
    m[:3, 3] = pose.root_position
    return m


class Lighting:
    """Soft three-point lighting: key (front left, high), fill (front right), rim (behind).

    The key is a directional light (the only one that casts shadows); fill and rim are point
    lights :attr:`POINT_DISTANCE_M` from the character's chest, so they soften and outline
    without extra shadows.  Each entry is ``((yaw_deg, elevation_deg), intensity, rgb)``;
    directional intensity is in lux-like pyrender units, point intensity in candela (falling
    off with distance²).  The figures are for an adult of :data:`REFERENCE_HEIGHT_M`; another
    size ``s`` moves the centre to ``s × CENTER / 1.7``, the point lights ``s / 1.7`` times as
    far and their intensity ``(s / 1.7)²`` times as bright, so every character is lit alike.
    """

    KEY = ((-35.0, 42.0), 2.6, (1.0, 0.96, 0.9))
    FILL = ((45.0, 12.0), 22.0, (0.85, 0.9, 1.0))
    RIM = ((165.0, 38.0), 40.0, (1.0, 1.0, 1.0))
    AMBIENT = (0.3, 0.31, 0.34)
    POINT_DISTANCE_M = 4.0
    CENTER = (0.0, 1.1, 0.0)
    REFERENCE_HEIGHT_M = 1.7

    @staticmethod
    def scale_of(size_m: float) -> float:
        """Return ``size_m / 1.7`` (1 for a non-finite or non-positive size; at least 1e-3)."""
        if not np.isfinite(size_m) or size_m <= 0.0:
            return 1.0
        return max(float(size_m), 1e-3) / Lighting.REFERENCE_HEIGHT_M

    @staticmethod
    def direction_pose(
        yaw_deg: float,
        elevation_deg: float,
        distance_m: float = 3.0,
        center: tuple[float, float, float] | None = None,
    ) -> FloatArray:
        """Pose of a light at (yaw, elevation) around ``center`` (default :attr:`CENTER`)."""
        cam = OrbitCamera(
            target=Lighting.CENTER if center is None else center,
            yaw_deg=yaw_deg,
            pitch_deg=elevation_deg,
            distance_m=distance_m,
            distance_range_m=(0.0, np.inf),
        )
        return cam.pose()

    @classmethod
    def add_to(
        cls, scene: pyrender.Scene, size_m: float = 1.7, center_xz: tuple[float, float] = (0, 0)
    ) -> None:
        """Add the three lights to ``scene``, sized for a character ``size_m`` tall.

        ``center_xz``: the character's horizontal centre in metres.
        """
        f = cls.scale_of(size_m)
        center = (float(center_xz[0]), cls.CENTER[1] * f, float(center_xz[1]))
        (yaw, elev), intensity, color = cls.KEY
        key = pyrender.DirectionalLight(color=np.array(color), intensity=intensity)
        scene.add(key, pose=cls.direction_pose(yaw, elev, 3.0 * f, center), name="key_light")
        for name, ((yaw, elev), intensity, color) in (("fill", cls.FILL), ("rim", cls.RIM)):
            light = pyrender.PointLight(color=np.array(color), intensity=intensity * f * f)
            pose = cls.direction_pose(yaw, elev, cls.POINT_DISTANCE_M * f, center)
            scene.add(light, pose=pose, name=f"{name}_light")


class CharacterScene:
    """A scene with floor, lights, an orbit camera and one drawable character.

    Parameters
    ----------
    drawable
        The character (see :class:`Drawable`).
    camera
        Initial camera; change it with :meth:`set_camera`.  The near and far planes follow
        the camera's distance and the character's height
        (:func:`~woz_app.render.framing.clip_planes`), so a 0.5 m and a 2.5 m character are
        both drawn unclipped.
    floor
        Whether to draw the floor (a slab with its top at y = 0, 16 m square, or wider for a
        character over 1.7 m tall: :func:`floor_side`).  Lights and floor follow the
        character's height too (:class:`Lighting`), so a 0.5 m and a 4 m character are lit
        alike and stand on the floor.
    bg_color
        Background RGBA in ``[0, 1]``.
    """

    def __init__(
        self,
        drawable: Drawable,
        camera: OrbitCamera | None = None,
        *,
        floor: bool = True,
        bg_color: tuple[float, float, float, float] = (0.17, 0.19, 0.22, 1.0),
    ) -> None:
        self.drawable = drawable
        self.scene = pyrender.Scene(bg_color=np.array(bg_color), ambient_light=Lighting.AMBIENT)
        self._camera = camera or OrbitCamera()
        heights = drawable_heights(drawable)
        self.heights = heights
        """The character's rest measurements (:class:`~woz_app.render.framing.FigureHeights`)."""
        self.size_m = heights.height_m
        """The character's height in metres (what the clip planes, lights and floor follow)."""
        near, far = clip_planes(self._camera.distance_m, self.size_m)
        self._pcam = pyrender.PerspectiveCamera(
            yfov=np.radians(self._camera.yfov_deg), znear=near, zfar=far
        )
        self.camera_node = self.scene.add(self._pcam, pose=self._camera.pose(), name="camera")
        Lighting.add_to(self.scene, self.size_m, (heights.center_x, heights.center_z))
        if floor:
            self.scene.add(_floor_mesh(floor_side(self.size_m)), name="floor")
        self.character_node = pyrender.Node(name="character_root", matrix=np.eye(4))
        self.scene.add_node(self.character_node)
        for node in drawable.nodes:
            self.scene.add_node(node, parent_node=self.character_node)
        for mesh_node in self.scene.mesh_nodes:
            ensure_mesh_bounds(mesh_node.mesh)

    @property
    def camera(self) -> OrbitCamera:
        """The current camera."""
        return self._camera

    def set_camera(self, camera: OrbitCamera) -> None:
        """Move the camera."""
        self._camera = camera
        self._pcam.yfov = float(np.radians(camera.yfov_deg))
        self._pcam.znear, self._pcam.zfar = clip_planes(camera.distance_m, self.size_m)
        self.scene.set_pose(self.camera_node, camera.pose())

    def set_aspect(self, width_px: int, height_px: int) -> None:
        """Set the camera's aspect ratio from a viewport size (ignored when degenerate)."""
        if width_px > 0 and height_px > 0:
            self._pcam.aspectRatio = width_px / height_px

    def update(self, pose: Pose) -> None:
        """Place the character at the pose's root and let the drawable pose itself."""
        self.scene.set_pose(self.character_node, root_matrix(pose))
        self.drawable.update(pose)


def ensure_mesh_bounds(mesh: pyrender.Mesh) -> None:
    """Compute and cache ``mesh.bounds`` if pyrender has not yet.

    pyrender 0.1.45 computes mesh bounds with ``np.infty``, which NumPy 2 removed; the shadow
    pass needs the scene's bounds, so :class:`CharacterScene` fills them in for every mesh it
    holds.  A drawable that adds meshes later should call this on them.
    """
    if getattr(mesh, "_bounds", None) is None:
        lows = [np.asarray(p.bounds[0]) for p in mesh.primitives]
        highs = [np.asarray(p.bounds[1]) for p in mesh.primitives]
        mesh._bounds = np.array([np.min(lows, axis=0), np.max(highs, axis=0)])


def floor_side(size_m: float) -> float:
    """Side in metres of the floor slab under a character ``size_m`` tall.

    :data:`~woz_app.render.framing.FLOOR_EXTENT_M` (16 m) for characters up to 1.7 m, growing
    in proportion for taller ones (a 4 m character stands on a 37.6 m floor).
    """
    return FLOOR_EXTENT_M * max(1.0, Lighting.scale_of(size_m))


def _floor_mesh(side_m: float = FLOOR_EXTENT_M) -> pyrender.Mesh:
    thickness = 0.02 * min(1.0, side_m / FLOOR_EXTENT_M)
    slab = trimesh.creation.box(extents=(side_m, thickness, side_m))
    slab.apply_translation((0.0, -0.5 * thickness, 0.0))
    material = pyrender.MetallicRoughnessMaterial(
        baseColorFactor=(0.24, 0.25, 0.28, 1.0), metallicFactor=0.0, roughnessFactor=0.95
    )
    return pyrender.Mesh.from_trimesh(slab, material=material, smooth=False)
