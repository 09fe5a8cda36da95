"""VRM MToon material parameters: :class:`MToon`, read from VRM 1.0 and VRM 0.x.

* VRM 1.0: the glTF material's ``extensions.VRMC_materials_mtoon`` (VRMC_materials_mtoon-1.0);
  colours are linear, the values are used as the specification defines them.
* VRM 0.x: ``extensions.VRM.materialProperties[i]`` with ``shader == "VRM/MToon"`` (the entry
  of the same index as the glTF material, else the one of the same name).  Its colours
  (``_ShadeColor``, ``_RimColor``, ``_OutlineColor``) are sRGB and are turned linear; the
  parameters are migrated to their 1.0 meaning as UniVRM's ``MToon10Migrator`` and the
  specification's migration notes do:

  - the 0.x lit/shade boundary runs from ``_ShadeShift`` (fully shaded) to
    ``lerp(1, _ShadeShift, _ShadeToony)`` (fully lit); 1.0 ``shadingToonyFactor`` is
    ``(2 - width) / 2`` of that range and ``shadingShiftFactor`` minus its centre;
  - ``giEqualizationFactor = 1 - _IndirectLightIntensity``;
  - ``_OutlineWidth`` is in centimetres (world mode: × 0.01 m) or percent of the screen height
    (screen mode: × 0.005, 1.0 counts half the height as 1);
  - ``_OutlineColorMode`` 0 (fixed) means ``outlineLightingMixFactor = 0``.

Hostile values never fail a load: a non-number, a non-finite number or a short colour uses
the default; an out-of-range value is clamped; each appends one warning naming the material
and the field (never the value's text).  Nothing here renders.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from woz_app.character.model import Texture

__all__ = [
    "OUTLINE_MODES",
    "MToon",
    "migrate_shading",
    "mtoon_v0",
    "mtoon_v1",
    "read_mtoon",
    "srgb_to_linear",
    "toon_ramp",
]

OUTLINE_MODES = ("none", "worldCoordinates", "screenCoordinates")
"""VRM 1.0 ``outlineWidthMode`` values."""

RGB = tuple[float, float, float]
TextureLookup = Callable[[Any, str], Texture | None]
"""``lookup(texture_info, where)``: the glTF texture an MToon texture slot refers to, or None."""


@dataclass(frozen=True, eq=False)
class MToon:
    """MToon 1.0 parameters of one material (VRM 0.x values already migrated).

    Colours are linear RGB in ``[0, 1]``.  Attributes follow ``VRMC_materials_mtoon`` names
    (``shadeColorFactor`` → ``shade_color``) and defaults.

    Attributes
    ----------
    shade_color, shade_texture
        Colour of the shaded side, multiplied by ``shade_texture`` (sRGB) when present.
    shading_shift
        Added to N·L before the ramp; negative shifts the boundary towards the light.
        Clamped to ``[-1, 1]``.
    shading_toony
        0: the ramp spans N·L in ``[-1, 1]`` (smooth); 1: a hard step. ``[0, 1]``.
    gi_equalization
        How much the ambient light is evened out over the normal sphere ``[0, 1]``.
    rim_color, rim_fresnel_power, rim_lift, rim_lighting_mix
        Parametric rim: ``rim_color · clamp(1 − N·V + rim_lift, 0, 1) ^ rim_fresnel_power``,
        multiplied by ``lerp(1, incoming light, rim_lighting_mix)``.
    matcap_factor
        MatCap colour (parsed; not rendered).
    outline_width_mode, outline_width, outline_color, outline_lighting_mix
        Outline: ``"none"``, ``"worldCoordinates"`` (``outline_width`` metres) or
        ``"screenCoordinates"`` (fraction of the screen height); colour and lighting mix.
    transparent_with_z_write
        A ``BLEND`` material that still writes depth.
    render_queue_offset
        ``renderQueueOffsetNumber`` in ``[-9, 9]`` (parsed; pyrender orders by distance).
    version
        ``"1.0"`` or ``"0.x"``: where the parameters came from.
    """

    shade_color: RGB = (1.0, 1.0, 1.0)
    shade_texture: Texture | None = None
    shading_shift: float = 0.0
    shading_toony: float = 0.9
    gi_equalization: float = 0.9
    rim_color: RGB = (0.0, 0.0, 0.0)
    rim_fresnel_power: float = 1.0
    rim_lift: float = 0.0
    rim_lighting_mix: float = 0.0
    matcap_factor: RGB = (0.0, 0.0, 0.0)
    outline_width_mode: str = "none"
    outline_width: float = 0.0
    outline_color: RGB = (0.0, 0.0, 0.0)
    outline_lighting_mix: float = 1.0
    transparent_with_z_write: bool = False
    render_queue_offset: int = 0
    version: str = "1.0"


def srgb_to_linear(c: float) -> float:
    """One sRGB-encoded channel in ``[0, 1]`` → linear (the IEC 61966-2-1 curve)."""
    return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4


class _Reader:
    """Typed, clamping reads from one JSON object; problems become warnings."""

    def __init__(self, obj: dict[str, Any], where: str, warnings: list[str]) -> None:
        self.obj, self.where, self.warnings = obj, where, warnings

    def _warn(self, key: str, problem: str) -> None:
        self.warnings.append(f"{self.where}.{key} {problem}")

    def number(
        self, key: str, default: float, lo: float = -math.inf, hi: float = math.inf
    ) -> float:
        value = self.obj.get(key)
        if value is None:
            return default
        if (
            isinstance(value, bool)
            or not isinstance(value, (int, float))
            or not math.isfinite(float(value))
        ):
            self._warn(key, "is not a finite number; using the default")
            return default
        x = float(value)
        if not lo <= x <= hi:
            self._warn(key, f"is outside [{lo:g}, {hi:g}]; clamped")
            x = min(max(x, lo), hi)
        return x

    def color(self, key: str, default: RGB, *, srgb: bool = False) -> RGB:
        value = self.obj.get(key)
        if value is None:
            return default
        ok = isinstance(value, list) and len(value) >= 3
        channels: list[float] = []
        if ok:
            for c in value[:3]:
                if isinstance(c, bool) or not isinstance(c, (int, float)):
                    ok = False
                    break
                if not math.isfinite(float(c)):
                    ok = False
                    break
                channels.append(float(c))
        if not ok:
            self._warn(key, "is not a colour of 3 finite numbers; using the default")
            return default
        if any(not 0.0 <= c <= 1.0 for c in channels):
            self._warn(key, "has channels outside [0, 1]; clamped")
        clamped = [min(max(c, 0.0), 1.0) for c in channels]
        if srgb:
            clamped = [srgb_to_linear(c) for c in clamped]
        return (clamped[0], clamped[1], clamped[2])


def _obj(value: Any) -> dict[str, Any]:
    return value if isinstance(value, dict) else {}


def mtoon_v1(ext: dict[str, Any], where: str, lookup: TextureLookup, warnings: list[str]) -> MToon:
    """Read a ``VRMC_materials_mtoon`` object (``where`` names it in warnings)."""
    r = _Reader(ext, where, warnings)
    mode = ext.get("outlineWidthMode", "none")
    if mode not in OUTLINE_MODES:
        r._warn("outlineWidthMode", "is not none/worldCoordinates/screenCoordinates; using none")
        mode = "none"
    z_write = ext.get("transparentWithZWrite", False)
    if not isinstance(z_write, bool):
        r._warn("transparentWithZWrite", "is not a boolean; using false")
        z_write = False
    shade_ref = ext.get("shadeMultiplyTexture")
    return MToon(
        shade_color=r.color("shadeColorFactor", (1.0, 1.0, 1.0)),
        shade_texture=lookup(shade_ref, f"{where}.shadeMultiplyTexture")
        if shade_ref is not None
        else None,
        shading_shift=r.number("shadingShiftFactor", 0.0, -1.0, 1.0),
        shading_toony=r.number("shadingToonyFactor", 0.9, 0.0, 1.0),
        gi_equalization=r.number("giEqualizationFactor", 0.9, 0.0, 1.0),
        rim_color=r.color("parametricRimColorFactor", (0.0, 0.0, 0.0)),
        rim_fresnel_power=r.number("parametricRimFresnelPowerFactor", 1.0, 0.0, 100.0),
        rim_lift=r.number("parametricRimLiftFactor", 0.0, -1e6, 1e6),
        rim_lighting_mix=r.number("rimLightingMixFactor", 0.0, 0.0, 1.0),
        matcap_factor=r.color("matcapFactor", (0.0, 0.0, 0.0)),
        outline_width_mode=str(mode),
        outline_width=r.number("outlineWidthFactor", 0.0, 0.0, 1.0),
        outline_color=r.color("outlineColorFactor", (0.0, 0.0, 0.0)),
        outline_lighting_mix=r.number("outlineLightingMixFactor", 1.0, 0.0, 1.0),
        transparent_with_z_write=z_write,
        render_queue_offset=round(r.number("renderQueueOffsetNumber", 0.0, -9.0, 9.0)),
        version="1.0",
    )


def toon_ramp(n_dot_l: float, shift: float, toony: float) -> float:
    """MToon 1.0's lit share: ``linearstep(-1 + toony, 1 - toony, n_dot_l + shift)``.

    0 is fully shaded, 1 fully lit; ``toony = 1`` is a step at ``n_dot_l = -shift`` (the
    shader guards the zero width the same way).  What ``shaders/toon.frag`` computes.
    """
    lo, hi = -1.0 + toony, 1.0 - toony
    return min(max((n_dot_l + shift - lo) / max(hi - lo, 1e-4), 0.0), 1.0)


def migrate_shading(shift0: float, toony0: float) -> tuple[float, float]:
    """VRM 0.x ``(_ShadeShift, _ShadeToony)`` → 1.0 ``(shadingShift, shadingToony)``.

    0.x ramps N·L linearly from ``_ShadeShift`` (shaded) to ``lerp(1, _ShadeShift,
    _ShadeToony)`` (lit); the 1.0 pair returned gives the same ramp with :func:`toon_ramp`.
    """
    range_min = shift0
    range_max = 1.0 + (shift0 - 1.0) * toony0  # lerp(1, shift, toony)
    toony = min(max((2.0 - (range_max - range_min)) * 0.5, 0.0), 1.0)
    shift = min(max(-(range_max + range_min) * 0.5, -1.0), 1.0)
    return shift, toony


def mtoon_v0(
    props: dict[str, Any], where: str, lookup: TextureLookup, warnings: list[str]
) -> MToon:
    """Read a VRM 0.x ``materialProperties`` entry of shader ``VRM/MToon``, migrated to 1.0."""
    floats = _Reader(_obj(props.get("floatProperties")), f"{where}.floatProperties", warnings)
    vectors = _Reader(_obj(props.get("vectorProperties")), f"{where}.vectorProperties", warnings)
    textures = _obj(props.get("textureProperties"))
    shift0 = floats.number("_ShadeShift", 0.0, -1.0, 1.0)
    toony0 = floats.number("_ShadeToony", 0.9, 0.0, 1.0)
    shift, toony = migrate_shading(shift0, toony0)
    mode_index = round(floats.number("_OutlineWidthMode", 0.0, 0.0, 2.0))
    mode = OUTLINE_MODES[mode_index]
    width0 = floats.number("_OutlineWidth", 0.5, 0.0, 100.0)
    width = {"none": 0.0, "worldCoordinates": width0 * 0.01, "screenCoordinates": width0 * 0.005}
    fixed_colour = round(floats.number("_OutlineColorMode", 0.0, 0.0, 1.0)) == 0
    blend = round(floats.number("_BlendMode", 0.0, 0.0, 3.0))
    shade_ref = textures.get("_ShadeTexture")
    return MToon(
        shade_color=vectors.color("_ShadeColor", (0.97, 0.81, 0.86), srgb=True),
        shade_texture=lookup({"index": shade_ref}, f"{where}.textureProperties._ShadeTexture")
        if shade_ref is not None
        else None,
        shading_shift=shift,
        shading_toony=toony,
        gi_equalization=1.0 - floats.number("_IndirectLightIntensity", 0.1, 0.0, 1.0),
        rim_color=vectors.color("_RimColor", (0.0, 0.0, 0.0), srgb=True),
        rim_fresnel_power=floats.number("_RimFresnelPower", 1.0, 0.0, 100.0),
        rim_lift=floats.number("_RimLift", 0.0, -1e6, 1e6),
        rim_lighting_mix=floats.number("_RimLightingMix", 0.0, 0.0, 1.0),
        matcap_factor=(1.0, 1.0, 1.0) if "_SphereAdd" in textures else (0.0, 0.0, 0.0),
        outline_width_mode=mode,
        outline_width=min(width[mode], 1.0),
        outline_color=vectors.color("_OutlineColor", (0.0, 0.0, 0.0), srgb=True),
        outline_lighting_mix=0.0
        if fixed_colour
        else floats.number("_OutlineLightingMix", 1.0, 0.0, 1.0),
        transparent_with_z_write=blend == 3,
        render_queue_offset=0,
        version="0.x",
    )


def _v0_entry(root_extensions: dict[str, Any], index: int, name: str) -> dict[str, Any] | None:
    props = _obj(root_extensions.get("VRM")).get("materialProperties")
    if not isinstance(props, list):
        return None
    entry = props[index] if index < len(props) else None
    if not isinstance(entry, dict) or (entry.get("name") != name and name):
        entry = next((p for p in props if isinstance(p, dict) and p.get("name") == name), entry)
    return entry if isinstance(entry, dict) else None


def read_mtoon(
    material: dict[str, Any],
    index: int,
    root_extensions: dict[str, Any],
    lookup: TextureLookup,
    warnings: list[str],
) -> MToon | None:
    """Return the MToon parameters of glTF material ``index``, or ``None`` if it has none.

    Parameters
    ----------
    material
        The glTF material object.
    index
        Its index in ``materials`` (VRM 0.x ``materialProperties`` are parallel to it).
    root_extensions
        The document's top-level ``extensions`` (for VRM 0.x).
    lookup
        Resolves a texture info (``{"index": i, ...}``) to a loaded texture, warning itself
        when it cannot.
    warnings
        Problems found are appended here.
    """
    where = f"materials[{index}]"
    ext = _obj(material.get("extensions")).get("VRMC_materials_mtoon")
    if ext is not None:
        if not isinstance(ext, dict):
            warnings.append(f"{where}.extensions.VRMC_materials_mtoon is not an object; ignored")
            return None
        return mtoon_v1(ext, f"{where}.extensions.VRMC_materials_mtoon", lookup, warnings)
    name = material.get("name")
    entry = _v0_entry(root_extensions, index, name if isinstance(name, str) else "")
    if entry is None or entry.get("shader") != "VRM/MToon":
        return None
    return mtoon_v0(entry, f"{where} (VRM materialProperties)", lookup, warnings)
