"""The default idle motion: breathing and a slow, small sway, until a behaviour file is loaded.

It is a :class:`~woz_app.motion.primitives.Procedural` motion, pure and random-access: the
pose at ``t`` depends on ``t`` only.  Amplitudes are small (a few degrees) so that the character
looks alive without drawing attention.  The arms are left to the character's relaxed stance
(:mod:`woz_app.character.relaxed_stance`, a base stage), which knows the skeleton's rest.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from woz_app.motion import Pose
from woz_app.motion.primitives import Procedural
from woz_app.motion.signals import SignalValue

__all__ = ["idle_motion"]

BREATH_PERIOD_S = 4.2
SWAY_PERIOD_S = 9.7
HEAD_PERIOD_S = 6.3


def _about(axis: tuple[float, float, float], angle_deg: float) -> tuple[float, ...]:
    half = math.radians(angle_deg) / 2
    s = math.sin(half)
    return (axis[0] * s, axis[1] * s, axis[2] * s, math.cos(half))


def _idle_pose(t: float, inputs: Mapping[str, SignalValue]) -> Pose:
    del inputs
    breath = math.sin(2 * math.pi * t / BREATH_PERIOD_S)
    sway = math.sin(2 * math.pi * t / SWAY_PERIOD_S)
    look = math.sin(2 * math.pi * t / HEAD_PERIOD_S + 1.1)
    return Pose.from_channels(
        rotations={
            "spine": _about((1.0, 0.0, 0.0), 1.2 * breath),
            "chest": _about((0.0, 0.0, 1.0), 1.5 * sway),
            "neck": _about((1.0, 0.0, 0.0), 2.0 + 1.0 * breath),
            "head": _about((0.0, 1.0, 0.0), 6.0 * look),
        },
        root_position=(0.0, 0.0, 0.0),
        root_rotation=(0.0, 0.0, 0.0, 1.0),
    )


def idle_motion() -> Procedural:
    """Return the default idle motion (unbounded, random-access).

    >>> pose = idle_motion().sample(1.0)
    >>> sorted(pose.joints)[:2]
    ['chest', 'head']
    """
    return Procedural(_idle_pose, name="idle")
