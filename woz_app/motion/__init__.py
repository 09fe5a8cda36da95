"""The functional model of animation.

Every animation is a function of time to a character's :class:`Pose`; transforms and
combinators of motions are motions too.  See ``docs/motion.md`` for a tour and
``docs/behaviour-language.md`` for the XML behaviour language.
"""

from __future__ import annotations

from woz_app.motion.base import Motion
from woz_app.motion.clip import ClipData, Interpolation, Track, load_clip_json, save_clip_json
from woz_app.motion.errors import BehaviourError, ClipError, MotionError
from woz_app.motion.pose import ChannelLayout, Pose

__all__ = [
    "BehaviourError",
    "ChannelLayout",
    "ClipData",
    "ClipError",
    "Interpolation",
    "Motion",
    "MotionError",
    "Pose",
    "Track",
    "load_clip_json",
    "save_clip_json",
]
