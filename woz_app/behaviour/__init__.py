"""Character behaviours as motions, and the utterances the desk triggers (DESIGN §2, §5).

* :mod:`~woz_app.behaviour.utterance_library`: utterance libraries (``utterances.toml``).
* :mod:`~woz_app.behaviour.viseme_map`: a character's viseme → mouth-morph table.
* :mod:`~woz_app.behaviour.utterance_motion`: one utterance (lips, gestures, expression) as a
  motion of its audio time.
* :mod:`~woz_app.behaviour.utterance_layer`: utterances layered over the behaviour, sampled at
  the audio clock, with smooth interrupts.

Pure: no Qt, GL or audio; nothing here reads a clock.
"""

from __future__ import annotations

from woz_app.behaviour.utterance_layer import (
    DEFAULT_FADE_S,
    PANIC_FADE_S,
    UtteranceClock,
    UtteranceLayer,
)
from woz_app.behaviour.utterance_library import (
    LIBRARY_FILE,
    Expression,
    Gesture,
    Hotkey,
    Library,
    LibraryError,
    Problem,
    Utterance,
    WordMark,
    gesture_time,
    load_library,
    parse_gesture_time,
    parse_hotkey,
    text_words,
)
from woz_app.behaviour.utterance_motion import (
    MouthCue,
    TimedGesture,
    UtteranceError,
    UtteranceMotion,
)
from woz_app.behaviour.viseme_map import VRM_VOWEL_TABLE, VisemeMap, viseme_index

__all__ = [
    "DEFAULT_FADE_S",
    "LIBRARY_FILE",
    "PANIC_FADE_S",
    "VRM_VOWEL_TABLE",
    "Expression",
    "Gesture",
    "Hotkey",
    "Library",
    "LibraryError",
    "MouthCue",
    "Problem",
    "TimedGesture",
    "Utterance",
    "UtteranceClock",
    "UtteranceError",
    "UtteranceLayer",
    "UtteranceMotion",
    "VisemeMap",
    "WordMark",
    "gesture_time",
    "load_library",
    "parse_gesture_time",
    "parse_hotkey",
    "text_words",
    "viseme_index",
]
