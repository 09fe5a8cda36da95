"""Body, clothing, hands and shoes of the bundled character as signed distance fields.

Each part is a :class:`Part`: a field to mesh, a grid to mesh it on, the labelled primitives
(bone name, field) that decide which bone a vertex mainly follows, and a rule assigning a
material to every triangle.  Left-side parts are modelled once and mirrored.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from tools.character_builder import sdf as S
from tools.character_builder.rig import REST
from woz_app.motion.pose import FloatArray

__all__ = ["Part", "hand_part", "shoe_part", "squashed", "sweater_part", "trousers_part"]

IntArray = npt.NDArray[np.int64]


@dataclass
class Part:
    """One meshed part of the character."""

    name: str
    field: S.SDF
    labels: list[tuple[str, S.SDF]]
    grid: tuple[FloatArray, FloatArray, FloatArray]
    material: Callable[[FloatArray], IntArray]
    """Face centroids (m, 3) -> material index per face into ``materials``."""
    materials: tuple[str, ...]


def squashed(shape: S.SDF, centre: FloatArray, scale: tuple[float, float, float]) -> S.SDF:
    """Return ``shape`` scaled by ``scale`` about ``centre`` (approximate distance)."""
    s = np.asarray(scale, dtype=np.float64)
    c = np.asarray(centre, dtype=np.float64)
    k = float(s.min())

    def f(p: FloatArray) -> FloatArray:
        return shape((p - c) / s + c) * k

    return f


def _labelled_union(k: float, items: list[tuple[str, S.SDF]]) -> S.SDF:
    return S.smooth_union(k, *(f for _, f in items))


def _axis(lo: float, hi: float, step: float) -> FloatArray:
    n = int(np.ceil((hi - lo) / step))
    return np.asarray(lo + step * np.arange(n + 1), dtype=np.float64)


def _arm_cone(a: FloatArray, b: FloatArray, ra: float, rb: float, flat: float) -> S.SDF:
    """Return a limb segment along X, flattened vertically by ``flat`` (< 1)."""
    cone = S.round_cone(a, b, ra, rb)
    mid = (a + b) / 2.0
    return squashed(cone, mid, (1.0, flat, 1.0))


def _torso_items() -> list[tuple[str, S.SDF]]:
    items: list[tuple[str, S.SDF]] = [
        ("hips", S.ellipsoid((0.0, 0.955, -0.012), (0.158, 0.105, 0.108))),
        ("spine", S.ellipsoid((0.0, 1.065, -0.008), (0.124, 0.095, 0.088))),
        ("chest", S.ellipsoid((0.0, 1.19, -0.006), (0.138, 0.13, 0.098))),
        ("upperChest", S.ellipsoid((0.0, 1.305, -0.02), (0.150, 0.1, 0.092))),
        ("upperChest", S.round_cone((0.0, 1.37, -0.026), (0.0, 1.4, -0.028), 0.07, 0.066)),
        ("chest", S.ellipsoid((0.052, 1.21, 0.055), (0.062, 0.058, 0.052))),
        ("chest", S.ellipsoid((-0.052, 1.21, 0.055), (0.062, 0.058, 0.052))),
    ]
    for side in (1.0, -1.0):
        nm = "left" if side > 0 else "right"
        items.append(
            (
                f"{nm}Shoulder",
                S.round_cone(
                    (side * 0.05, 1.36, -0.025), (side * 0.155, 1.36, -0.028), 0.058, 0.05
                ),
            )
        )
    return items


def _sleeve_items(side: float, cloth: float) -> list[tuple[str, S.SDF]]:
    nm = "left" if side > 0 else "right"
    sh = np.array([side * 0.15, 1.366, -0.027])
    el = REST[f"{nm}LowerArm"] * np.array([1.0, 1.0, 1.0])
    wr = REST[f"{nm}Hand"] + np.array([-side * 0.01, 0.0, 0.0])
    return [
        (f"{nm}UpperArm", _arm_cone(sh, el, 0.047 + cloth, 0.036 + cloth, 0.92)),
        (f"{nm}LowerArm", _arm_cone(el, wr, 0.036 + cloth, 0.029 + cloth, 0.85)),
    ]


def sweater_part() -> Part:
    """Return the sweater: torso and long sleeves ending at the wrists."""
    items = _torso_items()
    items += _sleeve_items(1.0, 0.004) + _sleeve_items(-1.0, 0.004)
    body = _labelled_union(0.03, items)
    hem = 0.925
    cuff = 0.655

    def f(p: FloatArray) -> FloatArray:
        d = body(p)
        d = S.smax(d, hem - p[:, 1], 0.012)
        # the sleeves end at the wrists
        ax = np.abs(p[:, 0])
        d = S.smax(d, ax - cuff, 0.01)
        return np.asarray(d)

    f.body = body  # type: ignore[attr-defined]
    xs = _axis(-0.70, 0.70, 0.011)
    ys = _axis(0.88, 1.48, 0.011)
    zs = _axis(-0.16, 0.16, 0.011)

    def material(c: FloatArray) -> IntArray:
        return np.zeros(c.shape[0], dtype=np.int64)

    return Part("sweater", f, items, (xs, ys, zs), material, ("sweater",))


def _leg_items(side: float) -> list[tuple[str, S.SDF]]:
    nm = "left" if side > 0 else "right"
    hip = REST[f"{nm}UpperLeg"]
    knee = REST[f"{nm}LowerLeg"]
    ank = REST[f"{nm}Foot"]
    return [
        (
            f"{nm}UpperLeg",
            S.round_cone(hip + np.array([-side * 0.006, -0.025, -0.01]), knee, 0.077, 0.054),
        ),
        (
            f"{nm}UpperLeg",
            S.ellipsoid(hip + np.array([side * 0.01, -0.16, 0.005]), (0.07, 0.16, 0.07)),
        ),
        (f"{nm}LowerLeg", S.round_cone(knee, ank + np.array([0.0, 0.02, 0.0]), 0.054, 0.047)),
    ]


def trousers_part() -> Part:
    """Return the trousers: pelvis and straight legs down to the shoes."""
    items: list[tuple[str, S.SDF]] = [
        ("hips", S.ellipsoid((0.0, 0.955, -0.012), (0.150, 0.10, 0.102))),
        ("spine", S.ellipsoid((0.0, 1.0, -0.008), (0.112, 0.06, 0.079))),
    ]
    items += _leg_items(1.0) + _leg_items(-1.0)
    body = _labelled_union(0.035, items)
    top = 0.985
    hem = 0.085

    def f(p: FloatArray) -> FloatArray:
        d = body(p)
        d = S.smax(d, p[:, 1] - top, 0.012)
        d = S.smax(d, hem - p[:, 1], 0.012)
        return np.asarray(d)

    xs = _axis(-0.22, 0.22, 0.012)
    ys = _axis(0.06, 1.02, 0.012)
    zs = _axis(-0.15, 0.15, 0.012)

    def material(c: FloatArray) -> IntArray:
        return np.zeros(c.shape[0], dtype=np.int64)

    return Part("trousers", f, items, (xs, ys, zs), material, ("trousers",))


def shoe_part() -> Part:
    """Return the left shoe (mirror it for the right), with a flat sole at Y = 0."""
    ank = REST["leftFoot"]
    x = float(ank[0])
    items: list[tuple[str, S.SDF]] = [
        ("leftFoot", S.ellipsoid((x, 0.045, -0.045), (0.041, 0.05, 0.052))),
        ("leftFoot", S.ellipsoid((x + 0.004, 0.04, 0.035), (0.046, 0.042, 0.085))),
        ("leftFoot", S.round_cone((x, 0.06, -0.03), (x, 0.105, -0.028), 0.045, 0.043)),
        ("leftToes", S.ellipsoid((x + 0.008, 0.03, 0.125), (0.043, 0.03, 0.06))),
    ]
    body = _labelled_union(0.03, items)
    opening = S.round_cone((x, 0.09, -0.028), (x, 0.2, -0.028), 0.04, 0.04)

    def f(p: FloatArray) -> FloatArray:
        d = body(p)
        d = np.maximum(d, -p[:, 1])
        d = np.maximum(d, p[:, 1] - 0.105)
        d = np.maximum(d, -opening(p))
        return np.asarray(d)

    xs = _axis(x - 0.07, x + 0.07, 0.006)
    ys = _axis(-0.01, 0.13, 0.006)
    zs = _axis(-0.12, 0.21, 0.006)

    def material(c: FloatArray) -> IntArray:
        return np.asarray((c[:, 1] < 0.011).astype(np.int64))

    return Part("shoe", f, items, (xs, ys, zs), material, ("shoes", "soles"))


def _finger(name: str, radii: tuple[float, float, float, float]) -> list[tuple[str, S.SDF]]:
    from tools.character_builder.rig import END

    segs = (
        ("Metacarpal", "Proximal", "Distal")
        if name == "Thumb"
        else ("Proximal", "Intermediate", "Distal")
    )
    pts = [REST[f"left{name}{s}"] for s in segs] + [END[f"left{name}Distal"]]
    out: list[tuple[str, S.SDF]] = []
    for i, s in enumerate(segs):
        out.append((f"left{name}{s}", S.round_cone(pts[i], pts[i + 1], radii[i], radii[i + 1])))
    return out


def hand_part() -> Part:
    """Return the left hand and wrist (mirror it for the right): palm down, five fingers."""
    wr = REST["leftHand"]
    palm_c = wr + np.array([0.05, -0.001, 0.0])
    palm = S.box(palm_c, (0.045, 0.0125, 0.038), 0.012)
    thenar = S.ellipsoid(wr + np.array([0.035, -0.008, 0.02]), (0.03, 0.014, 0.02))
    wrist = _arm_cone(
        wr + np.array([-0.05, 0.0, 0.0]), wr + np.array([0.015, 0.0, 0.0]), 0.028, 0.027, 0.72
    )
    fingers: list[tuple[str, S.SDF]] = []
    fingers += _finger("Thumb", (0.0125, 0.0098, 0.0088, 0.0078))
    fingers += _finger("Index", (0.0082, 0.0075, 0.0068, 0.0062))
    fingers += _finger("Middle", (0.0084, 0.0077, 0.007, 0.0064))
    fingers += _finger("Ring", (0.008, 0.0073, 0.0066, 0.0061))
    fingers += _finger("Little", (0.0069, 0.0063, 0.0058, 0.0054))
    finger_groups: dict[str, list[S.SDF]] = {}
    for bone, fn in fingers:
        key = bone[len("left") :].rstrip("abcdefghijklmnopqrstuvwxyz")
        finger_groups.setdefault(key[:5], []).append(fn)
    each = [S.smooth_union(0.004, *fs) for fs in finger_groups.values()]
    all_fingers = S.union(*each)
    hand_body = S.smooth_union(0.01, palm, thenar)
    items: list[tuple[str, S.SDF]] = [
        ("leftHand", palm),
        ("leftHand", thenar),
        ("leftLowerArm", wrist),
        *fingers,
    ]
    field = S.smooth_union(0.012, S.smooth_union(0.02, wrist, hand_body), all_fingers)
    start = float(wr[0]) - 0.045

    def f(p: FloatArray) -> FloatArray:
        return np.asarray(np.maximum(field(p), start - p[:, 0]))

    xs = _axis(start - 0.01, float(wr[0]) + 0.21, 0.0032)
    ys = _axis(float(wr[1]) - 0.045, float(wr[1]) + 0.035, 0.0032)
    zs = _axis(float(wr[2]) - 0.06, float(wr[2]) + 0.12, 0.0032)

    def material(c: FloatArray) -> IntArray:
        return np.zeros(c.shape[0], dtype=np.int64)

    return Part("hand", f, items, (xs, ys, zs), material, ("skin",))
