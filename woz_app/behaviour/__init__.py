"""Character behaviours as motions, and the utterances the desk triggers (DESIGN §2, §5).

* :mod:`~woz_app.behaviour.automatic`: what the automatic behaviours share (live parameters,
  ``enabled``, decisions, the input names).
* :mod:`~woz_app.behaviour.blink`, :mod:`~woz_app.behaviour.smile`,
  :mod:`~woz_app.behaviour.gaze` (with :mod:`~woz_app.behaviour.saccades`),
  :mod:`~woz_app.behaviour.proxemics`, :mod:`~woz_app.behaviour.posture`,
  :mod:`~woz_app.behaviour.nod`: the automatic behaviours.
* :mod:`~woz_app.behaviour.tags`: their XML elements, and :func:`load_behaviour` /
  :func:`parse_behaviour` with them in the language.
* :mod:`~woz_app.behaviour.utterance_library`: utterance libraries (``utterances.toml``).
* :mod:`~woz_app.behaviour.viseme_map`: a character's viseme → mouth-morph table.
* :mod:`~woz_app.behaviour.utterance_motion`: one utterance (lips, gestures, expression) as a
  motion of its audio time.
* :mod:`~woz_app.behaviour.utterance_layer`: utterances layered over the behaviour, sampled at
  the audio clock, with smooth interrupts.

Pure: no Qt, GL or audio; nothing here reads a clock.
"""

from __future__ import annotations

from woz_app.behaviour.automatic import (
    AutomaticBehaviour,
    Decision,
    DecisionLog,
    ParameterError,
    ParameterSpec,
)
from woz_app.behaviour.blink import Blink
from woz_app.behaviour.gaze import Gaze
from woz_app.behaviour.nod import Nod
from woz_app.behaviour.posture import Posture
from woz_app.behaviour.proxemics import Proxemics
from woz_app.behaviour.smile import Smile
from woz_app.behaviour.tags import behaviour_tags, load_behaviour, parse_behaviour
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
    "AutomaticBehaviour",
    "Blink",
    "Decision",
    "DecisionLog",
    "Expression",
    "Gaze",
    "Gesture",
    "Hotkey",
    "Library",
    "LibraryError",
    "MouthCue",
    "Nod",
    "ParameterError",
    "ParameterSpec",
    "Posture",
    "Problem",
    "Proxemics",
    "Smile",
    "TimedGesture",
    "Utterance",
    "UtteranceClock",
    "UtteranceError",
    "UtteranceLayer",
    "UtteranceMotion",
    "VisemeMap",
    "WordMark",
    "behaviour_tags",
    "gesture_time",
    "load_behaviour",
    "load_library",
    "parse_behaviour",
    "parse_gesture_time",
    "parse_hotkey",
    "text_words",
    "viseme_index",
]
