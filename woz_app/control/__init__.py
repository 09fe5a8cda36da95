"""The desk's logic without Qt: operator commands, their rules and their log entries.

>>> from datetime import datetime
>>> from pathlib import Path
>>> import tempfile
>>> from woz_app.session import ManualClock
>>> with tempfile.TemporaryDirectory() as root:
...     desk = DeskController(DeskConfig(Path(root)), ManualClock(), lambda: datetime(2026, 1, 1))
...     _ = desk.start_session(SessionForm(participant="P01"))
...     desk.add_marker("hello").fields["text"]
...     _ = desk.stop_session()
'hello'
"""

from __future__ import annotations

from woz_app.control.character_motion import (
    behaviour_loaders,
    behaviour_path,
    load_character_motion,
)
from woz_app.control.character_state import (
    CharacterStateSampler,
    character_state,
    gaze_direction,
    heading_deg,
)
from woz_app.control.clip_layer import ClipLayer
from woz_app.control.clip_player import ClipInfo, ClipPlayer
from woz_app.control.desk_controller import (
    DeskConfig,
    DeskController,
    DeskMessage,
    DeskState,
    Level,
    SessionForm,
)
from woz_app.control.errors import DeskError, DeskInputError, DeskStateError
from woz_app.control.frame_stats import FrameStats, FrameSummary
from woz_app.control.idle import idle_motion

__all__ = [
    "CharacterStateSampler",
    "ClipInfo",
    "ClipLayer",
    "ClipPlayer",
    "DeskConfig",
    "DeskController",
    "DeskError",
    "DeskInputError",
    "DeskMessage",
    "DeskState",
    "DeskStateError",
    "FrameStats",
    "FrameSummary",
    "Level",
    "SessionForm",
    "behaviour_loaders",
    "behaviour_path",
    "character_state",
    "gaze_direction",
    "heading_deg",
    "idle_motion",
    "load_character_motion",
]
