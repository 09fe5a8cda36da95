"""The loaded character: :class:`Character` and the value types it is made of.

Produced by :func:`woz_app.character.gltf.load_model` (glTF 2.0 and VRM 1.0/0.x through one
loader) and :func:`woz_app.character.character_file.load_character`.  All values are plain
numpy arrays and dataclasses; nothing here renders.

Spaces and units
----------------
Vertex data are as in the file (mesh space, metres).  Node transforms live in the
:class:`~woz_app.character.skeleton.Skeleton`; its ``root_matrix`` turns the file's scene space
into character space (+Y up, facing +Z; a 180° turn about +Y for VRM 0.x; metres, the file's
unit factor of ``Character.units`` included), so deformed vertices come out in character
space.  ``Character.file_from_character`` undoes that turn (not the unit), for outputs that must
stay in the file's own scene orientation (``woz-app inspect`` bounds, in metres).

Morph and expression names
--------------------------
``MeshNode.target_names`` are the glTF morph target names (``mesh.extras.targetNames``, else a
primitive's ``extras.targetNames``, else ``morph_<i>``).  ``Character.expressions`` are the VRM
expressions (1.0 names; 0.x presets mapped to them).  A Pose morph channel named like an
expression drives that expression's binds; a channel named like a morph target drives every
target of that name directly.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from woz_app.character.skeleton import Skeleton
from woz_app.character.spring_bones import SpringBones
from woz_app.motion.arrays import FloatArray, IntArray

if TYPE_CHECKING:
    from woz_app.character.mtoon import MToon
    from woz_app.character.node_constraints import NodeConstraint
    from woz_app.character.units import Units

__all__ = [
    "Animation",
    "AnimationChannel",
    "Character",
    "Expression",
    "Float32Array",
    "LookAt",
    "LookAtRange",
    "Material",
    "MeshNode",
    "MorphBind",
    "MorphTarget",
    "Override",
    "Primitive",
    "Skin",
    "Texture",
]

Float32Array = npt.NDArray[np.float32]
"""A float32 array (vertex data); shapes are stated where it is used."""


@dataclass(frozen=True, eq=False)
class MorphTarget:
    """Per-vertex deltas of one morph target on one primitive (``(n, 3)`` float32 each)."""

    positions: Float32Array
    normals: Float32Array | None = None


@dataclass(frozen=True, eq=False)
class Primitive:
    """One glTF mesh primitive, triangulated.

    Attributes
    ----------
    positions
        ``(n, 3)`` float32, mesh space.
    normals
        ``(n, 3)`` float32 unit normals, or ``None`` (the renderer computes smooth ones).
    uvs
        ``(n, 2)`` float32 texture coordinates of the set the material's base colour texture
        uses (``TEXCOORD_0`` without a texture), or ``None``.
    colors
        ``(n, 4)`` float32 ``COLOR_0`` (RGB padded with alpha 1), or ``None``.
    joints
        ``(n, k)`` indices into the mesh's skin ``joints`` (``k`` = 4 × number of sets),
        or ``None`` for an unskinned primitive.
    weights
        ``(n, k)`` float32 weights matching ``joints``, each row renormalised to sum 1.
    indices
        ``(m, 3)`` uint32 triangle vertex indices (strips and fans are converted).
    material
        Index into ``Character.materials``, or ``None`` (the glTF default material).
    targets
        Morph targets, in the mesh's target order.
    """

    positions: Float32Array
    normals: Float32Array | None
    uvs: Float32Array | None
    colors: Float32Array | None
    joints: IntArray | None
    weights: Float32Array | None
    indices: npt.NDArray[np.uint32]
    material: int | None
    targets: tuple[MorphTarget, ...] = ()

    @property
    def n_vertices(self) -> int:
        """Number of vertices."""
        return int(self.positions.shape[0])


@dataclass(frozen=True, eq=False)
class MeshNode:
    """A mesh placed in the scene by a node (one per node that has a ``mesh``).

    Attributes
    ----------
    name
        The mesh's name (else the node's).
    node
        Skeleton node index of the node holding the mesh.
    mesh
        The glTF mesh index (VRM 0.x binds refer to it).
    skin
        Index into ``Character.skins``, or ``None`` (rigid: follows the node's global matrix;
        a skinned mesh ignores its node's transform, as glTF requires).
    primitives
        The mesh's primitives.
    target_names
        One name per morph target.
    default_weights
        ``(n_targets,)`` ``node.weights``, else ``mesh.weights``, else zeros.
    """

    name: str
    node: int
    mesh: int
    skin: int | None
    primitives: tuple[Primitive, ...]
    target_names: tuple[str, ...]
    default_weights: FloatArray

    @property
    def n_vertices(self) -> int:
        """Total vertices over the primitives."""
        return sum(p.n_vertices for p in self.primitives)


@dataclass(frozen=True, eq=False)
class Skin:
    """A glTF skin: joint nodes (skin order) and their inverse bind matrices ``(n, 4, 4)``."""

    name: str
    joints: IntArray
    inverse_bind: FloatArray


@dataclass(frozen=True, eq=False)
class Texture:
    """An encoded image (PNG/JPEG bytes as in the file; the renderer decodes it)."""

    name: str
    data: bytes
    mime_type: str


@dataclass(frozen=True, eq=False)
class Material:
    """The parts of a glTF PBR material a simple renderer uses.

    ``alpha_mode`` is ``"OPAQUE"``, ``"MASK"`` or ``"BLEND"``; colours are linear RGBA.
    """

    name: str
    base_color_factor: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    base_color_texture: Texture | None = None
    texcoord: int = 0
    metallic_factor: float = 1.0
    roughness_factor: float = 1.0
    emissive_factor: tuple[float, float, float] = (0.0, 0.0, 0.0)
    alpha_mode: str = "OPAQUE"
    alpha_cutoff: float = 0.5
    double_sided: bool = False
    unlit: bool = False
    mtoon: MToon | None = None
    """VRM MToon parameters (:mod:`woz_app.character.mtoon`), ``None`` for other materials."""


@dataclass(frozen=True)
class MorphBind:
    """One morph target an expression drives: ``Character.meshes[mesh]`` target ``index``."""

    mesh: int
    index: int
    weight: float


class Override(enum.Enum):
    """How an expression overrides a procedural group (VRM 1.0 ``override*``)."""

    NONE = "none"
    BLOCK = "block"
    BLEND = "blend"


@dataclass(frozen=True, eq=False)
class Expression:
    """A VRM expression (1.0 names; 0.x blend shape groups are converted).

    Attributes
    ----------
    name
        Expression name (a VRM 1.0 preset, or the custom name).
    preset
        Whether ``name`` is a VRM 1.0 preset.
    binds
        Morph target binds with weights in ``[0, 1]`` (0.x weights 0–100 are scaled).
    is_binary
        Output 1 when the value is > 0.5, else 0.
    override_blink, override_look_at, override_mouth
        Override modes (always ``NONE`` for 0.x).
    material_binds
        The file's material colour / texture transform binds, kept raw (not applied).
    """

    name: str
    preset: bool
    binds: tuple[MorphBind, ...] = ()
    is_binary: bool = False
    override_blink: Override = Override.NONE
    override_look_at: Override = Override.NONE
    override_mouth: Override = Override.NONE
    material_binds: tuple[dict[str, Any], ...] = ()


@dataclass(frozen=True)
class LookAtRange:
    """A VRM lookAt range map: ``out = min(|angle|, input_max_deg) / input_max_deg · scale``."""

    input_max_deg: float = 90.0
    output_scale: float = 10.0

    def map(self, angle_deg: float) -> float:
        """Return the mapped output for an angle in degrees (sign dropped)."""
        top = max(0.001, self.input_max_deg)
        return min(abs(angle_deg), top) / top * self.output_scale


@dataclass(frozen=True)
class LookAt:
    """VRM lookAt: ``type`` ``"bone"`` (rotate the eyes) or ``"expression"`` (look* morphs).

    ``offset_from_head`` is metres in the head's rest frame.  For VRM 0.x the degree-map
    curves are reduced to their ``xRange``/``yRange`` (a linear map).
    """

    type: str = "bone"
    offset_from_head: tuple[float, float, float] = (0.0, 0.06, 0.0)
    horizontal_inner: LookAtRange = LookAtRange()
    horizontal_outer: LookAtRange = LookAtRange()
    vertical_down: LookAtRange = LookAtRange()
    vertical_up: LookAtRange = LookAtRange()


@dataclass(frozen=True, eq=False)
class AnimationChannel:
    """Raw glTF animation channel + sampler data, for clips and for the file's own playback.

    Attributes
    ----------
    node
        Skeleton node index targeted.
    path
        ``"translation"``, ``"rotation"``, ``"scale"`` or ``"weights"``.
    times
        ``(k,)`` float64 key times in seconds (non-decreasing).
    values
        For ``STEP``/``LINEAR``: ``(k, m)``; for ``CUBICSPLINE``: ``(k, 3, m)`` holding
        ``[in-tangent, value, out-tangent]`` per key.  ``m`` is 3, 4 (quaternion ``xyzw``,
        normalised integers already converted) or the number of morph targets.
    interpolation
        ``"STEP"``, ``"LINEAR"`` or ``"CUBICSPLINE"``.
    """

    node: int
    path: str
    times: FloatArray
    values: FloatArray
    interpolation: str


@dataclass(frozen=True, eq=False)
class Animation:
    """A glTF animation (clip): its channels and its duration (max input time, seconds)."""

    name: str
    channels: tuple[AnimationChannel, ...]
    duration: float


@dataclass(eq=False)
class Character:
    """A loaded model: skeleton, meshes, materials, expressions, lookAt and animations.

    Attributes
    ----------
    name
        Display name (VRM meta name/title, else the file stem).
    path
        The model file.
    format
        ``"gltf"``, ``"vrm1"``, ``"vrm0"`` or ``"vrma"`` (a VRM animation file: humanoid map
        from ``VRMC_vrm_animation``, no meshes).
    skeleton
        Every scene node, the skin joints and the humanoid map.
    skins, meshes, materials
        As described by their types; ``MeshNode.skin`` indexes ``skins``.
    expressions
        Name → expression, presets first in file order, then custom ones.
    look_at
        VRM lookAt settings, or ``None``.
    animations
        The file's own animations (unique names; unnamed ones are ``animation_<i>``).
    meta
        The VRM ``meta`` object as in the file (licence fields a lab may need to honour).
    warnings
        What was wrong but survivable (skipped primitives, unsupported features, bad binds).
    settings
        Extra per-character settings from ``character.toml`` (empty for a bare model file).
    units
        The file's length unit as baked into ``skeleton.root_matrix``
        (:func:`woz_app.character.units.apply_units`), or ``None`` before it was decided.
    humanoid_source
        Humanoid bone → how it was found: ``"vrm"`` (the file's humanoid), ``"name"`` (joint
        names) or ``"structure"`` (the hierarchy's shape).  Left empty, it is filled at
        construction by :func:`~woz_app.character.humanoid.complete_humanoid`, which also adds
        the structural bones of a plain glTF to ``skeleton.humanoid``.
    """

    name: str
    path: Path | None
    format: str
    skeleton: Skeleton
    skins: tuple[Skin, ...]
    meshes: tuple[MeshNode, ...]
    materials: tuple[Material, ...]
    expressions: dict[str, Expression] = field(default_factory=dict)
    look_at: LookAt | None = None
    animations: tuple[Animation, ...] = ()
    meta: dict[str, Any] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    settings: dict[str, Any] = field(default_factory=dict)
    units: Units | None = None
    humanoid_source: dict[str, str] = field(default_factory=dict)
    spring_bones: SpringBones = field(default_factory=SpringBones)
    """VRM spring bones (:mod:`woz_app.character.spring_bones`); empty: none."""
    constraints: tuple[NodeConstraint, ...] = ()
    """VRM node constraints in evaluation order (:mod:`woz_app.character.node_constraints`)."""

    def __post_init__(self) -> None:
        if not self.humanoid_source:
            from woz_app.character.humanoid import complete_humanoid

            self.humanoid_source = complete_humanoid(self.skeleton, self.format)

    @property
    def n_vertices(self) -> int:
        """Total number of vertices over every mesh primitive."""
        return sum(m.n_vertices for m in self.meshes)

    @property
    def morph_target_names(self) -> tuple[str, ...]:
        """Unique morph target names over every mesh, in mesh order."""
        return tuple(dict.fromkeys(n for m in self.meshes for n in m.target_names))

    @property
    def morph_names(self) -> tuple[str, ...]:
        """Every name a Pose morph channel can drive: expressions, then morph target names."""
        return tuple(dict.fromkeys((*self.expressions, *self.morph_target_names)))

    @property
    def humanoid(self) -> dict[str, str]:
        """Humanoid bone → node (joint) name."""
        return self.skeleton.humanoid_names

    @property
    def clips(self) -> dict[str, float]:
        """Animation name → duration in seconds."""
        return {a.name: a.duration for a in self.animations}

    def animation(self, name: str) -> Animation | None:
        """Return the animation called ``name``, or ``None``."""
        for a in self.animations:
            if a.name == name:
                return a
        return None

    @property
    def file_from_character(self) -> FloatArray:
        """``(4, 4)`` transform from character space back to the file's scene space.

        Undoes the orientation of ``skeleton.root_matrix`` but keeps metres (the unit factor
        of ``units`` stays applied).
        """
        back = np.asarray(np.linalg.inv(self.skeleton.root_matrix), dtype=np.float64)
        if self.units is not None and self.units.scale != 1.0:
            back[:3, :] *= self.units.scale
        return back
