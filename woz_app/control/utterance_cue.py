"""What an utterance button plays: an :class:`UtteranceCue`, and its motion.

A cue joins what the library says (:class:`~woz_app.behaviour.Utterance`: text, category,
hotkey, gestures, expression) with what was loaded for it — the sound, prepared at the engine's
rate, and the lip-sync track — and every reason it cannot play.  Loading reads files and decodes
audio, so the desk does it (:mod:`woz_app.gui.utterance_media`) and hands the results to
:func:`library_cue`; :func:`cue_motion` then turns a cue into the
:class:`~woz_app.behaviour.UtteranceMotion` the utterance layer shows: the track's viseme cues,
the gestures at their times (word marks resolved with the track's word times) and the
expression.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from woz_app.behaviour import (
    Expression,
    Gesture,
    MouthCue,
    TimedGesture,
    Utterance,
    UtteranceLayer,
    UtteranceMotion,
    gesture_time,
)
from woz_app.control.audio_port import SoundLike
from woz_app.lipsync import LipsyncTrack
from woz_app.motion import ClipData

__all__ = ["UtteranceCue", "cue_motion", "library_cue", "speech_cue"]


@dataclass(frozen=True, slots=True)
class UtteranceCue:
    """One playable utterance (a library button, or a sentence typed in the Say field).

    Attributes
    ----------
    id, text, category
        As in the library (free text: ``say-N``, the text, ``"Say"``).
    hotkey
        The hotkey as the library spells it canonically (``"Ctrl+1"``), or ``None``.
    sound, track
        The prepared sound and its viseme track (``None`` when they could not be loaded).
    gestures, expression
        From the library.
    problems
        Why the button is disabled, one line each; empty when it can play.
    free_text
        Whether it was typed at the desk (synthesized) rather than taken from the library.
    """

    id: str
    text: str
    category: str = "General"
    hotkey: str | None = None
    sound: SoundLike | None = None
    track: LipsyncTrack | None = None
    gestures: tuple[Gesture, ...] = ()
    expression: Expression | None = None
    problems: tuple[str, ...] = ()
    free_text: bool = False

    @property
    def enabled(self) -> bool:
        """Whether it can play."""
        return not self.problems and self.sound is not None

    @property
    def reason(self) -> str:
        """Why it cannot play (``""`` when it can)."""
        if self.problems:
            return "; ".join(self.problems)
        return "" if self.sound is not None else "its audio is not loaded"


def library_cue(
    utterance: Utterance,
    sound: SoundLike | str | None,
    track: LipsyncTrack | str | None,
) -> UtteranceCue:
    """Join a library utterance with its loaded sound and track.

    ``sound`` and ``track`` are what was loaded, or the one-line reason loading failed (a
    string), or ``None`` when loading was not tried (the utterance already had problems).
    """
    problems = [str(p) for p in utterance.problems]
    if isinstance(sound, str):
        problems.append(f"audio: {sound}")
    if isinstance(track, str):
        problems.append(f"visemes: {track}")
    return UtteranceCue(
        id=utterance.id,
        text=utterance.text,
        category=utterance.category,
        hotkey=str(utterance.hotkey) if utterance.hotkey is not None else None,
        sound=None if isinstance(sound, str) else sound,
        track=None if isinstance(track, str) else track,
        gestures=utterance.gestures,
        expression=utterance.expression,
        problems=tuple(problems),
    )


def speech_cue(cue_id: str, text: str, sound: SoundLike, track: LipsyncTrack) -> UtteranceCue:
    """Return the cue of a synthesized sentence (no gestures, no expression)."""
    return UtteranceCue(cue_id, text, "Say", None, sound, track, free_text=True)


def cue_motion(
    cue: UtteranceCue, layer: UtteranceLayer, clips: Mapping[str, ClipData]
) -> tuple[UtteranceMotion, tuple[str, ...]]:
    """Return the cue's motion on ``layer`` and warnings (gestures left out, one line each).

    The audio's duration is the sound's (what is heard); the mouth follows the track's cues
    and gestures start at their times, word marks read from the track's words.  A gesture
    whose clip is not in ``clips`` is left out with a warning.
    """
    duration = cue.sound.duration_s if cue.sound is not None else 0.0
    track = cue.track
    cues = (
        tuple(MouthCue(c.viseme.value, c.start, c.end) for c in track.visemes)
        if track is not None
        else ()
    )
    words = track.words if track is not None else ()
    warnings: list[str] = []
    gestures: list[TimedGesture] = []
    for gesture in cue.gestures:
        clip = clips.get(gesture.clip)
        if clip is None:
            warnings.append(
                f"utterance '{cue.id}': the character has no clip '{gesture.clip}'; "
                "the gesture is left out"
            )
            continue
        gestures.append(TimedGesture(clip, gesture_time(gesture, cue.text, words, duration)))
    expression = cue.expression
    if expression is not None and expression.name not in layer.layout.morph_index:
        warnings.append(
            f"utterance '{cue.id}': the character has no expression '{expression.name}'; "
            "it is left out"
        )
        expression = None
    motion = layer.timeline(cues, duration, gestures=gestures, expression=expression, name=cue.id)
    return motion, tuple(warnings)
