"""A loaded character as a pyrender drawable: :class:`CharacterMesh` (CPU-deformed, GPU-drawn).

pyrender has no GPU skinning and uploads a primitive's vertex buffer once, when the mesh first
enters a renderer's context (formats.md §1.5).  Rebuilding meshes every frame would re-create
VAOs and re-upload indices and textures, so this module keeps the pyrender objects and, each
frame, overwrites the primitive's existing vertex buffer in place:

* pyrender interleaves ``[position(3), normal(3), texcoord_0(2)?, color_0(4)?]`` float32 per
  vertex in ``primitive._buffers[0]`` (``Primitive._add_to_context``);
* :class:`CharacterMesh` keeps a host copy of that interleaved array per primitive, writes the
  deformed positions and normals into its first six columns and calls ``glBufferSubData`` on the
  primitive's buffer (one call per primitive, in the current GL context: ``update`` runs on the
  render thread, as the :class:`~woz_app.render.scene.Drawable` protocol requires);
* before the first upload (no buffer yet) the arrays are put on the primitive instead, so the
  first frame is uploaded with the current pose.

Materials: base colour factor and texture (glTF UVs flipped to GL's bottom-left origin), metallic
and roughness, emissive, double-sided; ``KHR_materials_unlit`` as rough non-metal.  pyrender has
no alpha test, so a ``MASK`` material's cutoff is baked into its texture alpha (0 or 255) and
drawn as ``BLEND``.

Vertices come out of the deformer in character space (VRM 0.x already turned to face +Z), so the
drawable's nodes are identity; the scene's character root applies the pose's root channels.
"""

from __future__ import annotations

import io
import logging
import time
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pyrender

from woz_app.character.animation import animated_state
from woz_app.character.bundled import bundled_character_path
from woz_app.character.character_file import load_character
from woz_app.character.deform import Deformer
from woz_app.character.model import Character, Material, Texture
from woz_app.character.units import apply_units
from woz_app.limits import Limits, current_limits
from woz_app.motion import Pose
from woz_app.render.toon import ToonMaterial

__all__ = ["CharacterMesh", "bundled_character_path", "load_character_drawable"]

_log = logging.getLogger(__name__)


def _texture(material: Material, other: Texture | None = None) -> pyrender.Texture | None:
    """Decode the base colour texture (MASK cutoff baked in), or ``other`` as it is."""
    tex = material.base_color_texture if other is None else other
    if tex is None:
        return None
    from PIL import Image

    limit = current_limits().max_image_pixels
    try:
        with warnings.catch_warnings():
            # the pixel limit below is the policy; PIL's own bomb warning would only repeat it
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            with Image.open(io.BytesIO(tex.data)) as img:
                width, height = img.size
                if width * height > limit:
                    _log.warning(
                        "texture %s not decoded: %dx%d pixels, more than the limit "
                        "max_image_pixels=%d; %s",
                        tex.name,
                        width,
                        height,
                        limit,
                        Limits.how_to_raise("max_image_pixels"),
                    )
                    return None
                rgba = np.asarray(img.convert("RGBA"), dtype=np.uint8)
    except (OSError, ValueError, Image.DecompressionBombError) as exc:
        _log.warning("texture %s not decoded: %s", tex.name, exc)
        return None
    if material.alpha_mode == "MASK" and other is None:
        # pyrender's shader has no alpha test: bake the cutoff into the texture (drawn as BLEND)
        alpha = rgba[..., 3].astype(np.float32) / 255.0 * material.base_color_factor[3]
        rgba = rgba.copy()
        rgba[..., 3] = np.where(alpha >= material.alpha_cutoff, 255, 0).astype(np.uint8)
    sampler = pyrender.Sampler(magFilter=0x2601, minFilter=0x2703)  # LINEAR, LINEAR_MIPMAP_LINEAR
    return pyrender.Texture(source=rgba, source_channels="RGBA", sampler=sampler)


def _material(material: Material | None, with_uvs: bool) -> pyrender.MetallicRoughnessMaterial:
    if material is None:
        return pyrender.MetallicRoughnessMaterial(
            baseColorFactor=(1.0, 1.0, 1.0, 1.0), metallicFactor=0.0, roughnessFactor=0.8
        )
    texture = _texture(material) if with_uvs else None
    factor = material.base_color_factor
    mode = material.alpha_mode
    if mode == "MASK":
        if texture is not None:
            mode, factor = "BLEND", (factor[0], factor[1], factor[2], 1.0)
        else:
            mode = "OPAQUE" if factor[3] >= material.alpha_cutoff else "BLEND"
            factor = (factor[0], factor[1], factor[2], 1.0 if mode == "OPAQUE" else 0.0)
    if material.mtoon is not None:
        return toon_material(material, texture, factor, mode, with_uvs)
    return pyrender.MetallicRoughnessMaterial(
        name=material.name,
        baseColorFactor=factor,
        baseColorTexture=texture,
        metallicFactor=0.0 if material.unlit else material.metallic_factor,
        roughnessFactor=1.0 if material.unlit else material.roughness_factor,
        emissiveFactor=material.emissive_factor,
        alphaMode=mode,
        alphaCutoff=material.alpha_cutoff,
        doubleSided=material.double_sided,
        smooth=True,
    )


