"""Canonical channel names: the VRM 1.0 humanoid bones and expression presets.

These are the names every motion, clip and character agrees on (DESIGN §3.1).  Loaders map a
file's own joint and morph names onto them (``woz_app.character.humanoid``); custom expression
names a character defines are used as they are.
"""

from __future__ import annotations

__all__ = [
    "EXPRESSION_PRESETS",
    "HUMANOID_BONES",
    "HUMANOID_PARENT",
    "REQUIRED_HUMANOID_BONES",
    "VISEMES",
]

_TORSO_HEAD = (
    "hips",
    "spine",
    "chest",
    "upperChest",
    "neck",
    "head",
    "leftEye",
    "rightEye",
    "jaw",
)
_LEGS = tuple(
    f"{side}{part}"
    for side in ("left", "right")
    for part in ("UpperLeg", "LowerLeg", "Foot", "Toes")
)
_ARMS = tuple(
    f"{side}{part}"
    for side in ("left", "right")
    for part in ("Shoulder", "UpperArm", "LowerArm", "Hand")
)
_FINGER_SEGMENTS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("Thumb", ("Metacarpal", "Proximal", "Distal")),
    ("Index", ("Proximal", "Intermediate", "Distal")),
    ("Middle", ("Proximal", "Intermediate", "Distal")),
    ("Ring", ("Proximal", "Intermediate", "Distal")),
    ("Little", ("Proximal", "Intermediate", "Distal")),
)
_FINGERS = tuple(
    f"{side}{finger}{segment}"
    for side in ("left", "right")
    for finger, segments in _FINGER_SEGMENTS
    for segment in segments
)

HUMANOID_BONES: tuple[str, ...] = _TORSO_HEAD + _LEGS + _ARMS + _FINGERS
"""The 55 VRM 1.0 humanoid bone names, trunk first, then legs, arms and fingers."""

REQUIRED_HUMANOID_BONES: frozenset[str] = frozenset(
    {
        "hips",
        "spine",
        "head",
        "leftUpperLeg",
        "leftLowerLeg",
        "leftFoot",
        "rightUpperLeg",
        "rightLowerLeg",
        "rightFoot",
        "leftUpperArm",
        "leftLowerArm",
        "leftHand",
        "rightUpperArm",
        "rightLowerArm",
        "rightHand",
    }
)
"""The bones VRM 1.0 requires; a humanoid mapping without one of them is rejected."""


def _parents() -> dict[str, str | None]:
    parent: dict[str, str | None] = {
        "hips": None,
        "spine": "hips",
        "chest": "spine",
        "upperChest": "chest",
        "neck": "upperChest",
        "head": "neck",
        "leftEye": "head",
        "rightEye": "head",
        "jaw": "head",
    }
    for side in ("left", "right"):
        parent[f"{side}UpperLeg"] = "hips"
        parent[f"{side}LowerLeg"] = f"{side}UpperLeg"
        parent[f"{side}Foot"] = f"{side}LowerLeg"
        parent[f"{side}Toes"] = f"{side}Foot"
        parent[f"{side}Shoulder"] = "upperChest"
        parent[f"{side}UpperArm"] = f"{side}Shoulder"
        parent[f"{side}LowerArm"] = f"{side}UpperArm"
        parent[f"{side}Hand"] = f"{side}LowerArm"
        for finger, segments in _FINGER_SEGMENTS:
            previous = f"{side}Hand"
            for segment in segments:
                name = f"{side}{finger}{segment}"
                parent[name] = previous
                previous = name
    return parent


HUMANOID_PARENT: dict[str, str | None] = _parents()
"""The VRM 1.0 humanoid parent of each bone (the nearest one when optional bones are absent
is found by walking this table upwards)."""

EXPRESSION_PRESETS: tuple[str, ...] = (
    "happy",
    "angry",
    "sad",
    "relaxed",
    "surprised",
    "aa",
    "ih",
    "ou",
    "ee",
    "oh",
    "blink",
    "blinkLeft",
    "blinkRight",
    "lookUp",
    "lookDown",
    "lookLeft",
    "lookRight",
    "neutral",
)
"""The 18 VRM 1.0 expression presets."""

VISEMES: tuple[str, ...] = (
    "sil",
    "PP",
    "FF",
    "TH",
    "DD",
    "kk",
    "CH",
    "SS",
    "nn",
    "RR",
    "aa",
    "E",
    "ih",
    "oh",
    "ou",
)
"""The 15 Meta/Oculus visemes in their fixed order (index = enum value)."""
