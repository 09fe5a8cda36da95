"""The character's materials: glTF PBR base colours (linear RGBA) and roughness."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["MATERIALS", "MaterialSpec", "srgb"]


def srgb(r: int, g: int, b: int) -> tuple[float, float, float, float]:
    """Return the linear RGBA of an 8-bit sRGB colour (opaque)."""

    def lin(c: int) -> float:
        x = c / 255.0
        return round(x / 12.92 if x <= 0.04045 else ((x + 0.055) / 1.055) ** 2.4, 5)

    return (lin(r), lin(g), lin(b), 1.0)


@dataclass(frozen=True)
class MaterialSpec:
    """A material: name, linear base colour, roughness (metallic is always 0)."""

    name: str
    color: tuple[float, float, float, float]
    roughness: float


MATERIALS: dict[str, MaterialSpec] = {
    m.name: m
    for m in (
        MaterialSpec("skin", srgb(226, 176, 148), 0.62),
        MaterialSpec("head", (1.0, 1.0, 1.0, 1.0), 0.6),  # coloured by COLOR_0
        MaterialSpec("lips", srgb(196, 118, 112), 0.48),
        MaterialSpec("hair", srgb(74, 48, 34), 0.7),
        MaterialSpec("brows", srgb(84, 58, 42), 0.8),
        MaterialSpec("sclera", srgb(240, 236, 230), 0.3),
        MaterialSpec("iris", srgb(92, 112, 84), 0.25),
        MaterialSpec("irisRing", srgb(46, 56, 44), 0.25),
        MaterialSpec("pupil", srgb(8, 8, 8), 0.2),
        MaterialSpec("teeth", srgb(232, 226, 210), 0.35),
        MaterialSpec("mouth", (1.0, 1.0, 1.0, 1.0), 0.5),  # coloured by COLOR_0
        MaterialSpec("sweater", srgb(52, 96, 122), 0.92),
        MaterialSpec("trousers", srgb(58, 58, 68), 0.85),
        MaterialSpec("shoes", srgb(72, 46, 34), 0.5),
        MaterialSpec("soles", srgb(205, 198, 186), 0.8),
    )
}
"""Every material by name."""