def toon_material(
    material: Material,
    texture: pyrender.Texture | None,
    factor: tuple[float, float, float, float],
    mode: str,
    with_uvs: bool,
) -> ToonMaterial:
    """Return the :class:`~woz_app.render.toon.ToonMaterial` of an MToon material.

    ``texture``, ``factor`` and ``mode`` are the base texture and alpha as :func:`_material`
    resolved them (MASK baked into the texture).  A shade texture with the base texture's
    image is drawn from the base texture; another one is decoded separately.
    """
    mtoon = material.mtoon
    assert mtoon is not None
    shade = mtoon.shade_texture
    base = material.base_color_texture
    same = shade is not None and base is not None and (shade is base or shade.data == base.data)
    shade_texture = (
        _texture(material, shade) if with_uvs and shade is not None and not same else None
    )
    return ToonMaterial(
        mtoon,
        shade_texture=shade_texture,
        shade_uses_base=same,
        name=material.name,
        baseColorFactor=factor,
        baseColorTexture=texture,
        metallicFactor=0.0,
        roughnessFactor=1.0,
        emissiveFactor=material.emissive_factor,
        alphaMode=mode,
        alphaCutoff=material.alpha_cutoff,
        doubleSided=material.double_sided,
        smooth=True,
    )


class _LastDeformation:
    """The last pose deformed by a shared :class:`Deformer` and its result (buffers it owns)."""

    __slots__ = ("globals", "pose", "result")

    def __init__(self) -> None:
        self.pose: Pose | None = None
        self.result: tuple[Any, Any] | None = None
        self.globals: npt.NDArray[np.float64] | None = None


