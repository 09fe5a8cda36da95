"""The desk's utterance machinery, built in one place for the composition root (no Qt).

:func:`build_desk_utterances` makes, around the character's behaviour:

* the audio engine (:func:`woz_app.audio.open_engine` on the frame loop's animation clock, so
  the engine's times — when a sample is heard — are the times the motion is sampled at; the
  null backend when there is no device),
* the :class:`~woz_app.behaviour.UtteranceLayer` over the behaviour (mouth morphs from the
  character's ``[visemes]``, its expressions and clips in the layout),
* the speech worker for the Say field (started by :meth:`DeskUtterances.warm_voice`, so a desk
  that never speaks free text never starts festival),
* the library's cues (:func:`~woz_app.gui.utterance_media.load_desk_cues`), and
* the :class:`~woz_app.control.UtteranceController`, whose events the desk controller logs
  while a session runs — each at its own time: the engine's times are turned into session
  times by their age on the animation clock.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from woz_app.behaviour import Library, UtteranceLayer
from woz_app.behaviour.utterance_tag import UtteranceSetup, find_utterance_layer
from woz_app.control import DeskController, Level, UtteranceController
from woz_app.errors import WozError
from woz_app.gui.audio_output import EngineOutput
from woz_app.gui.speech_worker import SpeechWorker
from woz_app.gui.utterance_media import load_desk_cues
from woz_app.motion import ClipData, Motion
from woz_app.session import JsonValue, Source

if TYPE_CHECKING:
    from woz_app.audio import AudioEngine
    from woz_app.character.model import Character
    from woz_app.speech import Synthesizer

__all__ = ["DeskUtterances", "build_desk_utterances", "synthesizer_for", "utterance_setup"]


def synthesizer_for(kind: str | None) -> Callable[[], Synthesizer] | None:
    """Return the opener of synthesizer ``kind`` (``festival``, ``espeak``; ``None``: default).

    Raises
    ------
    ValueError
        Another name.
    """
    if kind in (None, "off"):
        return None
    from woz_app.speech import SYNTHESIZERS, open_synthesizer

    if kind not in SYNTHESIZERS:
        raise ValueError(f"unknown synthesizer {kind!r} (use {' or '.join(SYNTHESIZERS)})")
    return lambda: open_synthesizer(kind)


@dataclass(slots=True)
class DeskUtterances:
    """What :func:`build_desk_utterances` made (closed with :meth:`close`).

    ``motion`` is the tree with the utterance layer in it: the behaviour itself when its file
    holds an ``<Utterances>`` layer, else ``layer`` over the behaviour.
    """

    layer: UtteranceLayer
    motion: Motion
    controller: UtteranceController
    engine: AudioEngine
    speech: SpeechWorker | None
    library: Library | None

    def warm_voice(self) -> None:
        """Start the synthesizer in the background if it is not running yet."""
        if self.speech is not None:
            self.speech.start()

    def close(self) -> None:
        """Stop the speech thread and the audio stream (idempotent)."""
        if self.speech is not None:
            self.speech.close()
        self.engine.close()


def build_desk_utterances(
    base: Motion,
    character: Character | None,
    clips: Mapping[str, ClipData],
    library: Path | None,
    desk: DeskController,
    now: Callable[[], float],
    *,
    engine: AudioEngine | None = None,
    synthesizer: Callable[[], Synthesizer] | None = None,
    speech: bool = True,
    audio_device: int | str | None = None,
    on_panic: Callable[[], object] | None = None,
) -> DeskUtterances:
    """Build the utterance layer, engine, speech worker and controller (see the module).

    Parameters
    ----------
    base
        The character's behaviour (the layer goes over it).
    character
        The loaded character (``None``: the stand-in figure; its mouth does not move).
    clips
        The character's clips (gestures).  A gesture or expression the character lacks does
        not disable its utterance: it plays without it (the button's tooltip says so).
    library
        The utterance library folder, or ``None``.
    desk
        Logs the events and shows the problems.
    now
        The animation clock (started).
    engine
        A started engine to use (tests); default: :func:`~woz_app.audio.open_engine` on
        ``audio_device`` with ``now`` as its clock.
    synthesizer
        Opens the synthesizer (default :func:`~woz_app.speech.open_synthesizer`).
    speech
        Whether the Say field may synthesize at all.
    on_panic
        Called on a panic stop (the desk stops the operator's clip).
    """

    def warn(text: str) -> None:
        desk.report(Level.WARNING, text, "utterances")

    if engine is None:
        from woz_app.audio import open_engine

        engine = open_engine(audio_device, now=now)
    found = find_utterance_layer(base)
    if found is not None:
        layer, motion = found, base
    else:
        setup = utterance_setup(character, clips)
        layer = UtteranceLayer(base, setup.visemes, morphs=setup.morphs, clips=setup.clips)
        motion = layer
    worker: SpeechWorker | None = None
    if speech:
        if synthesizer is None:
            from woz_app.speech import open_synthesizer

            synthesizer = open_synthesizer
        worker = SpeechWorker(synthesizer, engine.sample_rate_hz, engine.channels)

    def log(kind: str, fields: dict[str, JsonValue], t: float | None) -> None:
        age = 0.0 if t is None else now() - t
        desk.log_event(kind, fields, Source.OPERATOR, age_s=age)

    controller = UtteranceController(
        EngineOutput(engine),
        layer,
        log,
        clips=clips,
        speech=worker,
        warn=warn,
        on_panic=on_panic,
    )
    loaded: Library | None = None
    if library is not None:
        try:
            loaded, cues = load_desk_cues(library, engine.sample_rate_hz, engine.channels)
        except (WozError, OSError) as exc:
            desk.report(Level.ERROR, f"The utterance library cannot be loaded: {exc}", "utterances")
        else:
            controller.set_cues(cues)
            disabled = [c for c in cues if not c.enabled]
            if disabled:
                warn(
                    f"{len(disabled)} of {len(cues)} utterances cannot play (hover over "
                    f"their buttons to see why): {', '.join(c.id for c in disabled[:5])}"
                    + (" …" if len(disabled) > 5 else "")
                )
    return DeskUtterances(layer, motion, controller, engine, worker, loaded)


def utterance_setup(character: Character | None, clips: Mapping[str, ClipData]) -> UtteranceSetup:
    """Return what an utterance layer must know of ``character``: mouth, expressions, clips."""
    morphs = tuple(character.morph_names) if character is not None else ()
    table = character.settings.get("visemes") if character is not None else None
    return UtteranceSetup.of(table if isinstance(table, dict) else None, morphs, clips.values())
