"""A model's length unit: detect the factor to metres and bake it into the skeleton.

glTF says metres, but exports from other tools often are in centimetres, millimetres or inches.
The factor is decided from one height of the model at rest, in file units:

* with humanoid bones: the ``head`` joint (else the mean of the eyes, else ``neck``) above the
  feet (the lowest of ``leftFoot``/``rightFoot``/``leftToes``/``rightToes``, else the lowest
  joint), :func:`humanoid_height`;
* else the height of the skinned, morphed rest vertices; without vertices, of the joints.

:func:`decide_units` maps that height to a factor: a height already in
:data:`PLAUSIBLE_M` is metres (factor 1); else the first of centimetres (0.01), millimetres
(0.001) and inches (0.0254) that brings it into the range; else 1.  A ``scale`` in
``character.toml`` (``character.settings["scale"]``) overrides the detection.  When even the
scaled height is outside :data:`SANE_M` the result carries a warning.

:func:`apply_units` bakes the factor into ``Skeleton.root_matrix`` (a uniform scale applied
after the file's orientation), so that every consumer (deformed vertices, framing, file clips'
root motion, ``woz-app inspect`` bounds) sees metres.  Pose root channels are metres already
and are applied above the skeleton, so they are never scaled.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from woz_app.character.model import Character
from woz_app.character.skeleton import Skeleton

__all__ = [
    "PLAUSIBLE_M",
    "SANE_M",
    "UNIT_FACTORS",
    "Units",
    "apply_units",
    "decide_units",
    "humanoid_height",
    "measure_height",
    "resolve_units",
]

PLAUSIBLE_M = (0.5, 2.5)
"""Heights (metres) a detected unit must bring the model into."""
SANE_M = (0.3, 4.0)
"""Heights (metres) outside which the scaled character gets a size warning."""
UNIT_FACTORS = (("centimetres", 0.01), ("millimetres", 0.001), ("inches", 0.0254))
"""Units tried, in order, when the height is not plausible in metres."""


@dataclass(frozen=True, slots=True)
class Units:
    """The factor from file units to metres and why it was chosen.

    Attributes
    ----------
    scale
        Metres per file unit (positive, finite).
    reason
        One line saying how ``scale`` was decided.
    height
        The measured height in file units (``0`` when nothing could be measured).
    warning
        A one-line warning when the scaled height is implausible, else ``None``.
    """

    scale: float
    reason: str
    height: float = 0.0
    warning: str | None = None

    @property
    def height_m(self) -> float:
        """The measured height in metres."""
        return self.height * self.scale

    def as_json(self) -> dict[str, Any]:
        """``{"scale", "reason"}`` for ``woz-app inspect``."""
        return {"scale": self.scale, "reason": self.reason}


def decide_units(height: float, what: str = "height", override: float | None = None) -> Units:
    """Return the units for a model whose rest ``height`` is in file units.

    Parameters
    ----------
    height
        The measured height (file units); non-finite or non-positive means unmeasurable
        (factor 1, or the override).
    what
        What was measured, for the reason text (e.g. ``"humanoid head height"``).
    override
        The ``character.toml`` ``scale``; used as given when positive and finite.
    """
    h = float(height) if math.isfinite(height) and height > 0.0 else 0.0
    lo, hi = PLAUSIBLE_M
    if override is not None and math.isfinite(override) and override > 0.0:
        scale = float(override)
        reason = f"scale {scale:g} from character.toml"
    elif h == 0.0:
        scale, reason = 1.0, f"metres assumed: the {what} could not be measured"
    elif lo <= h <= hi:
        scale, reason = 1.0, f"metres: {what} {h:.3g} is a plausible height in metres"
    else:
        found = next(((u, f) for u, f in UNIT_FACTORS if lo <= h * f <= hi), None)
        if found is None:
            scale = 1.0
            reason = f"metres assumed: {what} {h:.3g} fits no known unit"
        else:
            scale = found[1]
            reason = f"{found[0]}: {what} {h:.3g} is {h * scale:.3g} m"
    warning = None
    if h > 0.0 and not SANE_M[0] <= h * scale <= SANE_M[1]:
        warning = (
            f"the character is implausibly sized: {h * scale:.3g} m tall ({reason}); if its "
            f"unit is not the one detected, set scale = <metres per file unit> in character.toml"
        )
    return Units(scale=scale, reason=reason, height=h, warning=warning)


_TOP_BONES = ("head",)
_EYES = ("leftEye", "rightEye")
_FEET = ("leftFoot", "rightFoot", "leftToes", "rightToes")


def humanoid_height(skeleton: Skeleton) -> float | None:
    """Return the head (else eyes, else neck) height above the feet, in file units.

    ``None`` when the skeleton has no such humanoid bone.  Measured on the rest globals with
    the skeleton's current ``root_matrix`` (so call it before any unit is baked in).
    """
    ys = skeleton.rest_global[:, 1, 3]
    hum = skeleton.humanoid

    def bone_ys(names: tuple[str, ...]) -> list[float]:
        return [float(ys[hum[n]]) for n in names if n in hum]

    tops = bone_ys(_TOP_BONES) or bone_ys(_EYES) or bone_ys(("neck",))
    if not tops or skeleton.n_nodes == 0:
        return None
    feet = bone_ys(_FEET)
    bottom = min(feet) if feet else float(ys.min())
    return sum(tops) / len(tops) - bottom


def measure_height(character: Character) -> tuple[float, str]:
    """Return ``(height in file units, what was measured)`` of a character at rest."""
    h = humanoid_height(character.skeleton)
    if h is not None and h > 0.0:
        return h, "humanoid head height"
    if any(m.primitives for m in character.meshes):
        from woz_app.character.deform import Deformer
        from woz_app.motion import Pose

        pos, _ = Deformer(character).deform_pose(Pose.empty())
        pts = np.asarray(pos, dtype=np.float64)
        if len(pts) and np.all(np.isfinite(pts)):
            return float(np.ptp(pts[:, 1])), "skinned rest height"
    ys = character.skeleton.rest_global[:, 1, 3]
    if len(ys):
        return float(np.ptp(ys)), "joint height"
    return 0.0, "height"


def resolve_units(character: Character) -> Units:
    """Decide the units of a character whose skeleton has no unit baked in yet."""
    height, what = measure_height(character)
    override = character.settings.get("scale")
    return decide_units(height, what, float(override) if override is not None else None)


def apply_units(character: Character) -> Character:
    """Decide the character's units and bake them into its skeleton (in place; returned).

    Idempotent: a character that already has ``units`` is rescaled only when its
    ``settings["scale"]`` asks for a different factor.  The size warning, if any, is appended
    to ``character.warnings`` once.
    """
    current = character.units
    if current is None:
        units = resolve_units(character)
        base = 1.0
    else:
        override = character.settings.get("scale")
        if override is None or float(override) == current.scale:
            return character
        units = decide_units(current.height, "height", float(override))
        base = current.scale
    if units.scale != base:
        character.skeleton = _scaled(character.skeleton, units.scale / base)
    if current is not None and current.warning in character.warnings:
        character.warnings.remove(current.warning)
    if units.warning is not None and units.warning not in character.warnings:
        character.warnings.append(units.warning)
    character.units = units
    return character


def _scaled(skel: Skeleton, factor: float) -> Skeleton:
    root = skel.root_matrix @ np.diag([factor, factor, factor, 1.0])
    return Skeleton(
        skel.names,
        skel.parents,
        skel.rest.translations,
        skel.rest.rotations,
        skel.rest.scales,
        joints=skel.joints,
        humanoid=skel.humanoid,
        root_matrix=root,
    )