class CharacterMesh:
    """Draw and pose one :class:`~woz_app.character.model.Character` in one GL context.

    Parameters
    ----------
    character
        The loaded character.
    clip, time_s
        Optionally show one of the file's own animations at this time (seconds) as the base
        pose under every Pose (for ``woz-app render --clip`` of a model's own clip).
    share_with
        Another mesh of the same character (in another GL context, e.g. the participant
        window): both then use one :class:`Deformer`, and a pose already deformed for one view
        is not deformed again for the other (the views of a frame get the same Pose object).
    outlines
        Draw MToon outlines (inverted hulls, :meth:`_outline_hulls`).  Off by default: each
        outlined material is one more draw a frame (about 0.6 ms of pyrender's Python per
        draw on the 2-core test machine, plus its vertex upload).

    Attributes
    ----------
    deform_ms, upload_ms
        Wall time of the last update's CPU deformation and GL upload, in milliseconds.
    """

    def __init__(
        self,
        character: Character,
        *,
        clip: str | None = None,
        time_s: float = 0.0,
        share_with: CharacterMesh | None = None,
        outlines: bool = False,
    ) -> None:
        # the character.toml ``scale`` override, if any, before anything reads the skeleton
        self.character = apply_units(character)
        self.deformer: Deformer
        self._last: _LastDeformation
        if share_with is not None and share_with.character is character:
            self.deformer = share_with.deformer
            self._last = share_with._last
        else:
            self.deformer = Deformer(character)
            self._last = _LastDeformation()
        self.deform_ms = 0.0
        self.upload_ms = 0.0
        self._base_local = None
        self._clip_cache: dict[str, Any] = {}
        self._base_weights: npt.NDArray[np.float64] | None = None
        if clip is not None and character.animation(clip) is not None:
            local, mesh_weights = animated_state(character, clip, time_s)
            self._base_local = local
            weights = self.deformer.default_weights.copy()
            for mi, w in mesh_weights.items():
                for ti, value in enumerate(w):
                    weights[self.deformer.target_ids[(mi, ti)]] = value
            self._base_weights = weights
        pos, nrm = self._deform(Pose.empty())
        self._prims: list[tuple[pyrender.Primitive, npt.NDArray[np.intp], npt.NDArray[np.float32]]]
        self._prims = []
        self._nodes: list[pyrender.Node] = []
        prims = [self._merged_primitive(group, pos, nrm) for group in self._draw_groups()]
        if outlines:
            prims += self._outline_hulls()
        if prims:
            pmesh = pyrender.Mesh(prims, name=character.name or "character")
            self._nodes.append(pyrender.Node(name="character", mesh=pmesh, matrix=np.eye(4)))

    def _draw_groups(self) -> list[list[tuple[int, int]]]:
        """Group primitives that can be drawn as one: same material and vertex attributes.

        pyrender binds the program, material and every light per primitive in Python (about
        0.4 ms each here), so one draw call per material instead of one per primitive saves
        several milliseconds a frame (the bundled character: 27 primitives, 13 groups).  The
        deformed vertices are already in character space, so primitives of different meshes
        merge freely.
        """
        groups: dict[tuple[int | None, bool, bool], list[tuple[int, int]]] = {}
        for mi, mesh in enumerate(self.character.meshes):
            for pi, prim in enumerate(mesh.primitives):
                if prim.indices.size == 0:
                    continue
                key = (prim.material, prim.uvs is not None, prim.colors is not None)
                groups.setdefault(key, []).append((mi, pi))
        return list(groups.values())

    def _merged_primitive(
        self,
        group: list[tuple[int, int]],
        pos: npt.NDArray[np.float32],
        nrm: npt.NDArray[np.float32],
    ) -> pyrender.Primitive:
        character = self.character
        rows: list[npt.NDArray[np.intp]] = []
        indices: list[npt.NDArray[np.uint32]] = []
        uvs: list[npt.NDArray[np.float32]] = []
        colors: list[npt.NDArray[np.float32]] = []
        offset = 0
        for mi, pi in group:
            prim = character.meshes[mi].primitives[pi]
            sl = self.deformer.slices[(mi, pi)]
            rows.append(np.arange(sl.start, sl.stop, dtype=np.intp))
            indices.append(prim.indices.reshape(-1).astype(np.uint32) + np.uint32(offset))
            if prim.uvs is not None:  # glTF's top-left UV origin → GL's bottom-left
                uvs.append(np.column_stack([prim.uvs[:, 0], 1.0 - prim.uvs[:, 1]]))
            if prim.colors is not None:
                colors.append(np.asarray(prim.colors, dtype=np.float32))
            offset += sl.stop - sl.start
        first = character.meshes[group[0][0]].primitives[group[0][1]]
        mat = character.materials[first.material] if first.material is not None else None
        row_index = np.concatenate(rows)
        gl_uvs = np.concatenate(uvs).astype(np.float32) if uvs else None
        gl_colors = np.concatenate(colors) if colors else None
        primitive = pyrender.Primitive(
            positions=pos[row_index],
            normals=nrm[row_index],
            texcoord_0=gl_uvs,
            color_0=gl_colors,
            indices=np.concatenate(indices).reshape(-1, 3),
            material=_material(mat, gl_uvs is not None),
            mode=4,
        )
        columns = [pos[row_index], nrm[row_index]]
        if gl_uvs is not None:
            columns.append(gl_uvs)
        if gl_colors is not None:
            columns.append(gl_colors)
        host = np.ascontiguousarray(np.hstack(columns), dtype=np.float32)
        self._prims.append((primitive, row_index, host))
        return primitive

    def _outline_hulls(self) -> list[pyrender.Primitive]:
        """Inverted hulls for MToon outlines (:mod:`woz_app.render.toon`), one per outlined group.

        Each shares its group's vertex rows and host array (so :meth:`update` uploads it
        like the group) and reverses the triangles' winding, so back-face culling keeps the
        side of the pushed-out hull that faces away from the viewer.
        """
        hulls: list[pyrender.Primitive] = []
        for prim, rows, host in list(self._prims):
            mat = prim.material
            if not isinstance(mat, ToonMaterial) or mat.outline:
                continue
            if mat.mtoon.outline_width_mode == "none" or mat.mtoon.outline_width <= 0.0:
                continue
            hull = pyrender.Primitive(
                positions=host[:, 0:3].copy(),
                normals=host[:, 3:6].copy(),
                texcoord_0=prim.texcoord_0,
                color_0=prim.color_0,
                indices=np.ascontiguousarray(prim.indices[:, ::-1]),
                material=ToonMaterial(
                    mat.mtoon,
                    outline=True,
                    name=f"{mat.name} outline",
                    baseColorFactor=mat.baseColorFactor,
                    baseColorTexture=mat.baseColorTexture,
                    metallicFactor=0.0,
                    roughnessFactor=1.0,
                    alphaMode=mat.alphaMode,
                    alphaCutoff=mat.alphaCutoff,
                    doubleSided=False,
                ),
                mode=4,
            )
            self._prims.append((hull, rows, host))
            hulls.append(hull)
        return hulls

    @property
    def nodes(self) -> Sequence[pyrender.Node]:
        """One node holding every draw group, identity matrix (vertices are in character space)."""
        return self._nodes

    @property
    def last_globals(self) -> npt.NDArray[np.float64] | None:
        """The last deformation's ``(n_nodes, 4, 4)`` character-space joint matrices.

        For reading only; ``None`` before the first.  The framing's body points come from
        here, so nothing is computed twice.
        """
        return self._last.globals

    @property
    def clip_names(self) -> list[str]:
        """Clips :meth:`clip_pose` can play: ``character.toml`` clips, then the file's own."""
        return list(
            dict.fromkeys((*self.character.settings.get("clips", {}), *self.character.clips))
        )

    def clip_pose(self, name: str, time_s: float) -> Pose:
        """Return the pose of clip ``name`` at ``time_s`` seconds.

        ``character.toml`` clips load with their ``[clips]`` options through
        :func:`woz_app.character.clip_files.load_character_clip`;
        the model's own animations are converted with every animated node as a channel
        (``joints="all"``), so they play on this skeleton as the file describes them.

        Raises
        ------
        RenderError
            No clip of that name, or the clip cannot be loaded.
        """
        from woz_app.errors import WozError
        from woz_app.motion.keyframes import Keyframes
        from woz_app.render.errors import RenderError

        try:
            clip = self._clip_cache.get(name)
            if clip is None:
                files = self.character.settings.get("clips", {})
                if name in files:
                    from woz_app.character.clip_files import load_character_clip

                    clip = load_character_clip(self.character, name)  # with its options
                elif self.character.animation(name) is not None:
                    from woz_app.character.gltf_clips import animation_clip

                    clip = animation_clip(self.character, name, joints="all")
                else:
                    known = ", ".join(self.clip_names) or "none"
                    raise RenderError(f"no clip named {name!r} (clips: {known})")
                self._clip_cache[name] = clip
            return Keyframes(clip).sample(time_s)
        except RenderError:
            raise
        except WozError as exc:
            raise RenderError(f"clip {name!r}: {exc}") from exc

    def _deform(self, pose: Pose) -> tuple[Any, Any]:
        skel = self.character.skeleton
        if self._base_local is None:
            last = self._last
            if last.pose is not pose or last.result is None:
                last.pose = pose
                last.globals = skel.pose_globals(pose)
                last.result = self.deformer.deform(last.globals, self.deformer.target_weights(pose))
            result: tuple[Any, Any] = last.result
            return result
        self._last.pose = None  # the shared buffers are about to hold another deformation
        base = self._base_local
        rot = skel.local_rotations(pose, base.rotations)
        globals_ = skel.global_matrices(type(base)(base.translations, rot, base.scales))
        self._last.globals = globals_
        weights = self.deformer.target_weights(pose)
        if self._base_weights is not None:
            undefined = weights == self.deformer.default_weights
            weights = np.where(undefined, self._base_weights, weights)
        return self.deformer.deform(globals_, weights)

    def update(self, pose: Pose) -> None:
        """Deform for ``pose`` and overwrite the vertex buffers in place (GL thread only)."""
        t0 = time.perf_counter()
        pos, nrm = self._deform(pose)
        t1 = time.perf_counter()
        uploaded = False
        written: set[int] = set()  # an outline hull shares its group's host array
        for prim, rows, host in self._prims:
            if id(host) not in written:
                written.add(id(host))
                host[:, 0:3] = pos[rows]
                host[:, 3:6] = nrm[rows]
            buffers = getattr(prim, "_buffers", None)
            if buffers:
                if not uploaded:
                    from OpenGL import GL

                    uploaded = True
                GL.glBindBuffer(GL.GL_ARRAY_BUFFER, buffers[0])
                GL.glBufferSubData(GL.GL_ARRAY_BUFFER, 0, host.nbytes, host)
            else:
                prim.positions = host[:, 0:3].copy()
                prim.normals = host[:, 3:6].copy()
        if uploaded:
            from OpenGL import GL

            GL.glBindBuffer(GL.GL_ARRAY_BUFFER, 0)
        t2 = time.perf_counter()
        self.deform_ms = (t1 - t0) * 1e3
        self.upload_ms = (t2 - t1) * 1e3


def load_character_drawable(
    path: Path | None, *, clip: str | None = None, time_s: float = 0.0
) -> Any:
    """Return a drawable for a character file/folder (``None``: the bundled character).

    Falls back to the primitive figure when ``path`` is ``None`` and nothing is bundled.
    Loader errors (``CharacterError``) propagate with their messages.
    """
    if path is None:
        path = bundled_character_path()
        if path is None:
            from woz_app.render.figure import PrimitiveFigure

            return PrimitiveFigure()
    return CharacterMesh(load_character(path), clip=clip, time_s=time_s)
