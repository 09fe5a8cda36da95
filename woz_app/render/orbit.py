"""Orbit camera maths: yaw/pitch/distance about a target, to a 4×4 camera pose (no GL).

Angles in degrees; yaw 0 puts the camera on the +Z side of the target looking towards −Z,
i.e. facing a character at identity rotation (which faces +Z).  Positive yaw moves the camera
counter-clockwise seen from above (towards +X); positive pitch raises it.  The pose follows
the OpenGL/pyrender camera convention: the camera looks down its local −Z with +Y up.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Final

import numpy as np
import numpy.typing as npt

from woz_app.motion.arrays import FloatArray

__all__ = ["DISTANCE_RANGE_M", "OrbitCamera", "distance_range", "look_at"]


PITCH_LIMIT_DEG: Final = 85.0
DISTANCE_RANGE_M: Final = (0.3, 30.0)
"""Distance clamp (metres) for an adult of :data:`REFERENCE_HEIGHT_M`; others scale it."""
REFERENCE_HEIGHT_M: Final = 1.7


def distance_range(size_m: float) -> tuple[float, float]:
    """Return the ``(closest, furthest)`` camera distance in metres for a character ``size_m`` tall.

    :data:`DISTANCE_RANGE_M` scaled by ``size_m / 1.7``, so a 0.5 m and a 4 m character can be
    zoomed as close and as far, relative to their size, as an adult.  A non-finite or
    non-positive size gives :data:`DISTANCE_RANGE_M`; sizes are kept within 1 mm .. 10 km.
    """
    if not math.isfinite(size_m) or size_m <= 0.0:
        return DISTANCE_RANGE_M
    factor = min(max(size_m, 1e-3), 1e4) / REFERENCE_HEIGHT_M
    return DISTANCE_RANGE_M[0] * factor, DISTANCE_RANGE_M[1] * factor


def look_at(eye: npt.ArrayLike, target: npt.ArrayLike, up: npt.ArrayLike = (0, 1, 0)) -> FloatArray:
    """Return the 4×4 pose of a camera at ``eye`` looking at ``target`` (−Z forward, +Y up).

    Raises
    ------
    ValueError
        If ``eye`` equals ``target`` or the view direction is parallel to ``up``.
    """
    e = np.asarray(eye, dtype=np.float64)
    forward = np.asarray(target, dtype=np.float64) - e
    norm = float(np.linalg.norm(forward))
    if norm < 1e-9:
        raise ValueError("look_at: eye and target coincide")
    back = -forward / norm
    right = _cross(np.asarray(up, dtype=np.float64), back)
    rnorm = float(np.linalg.norm(right))
    if rnorm < 1e-9:
        raise ValueError("look_at: view direction is parallel to up")
    right /= rnorm
    true_up = _cross(back, right)
    pose = np.eye(4)
    pose[:3, 0], pose[:3, 1], pose[:3, 2], pose[:3, 3] = right, true_up, back, e
    return pose


@dataclass(frozen=True, slots=True)
class OrbitCamera:
    """A camera orbiting a target point.

    Attributes
    ----------
    target
        The point looked at, metres, scene space.
    yaw_deg
        Azimuth about +Y; 0 = on the +Z side of the target.
    pitch_deg
        Elevation, clamped to ±85°.
    distance_m
        Distance from the target, clamped to ``distance_range_m``.
    yfov_deg
        Vertical field of view.
    distance_range_m
        ``(closest, furthest)`` distance in metres (default ``[0.3, 30]``, for an adult; the
        framings pass :func:`distance_range` of the character's height).
    """

    target: tuple[float, float, float] = (0.0, 0.86, 0.0)
    yaw_deg: float = 20.0
    pitch_deg: float = 6.0
    distance_m: float = 3.2
    yfov_deg: float = 35.0
    distance_range_m: tuple[float, float] = DISTANCE_RANGE_M

    def __post_init__(self) -> None:
        object.__setattr__(self, "pitch_deg", _clamp(self.pitch_deg, PITCH_LIMIT_DEG))
        lo, hi = self.distance_range_m
        object.__setattr__(self, "distance_m", min(max(self.distance_m, lo), hi))

    @property
    def eye(self) -> FloatArray:
        """Camera position ``(3,)`` in metres."""
        yaw, pitch = math.radians(self.yaw_deg), math.radians(self.pitch_deg)
        offset = np.array(
            [math.sin(yaw) * math.cos(pitch), math.sin(pitch), math.cos(yaw) * math.cos(pitch)]
        )
        return np.asarray(self.target, dtype=np.float64) + self.distance_m * offset

    def pose(self) -> FloatArray:
        """Return the 4×4 camera pose (camera to scene)."""
        return look_at(self.eye, self.target)

    def orbited(self, dx_px: float, dy_px: float, deg_per_px: float = 0.4) -> OrbitCamera:
        """Return the camera after a mouse drag of ``(dx_px, dy_px)`` pixels.

        Dragging right turns the view to the right around the target (yaw decreases); dragging
        down raises the camera (pitch increases), as in common 3-D viewers.
        """
        return replace(
            self,
            yaw_deg=(self.yaw_deg - dx_px * deg_per_px + 180.0) % 360.0 - 180.0,
            pitch_deg=self.pitch_deg + dy_px * deg_per_px,
        )

    def zoomed(self, steps: float, factor: float = 0.9) -> OrbitCamera:
        """Return the camera after ``steps`` wheel notches (positive = closer)."""
        return replace(self, distance_m=self.distance_m * factor**steps)

    def panned(self, dx_m: float, dy_m: float) -> OrbitCamera:
        """Return the camera with its target moved ``dx_m`` right and ``dy_m`` up in view."""
        pose = self.pose()
        shift = pose[:3, 0] * dx_m + pose[:3, 1] * dy_m
        target = np.asarray(self.target) + shift
        return replace(self, target=(float(target[0]), float(target[1]), float(target[2])))


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """Return the cross product of two 3-vectors (``np.cross`` is ten times slower here)."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def _clamp(value: float, limit: float) -> float:
    return min(max(value, -limit), limit)
