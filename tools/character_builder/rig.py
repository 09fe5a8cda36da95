"""The bundled character's skeleton: VRM humanoid bones at their rest (T-pose) positions.

Metres, +Y up, facing +Z, the character's left on +X, feet on Y = 0.  Every joint's rest
rotation is the identity, so each joint's local frame is world-aligned (the VRM normalised
humanoid) and a Pose rotation applies to it directly.  ``END`` gives, for leaf bones, the point
their segment runs to (used for skin weights).
"""

from __future__ import annotations

from typing import Final

import numpy as np

from woz_app.motion.names import HUMANOID_BONES, HUMANOID_PARENT
from woz_app.motion.pose import FloatArray

__all__ = ["BONES", "END", "HEIGHT", "PARENT", "REST", "children", "mirror", "segment"]

HEIGHT: Final = 1.70
"""Standing height (top of the hair) in metres."""

_LEFT: dict[str, tuple[float, float, float]] = {
    "Shoulder": (0.025, 1.385, -0.02),
    "UpperArm": (0.165, 1.375, -0.025),
    "LowerArm": (0.425, 1.375, -0.035),
    "Hand": (0.665, 1.375, -0.025),
    "UpperLeg": (0.085, 0.905, -0.005),
    "LowerLeg": (0.092, 0.485, 0.0),
    "Foot": (0.097, 0.078, -0.025),
    "Toes": (0.103, 0.016, 0.112),
    # fingers: palm down (-Y), thumb forward (+Z)
    "ThumbMetacarpal": (0.685, 1.362, 0.005),
    "ThumbProximal": (0.718, 1.352, 0.034),
    "ThumbDistal": (0.746, 1.349, 0.052),
}
_LEFT_END: dict[str, tuple[float, float, float]] = {
    "Hand": (0.75, 1.375, -0.005),
    "Toes": (0.106, 0.014, 0.175),
    "ThumbDistal": (0.768, 1.347, 0.066),
}
_TRUNK: dict[str, tuple[float, float, float]] = {
    "hips": (0.0, 0.935, 0.0),
    "spine": (0.0, 1.02, -0.005),
    "chest": (0.0, 1.13, -0.01),
    "upperChest": (0.0, 1.26, -0.015),
    "neck": (0.0, 1.415, -0.025),
    "head": (0.0, 1.505, -0.01),
    "leftEye": (0.0315, 1.578, 0.0555),
    "rightEye": (-0.0315, 1.578, 0.0555),
    "jaw": (0.0, 1.548, 0.0),
}
_TRUNK_END: dict[str, tuple[float, float, float]] = {
    "head": (0.0, 1.66, 0.0),
    "leftEye": (0.0315, 1.578, 0.075),
    "rightEye": (-0.0315, 1.578, 0.075),
    "jaw": (0.0, 1.475, 0.07),
}


# fingers fan out from the knuckles: knuckle, fan angle (deg, + towards the thumb), lengths
_FINGERS: dict[str, tuple[tuple[float, float, float], float, tuple[float, float, float]]] = {
    "Index": ((0.762, 1.373, 0.022), 7.0, (0.043, 0.026, 0.022)),
    "Middle": ((0.765, 1.375, 0.003), 1.0, (0.048, 0.030, 0.023)),
    "Ring": ((0.760, 1.373, -0.015), -6.0, (0.045, 0.028, 0.022)),
    "Little": ((0.752, 1.370, -0.031), -13.0, (0.035, 0.021, 0.019)),
}


def _finger_points() -> tuple[dict[str, tuple[float, float, float]], dict[str, tuple[float, ...]]]:
    """Return the left fingers' joint positions and tip points."""
    joints: dict[str, tuple[float, float, float]] = {}
    tips: dict[str, tuple[float, ...]] = {}
    for name, (knuckle, fan, lengths) in _FINGERS.items():
        d = np.array([np.cos(np.radians(fan)), -0.05, np.sin(np.radians(fan))])
        d /= np.linalg.norm(d)
        pts = [np.array(knuckle)]
        for length in lengths:
            pts.append(pts[-1] + d * length)
        for seg, pt in zip(("Proximal", "Intermediate", "Distal"), pts[:3], strict=True):
            joints[f"{name}{seg}"] = (float(pt[0]), float(pt[1]), float(pt[2]))
        tips[f"{name}Distal"] = tuple(float(v) for v in pts[3])
    return joints, tips


def mirror(p: tuple[float, float, float]) -> tuple[float, float, float]:
    """Mirror a point from the character's left (+X) to the right (-X)."""
    return (-p[0], p[1], p[2])


def _build() -> tuple[dict[str, FloatArray], dict[str, FloatArray]]:
    rest: dict[str, FloatArray] = {k: np.array(v) for k, v in _TRUNK.items()}
    end: dict[str, FloatArray] = {k: np.array(v) for k, v in _TRUNK_END.items()}
    fingers, tips = _finger_points()
    for part, pos in (_LEFT | fingers).items():
        rest["left" + part] = np.array(pos)
        rest["right" + part] = np.array(mirror(pos))
    for part, tip in (_LEFT_END | tips).items():
        end["left" + part] = np.array(tip)
        end["right" + part] = np.array(mirror((tip[0], tip[1], tip[2])))
    return rest, end


REST, END = _build()
"""Joint rest positions (world, metres) and segment end points for leaf bones."""

BONES: Final[tuple[str, ...]] = tuple(b for b in HUMANOID_BONES if b in REST)
"""All bones of the character, in VRM humanoid order (parents before children)."""

PARENT: Final[dict[str, str | None]] = {b: HUMANOID_PARENT[b] for b in BONES}


def children(bone: str) -> list[str]:
    """Return the child bones of ``bone``."""
    return [b for b in BONES if PARENT[b] == bone]


def segment(bone: str) -> tuple[FloatArray, FloatArray]:
    """Return the bone's segment ``(start, end)``: its joint to its main child (or end point)."""
    start = REST[bone]
    if bone in END:
        return start, END[bone]
    main = {
        "hips": "spine",
        "upperChest": "neck",
        "leftHand": "leftMiddleProximal",
        "rightHand": "rightMiddleProximal",
    }.get(bone)
    kids = children(bone)
    if main is None:
        kids = [k for k in kids if not k.endswith(("Eye", "jaw"))] or kids
        main = kids[0]
    if bone == "hips":
        return np.array([0.0, 0.86, 0.0]), REST["spine"]
    return start, REST[main]
