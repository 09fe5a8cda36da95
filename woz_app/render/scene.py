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
import numpy.typing as npt
import pyrender
import trimesh

from woz_app.motion import Pose
from woz_app.render.framing import clip_planes, drawable_heights
from woz_app.render.orbit import OrbitCamera

__all__ = [
    "CharacterScene",
    "Drawable",
    "Lighting",
    "ensure_mesh_bounds",
    "quat_matrix",
    "root_matrix",
]

FloatArray = npt.NDArray[np.float64]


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


def quat_matrix(q: npt.ArrayLike) -> FloatArray:
    """Return the 3×3 rotation matrix of a unit quaternion ``(x, y, z, w)``."""
    x, y, z, w = (float(c) for c in np.asarray(q, dtype=np.float64))
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def root_matrix(pose: Pose) -> FloatArray:
    """Return the character's world transform ``T(root_position) · R(root_rotation)``."""
    m = np.eye(4)
    m[:3, :3] = quat_matrix(pose.root_rotation)
    m[:3, 3] = pose.root_position
    return m


class Lighting:
    """Soft three-point lighting: key (front left, high), fill (front right), rim (behind).

    The key is a directional light (the only one that casts shadows); fill and rim are point
    lights 4 m from the character's chest, so they soften and outline without extra shadows.
    Each entry is ``((yaw_deg, elevation_deg), intensity, rgb)``; directional intensity is in
    lux-like pyrender units, point intensity in candela (falling off with distance²).
    """

    KEY = ((-35.0, 42.0), 2.6, (1.0, 0.96, 0.9))
    FILL = ((45.0, 12.0), 22.0, (0.85, 0.9, 1.0))
    RIM = ((165.0, 38.0), 40.0, (1.0, 1.0, 1.0))
    AMBIENT = (0.3, 0.31, 0.34)
    POINT_DISTANCE_M = 4.0
    CENTER = (0.0, 1.1, 0.0)

    @staticmethod
    def direction_pose(yaw_deg: float, elevation_deg: float, distance_m: float = 3.0) -> FloatArray:
        """Pose of a light at (yaw, elevation) around :attr:`CENTER`, pointing at it."""
        cam = OrbitCamera(
            target=Lighting.CENTER, yaw_deg=yaw_deg, pitch_deg=elevation_deg, distance_m=distance_m
        )
        return cam.pose()

    @classmethod
    def add_to(cls, scene: pyrender.Scene) -> None:
        """Add the three lights to ``scene``."""
        (yaw, elev), intensity, color = cls.KEY
        key = pyrender.DirectionalLight(color=np.array(color), intensity=intensity)
        scene.add(key, pose=cls.direction_pose(yaw, elev), name="key_light")
        for name, ((yaw, elev), intensity, color) in (("fill", cls.FILL), ("rim", cls.RIM)):
            light = pyrender.PointLight(color=np.array(color), intensity=intensity)
            pose = cls.direction_pose(yaw, elev, cls.POINT_DISTANCE_M)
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
        Whether to draw the floor (a 8 m × 8 m slab, top at y = 0).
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
        self.size_m = drawable_heights(drawable).height_m
        """The character's height in metres (what the clip planes follow)."""
        near, far = clip_planes(self._camera.distance_m, self.size_m)
        self._pcam = pyrender.PerspectiveCamera(
            yfov=np.radians(self._camera.yfov_deg), znear=near, zfar=far
        )
        self.camera_node = self.scene.add(self._pcam, pose=self._camera.pose(), name="camera")
        Lighting.add_to(self.scene)
        if floor:
            self.scene.add(_floor_mesh(), name="floor")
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


def _floor_mesh() -> pyrender.Mesh:
    slab = trimesh.creation.box(extents=(8.0, 0.02, 8.0))
    slab.apply_translation((0.0, -0.01, 0.0))
    material = pyrender.MetallicRoughnessMaterial(
        baseColorFactor=(0.24, 0.25, 0.28, 1.0), metallicFactor=0.0, roughnessFactor=0.95
    )
    return pyrender.Mesh.from_trimesh(slab, material=material, smooth=False)
