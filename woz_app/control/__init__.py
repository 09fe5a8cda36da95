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

from woz_app.control.audio_port import (
    AudioEnded,
    AudioEvent,
    AudioPort,
    AudioProblem,
    AudioStarted,
    EndKind,
    SoundLike,
)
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
from woz_app.control.speech_port import SpeechPort, SpeechReply
from woz_app.control.utterance_controller import (
    PROBLEM_REPEAT_S,
    HeardClock,
    NowPlaying,
    PlayMode,
    QueuedItem,
    UtteranceController,
)
from woz_app.control.utterance_cue import UtteranceCue, cue_motion, library_cue, speech_cue

__all__ = [
    "PROBLEM_REPEAT_S",
    "AudioEnded",
    "AudioEvent",
    "AudioPort",
    "AudioProblem",
    "AudioStarted",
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
    "EndKind",
    "FrameStats",
    "FrameSummary",
    "HeardClock",
    "Level",
    "NowPlaying",
    "PlayMode",
    "QueuedItem",
    "SessionForm",
    "SoundLike",
    "SpeechPort",
    "SpeechReply",
    "UtteranceController",
    "UtteranceCue",
    "behaviour_loaders",
    "behaviour_path",
    "character_state",
    "cue_motion",
    "gaze_direction",
    "heading_deg",
    "idle_motion",
    "library_cue",
    "load_character_motion",
    "speech_cue",
]
