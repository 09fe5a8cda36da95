"""``character_state`` events: where the character stands, faces and looks (DESIGN §7).

Computed from a :class:`~woz_app.motion.Pose` alone (no skeleton needed) through the
world-aligned rest-frame convention of ``docs/conventions.md``: a joint's world rotation is the
product of the rest-relative rotations down its chain, so the eyes' look direction is

    gaze = R(root) · q_hips · q_spine · q_chest · q_upperChest · q_neck · q_head · q_eye · +Z

(the character, its head and its eyes face +Z at rest).  The heading is the rotation about +Y
of the root's forward vector, ``atan2(f_x, f_z)`` in degrees, and ``facing`` is ``(sin h, 0,
cos h)``.  :class:`CharacterStateSampler` emits one event per period (default 0.1 s, i.e.
10 Hz) of session time, however fast the frame loop runs.
"""

from __future__ import annotations

import math
from typing import Final

import numpy as np

from woz_app.motion import Pose, quat
from woz_app.motion.pose import FloatArray
from woz_app.session import Event, Source

__all__ = [
    "GAZE_CHAIN",
    "CharacterStateSampler",
    "character_state",
    "gaze_direction",
    "heading_deg",
]

GAZE_CHAIN: Final = ("hips", "spine", "chest", "upperChest", "neck", "head")
"""Joints from the hips to the head, parent first."""


def heading_deg(pose: Pose) -> float:
    """Return the heading about +Y in degrees, in ``(-180, 180]``; 0 = facing +Z."""
    forward = quat.rotate(pose.root_rotation, np.array([0.0, 0.0, 1.0]))
    if abs(forward[0]) < 1e-12 and abs(forward[2]) < 1e-12:
        return 0.0  # facing straight up or down: heading undefined
    return math.degrees(math.atan2(float(forward[0]), float(forward[2])))


def gaze_direction(pose: Pose) -> FloatArray:
    """Return the unit look direction ``(3,)`` of the eyes in scene space.

    The two eyes' rotations are averaged (normalised sum, hemisphere-aligned); a pose without
    eye channels looks where the head points.
    """
    q = pose.root_rotation
    for joint in GAZE_CHAIN:
        q = quat.mul(q, pose.rotation(joint))
    left, right = pose.rotation("leftEye"), pose.rotation("rightEye")
    if float(np.dot(left, right)) < 0:
        right = -right
    eye = left + right
    eye = eye / float(np.linalg.norm(eye))
    direction = quat.rotate(quat.mul(q, eye), np.array([0.0, 0.0, 1.0]))
    unit: FloatArray = direction / float(np.linalg.norm(direction))
    return unit


def character_state(t: float, pose: Pose) -> Event:
    """Return the ``character_state`` event for ``pose`` at session time ``t``.

    Fields: ``root`` [x, y, z] m, ``heading_deg``, ``facing`` [sin h, 0, cos h], ``gaze`` [x, y,
    z] unit vector (rounded to 1e-4 to keep the log compact).
    """
    h = heading_deg(pose)
    rad = math.radians(h)
    return Event(
        t,
        "character_state",
        Source.AUTO,
        {
            "root": [round(float(c), 4) for c in pose.root_position],
            "heading_deg": round(h, 3),
            "facing": [round(math.sin(rad), 4), 0.0, round(math.cos(rad), 4)],
            "gaze": [round(float(c), 4) for c in gaze_direction(pose)],
        },
    )


class CharacterStateSampler:
    """Decide when to log the character's state: once per ``period_s`` of session time.

    Parameters
    ----------
    period_s
        Seconds between events (default 0.1 → 10 Hz); the first call always emits.
    """

    def __init__(self, period_s: float = 0.1) -> None:
        if not period_s > 0:
            raise ValueError("period_s must be > 0")
        self.period_s = period_s
        self._next_t: float | None = None

    def reset(self) -> None:
        """Start over (the next call emits)."""
        self._next_t = None

    def sample(self, t: float, pose: Pose) -> Event | None:
        """Return an event when one is due at session time ``t``, else ``None``.

        Due times are on the grid ``t0 + k · period``; after a stall the next frame emits once
        and the grid moves on (no burst of catch-up events).
        """
        if self._next_t is not None and t < self._next_t:
            return None
        if self._next_t is None:
            self._next_t = t + self.period_s
        else:
            steps = math.floor((t - self._next_t) / self.period_s) + 1
            self._next_t += steps * self.period_s
            if self._next_t <= t:  # rounding put t on the far side of the grid point
                self._next_t += self.period_s
        return character_state(t, pose)
