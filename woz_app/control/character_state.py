"""``character_state`` events: where the character stands, faces and looks (DESIGN §7).

Computed from a :class:`~woz_app.motion.Pose` alone (no skeleton needed) through the
world-aligned rest-frame convention of ``docs/conventions.md``: a joint's world rotation is the
product of the rest-relative rotations down its chain, so the eyes' look direction is

    gaze = R(root) · q_hips · q_spine · q_chest · q_upperChest · q_neck · q_head · q_eye · +Z

(the character, its head and its eyes face +Z at rest).  The heading is the rotation about +Y
of the root's forward vector, ``atan2(f_x, f_z)`` in degrees, and ``facing`` is ``(sin h, 0,
cos h)``.  :class:`StateTicks` says which exact ticks of the session clock (``t = k / 10`` s)
fall due by a frame, so the owner samples the motion tree at each tick's own time (the desk's
frame loop and ``woz-app simulate`` do); :class:`CharacterStateSampler` is the older rule, one
event per period at whatever time a frame was drawn.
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
    "STATE_HZ",
    "CharacterStateSampler",
    "StateTicks",
    "character_state",
    "gaze_direction",
    "heading_deg",
]

STATE_HZ: Final = 10.0
"""``character_state`` ticks per second of session time (DESIGN §7: at least 10 Hz)."""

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


class StateTicks:
    """The exact ``character_state`` ticks ``t = k / hz`` of a session clock that fall due.

    The session clock's time is the owner's clock (the frame loop's) minus ``origin``, the
    owner's time at session time 0.  :meth:`due` returns every tick in ``(last tick returned,
    s]`` for the frame at owner time ``t`` (``s = t - origin``), each with the owner time to
    sample the motion tree at, so the logged state is the tree's at the tick itself, not at
    whatever time a frame happened to be drawn.  After a stall every tick missed is returned
    (sampled in order, each at its own time).

    Parameters
    ----------
    hz
        Ticks per second (default :data:`STATE_HZ`); session times are ``k / hz`` exactly.

    Raises
    ------
    ValueError
        ``hz`` not a positive finite number.
    """

    def __init__(self, hz: float = STATE_HZ) -> None:
        if not (math.isfinite(hz) and hz > 0):
            raise ValueError(f"hz must be a positive number, got {hz}")
        self.hz = float(hz)
        self.origin: float | None = None
        """The owner's time at session time 0; ``None``: no session (nothing is due)."""
        self._next = 0

    def start(self, origin: float) -> None:
        """Start a session at owner time ``origin``; tick 0 (session time 0) comes first."""
        if not math.isfinite(origin):
            raise ValueError(f"origin must be finite, got {origin}")
        self.origin = float(origin)
        self._next = 0

    def stop(self) -> None:
        """End the session: nothing is due until the next :meth:`start`."""
        self.origin = None

    @property
    def running(self) -> bool:
        """Whether a session runs (between :meth:`start` and :meth:`stop`)."""
        return self.origin is not None

    def due(self, t: float) -> list[tuple[float, float]]:
        """Return ``[(session time k / hz, owner time to sample at), …]`` due by owner time ``t``.

        Ticks come in order, each once; the owner time is ``origin + k / hz``, never later
        than ``t`` (rounding cannot put a tick after its frame).  Empty without a session, or
        for a ``t`` before the next tick (a clock that went back returns nothing).
        """
        origin = self.origin
        if origin is None or not math.isfinite(t):
            return []
        out: list[tuple[float, float]] = []
        session_t = t - origin
        while (tick := self._next / self.hz) <= session_t + 1e-12:
            out.append((tick, min(origin + tick, t)))
            self._next += 1
        return out
