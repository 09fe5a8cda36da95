"""An MToon approximation in pyrender: :class:`ToonMaterial` and :func:`install_toon`.

pyrender picks one shader program per primitive in ``Renderer._get_primitive_program``, from
``mesh.vert``/``mesh.frag`` of its own shader cache and defines derived from the primitive.
:func:`install_toon` wraps that method *on one renderer instance* (pyrender itself is not
patched): for a primitive whose material is a :class:`ToonMaterial`, in a colour pass, it
builds the same program request against this module's ``shaders/toon.vert``/``toon.frag``
(a second :class:`pyrender.shader_program.ShaderProgramCache`), binds it and sets the
``mtoon.*`` uniforms.  pyrender then binds lights, material factors and textures and draws as
usual; depth and shadow passes keep pyrender's programs.  Every other material renders
exactly as before.

What the toon program does, per pixel (VRMC_materials_mtoon-1.0 "Lighting", "Rim"):

* for each directional light: ``s = linearstep(-1 + toony, 1 - toony, N·L' + shift)``, where
  ``N·L' = lerp(-1, 1, (N·L + 1) / 2 · lit)`` darkens N·L by the shadow map's lit fraction as
  MToon does; ``colour += lerp(shade, lit, s) · radiance / π`` (the ``/π`` keeps pyrender's
  light units: a lit MToon surface is as bright as pyrender's Lambert surface facing the
  light);
* point and spot lights (the scene's fill and rim) add ``lit · s_key · radiance / π`` with
  the *first directional light's* ramp ``s_key`` (their own ramp if there is none): they
  brighten the key's lit side and leave the shade side in the shade colour, the look of a
  one-light VRoid scene.  Giving each its own lit/shade ramp, as MToon's additive passes do,
  washed the shade colour out under the three-point lighting of
  :class:`~woz_app.render.scene.Lighting` (fill from the front);
* ambient ``+= ambient · lit`` (a uniform ambient makes ``giEqualizationFactor`` moot);
* rim ``+= rim_colour · clamp(1 − N·V + lift, 0, 1)^power · lerp(1, light, rim_lighting_mix)``;
* emissive added; back faces of double-sided surfaces use the flipped normal; output
  encoded like pyrender's (``pow(c, 1/2.2)``, clamped).

``lit`` is base colour factor × base texture (× vertex colour); ``shade`` is the shade colour
× the shade texture (the base texture's own texels when the file names the same image).
Alpha is the base alpha, so OPAQUE, MASK (cutoff baked into the texture by
:mod:`~woz_app.render.character_mesh`) and BLEND behave as for the PBR materials.

Outlines (opt-in, ``CharacterMesh(outlines=True)``) are an inverted hull: a second primitive
sharing the group's vertex data, with reversed winding (so back-face culling keeps the hull's
far side), drawn by the same program with ``TOON_OUTLINE`` pushing vertices along their
normals (metres, or a fraction of the viewport height in screen mode: 1 = the whole height)
in the outline colour (``outline_lighting_mix`` towards the incoming light).

Not done: matcap, shading-shift and rim multiply textures, UV animation, normal maps, the
outline width texture, screen-mode outline distance scaling, render queue offsets (pyrender
sorts transparent meshes by distance), ``transparentWithZWrite`` (pyrender always writes
depth).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pyrender
from OpenGL import GL
from pyrender.constants import ProgramFlags, RenderFlags
from pyrender.shader_program import ShaderProgramCache

from woz_app.character.mtoon import MToon

__all__ = ["SHADER_DIR", "ToonMaterial", "install_toon"]

SHADER_DIR = Path(__file__).resolve().parent / "shaders"
"""Folder of ``toon.vert`` and ``toon.frag``."""

_NOT_COLOUR = RenderFlags.DEPTH_ONLY | RenderFlags.FLAT | RenderFlags.SEG
_OUTLINE_MODES = {"worldCoordinates": 1.0, "screenCoordinates": 2.0}
_MAX_CHOSEN = 512
"""Programs remembered per (primitive, flags) before the memo starts over (it holds the
primitives, so a desk that loads character after character must not keep them all)."""


class ToonMaterial(pyrender.MetallicRoughnessMaterial):  # type: ignore[misc]
    """A pyrender material drawn by the toon program (when the renderer has it installed).

    Parameters
    ----------
    mtoon
        The MToon parameters.
    shade_texture
        A separate shade multiply texture (sRGB), or ``None``.
    shade_uses_base
        Multiply the shade colour by the base colour texture (the file's shade texture is
        the base texture's image).
    outline
        Draw this material as the outline hull (outline colour, pushed along normals).
    **kwargs
        :class:`pyrender.MetallicRoughnessMaterial` arguments (base colour, alpha mode...).
        A renderer without :func:`install_toon` draws it as that PBR material.
    """

    def __init__(
        self,
        mtoon: MToon,
        *,
        shade_texture: pyrender.Texture | None = None,
        shade_uses_base: bool = False,
        outline: bool = False,
        **kwargs: Any,
    ) -> None:
        super().__init__(**kwargs)
        self.mtoon = mtoon
        self.shade_texture = shade_texture
        self.outline = outline
        defines: dict[str, int] = {}
        if shade_texture is not None:
            defines["TOON_SHADE_TEX"] = 1
        elif shade_uses_base and kwargs.get("baseColorTexture") is not None:
            defines["TOON_SHADE_USES_BASE_TEX"] = 1
        if outline:
            defines["TOON_OUTLINE"] = 1
        self.toon_defines = defines
        m = mtoon
        self._uniforms: tuple[tuple[str, npt.NDArray[np.float32]], ...] = (
            ("mtoon_shade", np.array([*m.shade_color, m.shading_shift], dtype=np.float32)),
            (
                "mtoon_params",
                np.array(
                    [m.shading_toony, m.rim_fresnel_power, m.rim_lift, m.rim_lighting_mix],
                    dtype=np.float32,
                ),
            ),
            ("mtoon_rim", np.array([*m.rim_color, 0.0], dtype=np.float32)),
            (
                "mtoon_outline",
                np.array([*m.outline_color, m.outline_lighting_mix], dtype=np.float32),
            ),
        )

    def _compute_textures(self) -> set[pyrender.Texture]:
        textures: set[pyrender.Texture] = super()._compute_textures()
        if self.shade_texture is not None:
            textures.add(self.shade_texture)
        return textures

    def bind(self, program: Any, renderer: Any) -> None:
        """Set the ``mtoon_*`` uniforms (and the shade texture) on the bound ``program``.

        Uniform locations are looked up once per program and kept on it: pyrender's
        ``set_uniform`` asks GL for the location on every call, which would cost more than
        the draw itself here.
        """
        locations: dict[str, int] | None = getattr(program, "_woz_locations", None)
        if locations is None:
            pid = program._program_id
            names = [name for name, _ in self._uniforms] + ["outline_params"]
            locations = {n: int(GL.glGetUniformLocation(pid, n)) for n in names}
            program._woz_locations = locations
        for name, value in self._uniforms:
            GL.glUniform4fv(locations[name], 1, value)
        if self.outline:
            aspect = renderer.viewport_width / max(renderer.viewport_height, 1)
            mode = _OUTLINE_MODES.get(self.mtoon.outline_width_mode, 1.0)
            params = np.array([self.mtoon.outline_width, mode, aspect], dtype=np.float32)
            GL.glUniform3fv(locations["outline_params"], 1, params)
        if self.shade_texture is not None:
            renderer._bind_texture(self.shade_texture, "mtoon_shade_texture", program)


class _ToonPrograms:
    """Stands in for the renderer's program cache while a toon program is requested."""

    def __init__(self, cache: ShaderProgramCache, extra: dict[str, int]) -> None:
        self.cache, self.extra = cache, extra

    def get_program(
        self,
        vertex_shader: str,
        fragment_shader: str,
        geometry_shader: str | None = None,
        defines: dict[str, Any] | None = None,
    ) -> Any:
        merged = {**(defines or {}), **self.extra}
        return self.cache.get_program("toon.vert", "toon.frag", None, merged)


def install_toon(renderer: Any) -> None:
    """Let ``renderer`` (a :class:`pyrender.renderer.Renderer`) draw :class:`ToonMaterial`.

    Idempotent.  Wraps the instance's ``_get_primitive_program`` and ``delete`` (the toon
    programs are freed with the renderer's own); call it with the renderer's context current
    or before its first frame.  Written against pyrender 0.1.45's renderer (the version
    uv.lock pins).
    """
    if getattr(renderer, "_woz_toon_cache", None) is not None:
        return
    cache = ShaderProgramCache(shader_dir=str(SHADER_DIR))
    original = renderer._get_primitive_program
    original_delete = renderer.delete
    chosen: dict[tuple[int, int, int], tuple[Any, Any, Any]] = {}
    """(primitive id, flags, program flags) → (primitive, program, material) already chosen."""

    def get_program(primitive: Any, flags: int, program_flags: int) -> Any:
        material = primitive.material
        if (
            not isinstance(material, ToonMaterial)
            or not program_flags & ProgramFlags.USE_MATERIAL
            or flags & _NOT_COLOUR
        ):
            return original(primitive, flags, program_flags)
        key = (id(primitive), int(flags), int(program_flags))
        hit = chosen.get(key)
        if hit is not None and hit[0] is primitive and hit[2] is material:
            program = hit[1]
        else:  # pyrender derives the defines; our cache builds the toon program from them
            saved = renderer._program_cache
            renderer._program_cache = _ToonPrograms(cache, material.toon_defines)
            try:
                program = original(primitive, flags, program_flags)
            finally:
                renderer._program_cache = saved
            if len(chosen) >= _MAX_CHOSEN:  # old characters' primitives: let them go
                chosen.clear()
            chosen[key] = (primitive, program, material)
        program._bind()
        material.bind(program, renderer)
        return program

    def delete() -> None:
        chosen.clear()
        cache.clear()
        original_delete()

    renderer._get_primitive_program = get_program
    renderer.delete = delete
    renderer._woz_toon_cache = cache
