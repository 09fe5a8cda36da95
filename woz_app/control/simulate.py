"""The character without hardware: a scenario run headless in fixed frames (DESIGN §8).

:class:`Simulation` builds the tree the desk builds, ``ClipLayer(UtteranceLayer(main))``,
with an :class:`~woz_app.control.UtteranceController` on an audio port and a
:class:`~woz_app.control.living_character.LivingCharacter` around it, and advances time in
fixed frames (default 90 Hz) on a :class:`~woz_app.session.ManualClock`.  Each frame at
``t = k / rate``::

    audio blocks due by t    stepped one by one, the clock at each block's start, so sounds
                             are heard with their real timing (``utterance_start``/``_end``)
    wizard actions due by t  scenario parameters (set at their own times) and utterances
                             (triggered at their own times, as if pressed then)
    participant at t         a tracker sample on the path (none while ``absent``) and a
                             simulated microphone reading (speaking inside a ``speaking``
                             interval: −25 dBFS, else the −60 dBFS noise floor)
    controller.tick(t), living.tick(t), pose = motion.sample(t), living.after_sample(t, pose)
    character_state          at exact ticks t = k/10 s (:class:`~.character_state.StateTicks`;
                             with the rate a multiple of 10 Hz each tick is a frame's time,
                             logged as ``k / 10`` exactly)

The session folder is the one a live session writes: ``session.json``, ``events.jsonl``,
``tracker.tsv`` and ``mic.tsv``; the desk clock and the session clock are the same clock
here (zero at the session's start).  The same scenario, seed and files give the same
``events.jsonl``.

Audio: the owner gives an :class:`~woz_app.control.AudioPort` and its :class:`AudioSteps`
(``woz-app simulate`` uses the real engine on a hand-stepped null backend), so this module
stays pure: nothing here reads a clock or opens a device.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Final, Protocol

from woz_app.behaviour import UtteranceLayer, VisemeMap
from woz_app.behaviour.automatic import DecisionLog
from woz_app.behaviour.tags import behaviour_tags
from woz_app.behaviour.utterance_tag import UtteranceSetup, find_utterance_layer
from woz_app.character.model import Character
from woz_app.control.audio_port import AudioPort
from woz_app.control.character_motion import behaviour_loaders
from woz_app.control.character_state import StateTicks, character_state
from woz_app.control.clip_layer import ClipLayer
from woz_app.control.idle import idle_motion
from woz_app.control.input_samples import MicReading, TrackerSample
from woz_app.control.living_character import LivingCharacter, ShiftDetector
from woz_app.control.posture_shift import PostureShiftDetector
from woz_app.control.scenario import Intervals, ParticipantPath, Scenario, check_scenario
from woz_app.control.session_files import RecordingLoaders
from woz_app.control.utterance_controller import UtteranceController
from woz_app.control.utterance_cue import UtteranceCue
from woz_app.errors import WozError
from woz_app.motion import Behaviour, ClipData, load_behaviour
from woz_app.motion.xmlfile import TagSpec
from woz_app.session import (
    Event,
    JsonValue,
    ManualClock,
    Session,
    SessionError,
    Source,
    warning,
)

__all__ = [
    "RATE_HZ",
    "STATE_HZ",
    "AudioSteps",
    "Simulation",
    "SimulationSummary",
    "TagsFor",
    "default_posture_detector",
    "load_simulated_behaviour",
    "simulation_tags",
]

RATE_HZ: Final = 90.0
"""Frames per simulated second (the desk's frame rate)."""
STATE_HZ: Final = 10.0
"""``character_state`` events per simulated second."""
TICK_AT_FRAME_S: Final = 1e-9
"""A tick this close before a frame is logged from the frame's pose (s)."""
SPEAKING_DB: Final = -25.0
"""The simulated microphone's level while the participant speaks (dBFS)."""
NOISE_FLOOR_DB: Final = -60.0
"""The simulated microphone's level and noise floor otherwise (dBFS)."""

TagsFor = Callable[[DecisionLog], Sequence[TagSpec]]
"""Makes the behaviour package's XML tags, their decisions going to the given log."""


def simulation_tags(
    decisions: DecisionLog, utterances: UtteranceSetup | None = None
) -> tuple[TagSpec, ...]:
    """Return the behaviour package's XML tags (``<Blink>``, ``<Gaze>`` …) for ``decisions``.

    ``utterances``: the character's mouth, expressions and clips for an ``<Utterances>``
    layer in the file.
    """
    return behaviour_tags(decisions, utterances)


def default_posture_detector() -> ShiftDetector:
    """Return the participant posture-shift detector a simulation runs with (the desk's).

    :class:`~woz_app.control.posture_shift.PostureShiftDetector` with its defaults: a head
    displacement of 0.1 m within 0.5 s, then 3 s refractory.
    """
    return PostureShiftDetector()


def load_simulated_behaviour(
    path: Path,
    character: Character | None,
    decisions: DecisionLog,
    seed: int | None = None,
    tags: TagsFor = simulation_tags,
    read: list[Path] | None = None,
) -> Behaviour:
    """Load the behaviour file ``path`` as the desk runs it, with the automatic tags.

    Clips are fitted to ``character``'s skeleton; ``seed`` overrides the file's.  ``read``
    receives the path of every clip file its ``src=`` loads.

    Raises
    ------
    BehaviourError
        The file is invalid (the message names the file and line).
    """
    loaders = behaviour_loaders(character) if read is None else RecordingLoaders(character, read)
    return load_behaviour(path, seed, loaders=loaders, tags=tuple(tags(decisions)))


class AudioSteps(Protocol):
    """The hand-stepped side of the audio port: one buffer at a time."""

    @property
    def block_s(self) -> float:
        """Seconds of audio one :meth:`step` processes."""
        ...

    def step(self) -> None:
        """Process one buffer now (the clock is at the buffer's start)."""
        ...


@dataclass(slots=True)
class SimulationSummary:
    """What a run did.

    Attributes
    ----------
    seconds
        Simulated time (s).
    frames
        Frames sampled.
    events
        Events handed to the session log.
    warnings
        ``warning`` events logged (audio, missing gestures …), their messages.
    """

    seconds: float
    frames: int
    events: int = 0
    warnings: list[str] = field(default_factory=list)


class Simulation:
    """A scenario, a behaviour and its utterances, ready to run into a session.

    Parameters
    ----------
    scenario
        What the participant and the wizard do.
    behaviour
        The loaded behaviour (its ``main`` runs, its inputs are fed); ``None``: the built-in
        idle motion.
    decisions
        The log the behaviour's automatic behaviours record into.
    port, audio
        The audio output and its stepper (``None``: no utterances can play).
    clips
        The character's clips (gestures, and the operator clip layer).
    visemes
        The character's viseme table (default: none; the mouth does not move).
    morphs
        The character's morph names (expressions).
    cues
        The utterance library's cues; scenario ids refer to them.
    library
        The library's name for messages (``utterances/demo``).
    rate_hz
        Frames per second; a whole multiple of :data:`STATE_HZ`.
    stale_after_s, posture_detector
        See :class:`~woz_app.control.living_character.LivingCharacter`.

    Raises
    ------
    ScenarioError
        A scenario parameter the behaviour does not have (or a value out of its range), or
        an utterance id the library lacks or cannot play.
    ValueError
        A rate that is not a positive multiple of :data:`STATE_HZ`.
    """

    def __init__(
        self,
        scenario: Scenario,
        *,
        behaviour: Behaviour | None,
        decisions: DecisionLog,
        port: AudioPort | None = None,
        audio: AudioSteps | None = None,
        clips: Mapping[str, ClipData] | None = None,
        visemes: VisemeMap | None = None,
        morphs: Iterable[str] = (),
        cues: Iterable[UtteranceCue] = (),
        library: str = "",
        rate_hz: float = RATE_HZ,
        stale_after_s: float = 0.5,
        posture_detector: ShiftDetector | None = None,
    ) -> None:
        ratio = rate_hz / STATE_HZ
        if not (math.isfinite(ratio) and ratio >= 1 and ratio == round(ratio)):
            raise ValueError(f"rate_hz must be a whole multiple of {STATE_HZ:g} Hz, got {rate_hz}")
        self.scenario = scenario
        self.rate_hz = float(rate_hz)
        self._state_every = round(ratio)
        self._audio = audio
        self._library = library
        clip_map = dict(clips or {})
        morph_list = list(morphs)
        main = behaviour.main if behaviour is not None else idle_motion()
        found = find_utterance_layer(main)
        if found is not None:  # the behaviour holds its own <Utterances> layer
            self.layer, top = found, main
        else:
            self.layer = UtteranceLayer(
                main,
                visemes if visemes is not None else VisemeMap.for_morphs(morph_list),
                morphs=morph_list,
                clips=clip_map.values(),
            )
            top = self.layer
        self.motion = ClipLayer(top, clips=clip_map.values())
        self._session: Session | None = None
        self._t = 0.0
        self._pending_warnings: list[str] = []
        self.summary = SimulationSummary(0.0, 0)
        self.controller: UtteranceController | None = None
        if port is not None:
            self.controller = UtteranceController(
                port, self.layer, self._utterance_log, clips=clip_map, warn=self._warn
            )
            self.controller.set_cues(cues)
        self.living = LivingCharacter(
            behaviour,
            decisions,
            motion=self.motion,
            log=self._log,
            stale_after_s=stale_after_s,
            posture_detector=posture_detector,
        )
        check_scenario(scenario, self.living.check_parameter, self._utterance_problem)
        self._path = ParticipantPath(scenario.path) if scenario.path else None
        self._absent = Intervals(scenario.absent)
        self._speaking = Intervals(scenario.speaking)

    # ------------------------------------------------------------------ checks
    def _utterance_problem(self, uid: str) -> str:
        controller = self.controller
        if controller is None or not controller.cues:
            return f"there is no utterance library to play {uid!r:.60} from"
        if controller.cue(uid) is None:
            where = f" in {self._library}" if self._library else ""
            return f"there is no utterance {uid!r:.60}{where}"
        return controller.unavailable(uid)

    # ------------------------------------------------------------------ logging
    def _log(self, kind: str, fields: Mapping[str, JsonValue], source: Source, t: float) -> None:
        session = self._session
        if session is None:
            return
        try:
            session.log(Event(max(0.0, t), kind, source, dict(fields)))
        except SessionError as exc:
            self._warn(f"could not log {kind}: {exc}")
            return
        self.summary.events += 1
        if kind == "warning":
            message = fields.get("message")
            self.summary.warnings.append(str(message))

    def _utterance_log(self, kind: str, fields: dict[str, JsonValue], t: float | None) -> None:
        when = self._t if t is None else t
        self._log(kind, fields, Source.OPERATOR, when)
        self.living.note_utterance_event(kind, when)

    def warn(self, text: str) -> None:
        """Log a ``warning`` (``where``: ``simulate``) now, or at the start of the run."""
        self._warn(text)

    def _warn(self, text: str) -> None:
        if self._session is None:
            self._pending_warnings.append(text)
            return
        self._log_event(warning(max(0.0, self._t), text, "simulate"))

    def _log_event(self, event: Event) -> None:
        self._log(event.type, event.fields, event.source, event.t)

    # ------------------------------------------------------------------ running
    def frames(self, seconds: float) -> int:
        """Return how many frame intervals ``seconds`` of simulated time take."""
        return max(0, round(seconds * self.rate_hz))

    def run(
        self,
        session: Session,
        clock: ManualClock,
        seconds: float,
        progress: Callable[[float], object] | None = None,
    ) -> SimulationSummary:
        """Run ``seconds`` of the scenario into the open ``session`` (its clock is ``clock``).

        Frames are sampled at ``t = 0, 1/rate, …, seconds``; ``progress(t)`` is called after
        each whole simulated second.  The session is left open (the caller closes it at
        ``seconds``).

        Raises
        ------
        SessionFileError
            The stream files cannot be created in the session folder.
        """
        self._session = session
        self._t = clock.t
        living = self.living
        living.start_recording(session.folder, 0.0)
        for text in self._pending_warnings:
            self._warn(text)
        self._pending_warnings.clear()
        try:
            self._loop(clock, self.frames(seconds), progress)
        finally:
            living.stop_recording()
        self.summary.seconds = float(seconds)
        return self.summary

    def _loop(
        self, clock: ManualClock, frames: int, progress: Callable[[float], object] | None
    ) -> None:
        scenario, living, controller = self.scenario, self.living, self.controller
        audio = self._audio
        block = 0
        params, utterances = scenario.parameters, scenario.utterances
        next_param = next_utterance = 0
        next_second = 1
        ticks = StateTicks(STATE_HZ)
        ticks.start(0.0)

        for k in range(frames + 1):
            t = k / self.rate_hz
            if audio is not None:
                while (start := block * audio.block_s) <= t:
                    clock.t = max(clock.t, start)
                    audio.step()
                    block += 1
            clock.t = max(clock.t, t)
            self._t = t
            while next_param < len(params) and params[next_param].t <= t:
                p = params[next_param]
                living.set_parameter(p.name, p.value, Source.OPERATOR, t=p.t)
                next_param += 1
            while next_utterance < len(utterances) and utterances[next_utterance].t <= t:
                u = utterances[next_utterance]
                if controller is not None:
                    try:
                        controller.trigger(u.id, t=u.t)
                    except WozError as exc:
                        self._warn(f"utterances[{u.index}]: {exc}")
                next_utterance += 1
            if self._path is not None and not self._absent.contains(t):
                living.add_tracker_samples([TrackerSample(t, self._path.at(t))])
            speaking = self._speaking.contains(t)
            level = SPEAKING_DB if speaking else NOISE_FLOOR_DB
            living.add_mic_readings([MicReading(t, level, speaking, speaking, NOISE_FLOOR_DB)])
            at_frame: list[float] = []
            for tick_t, tau in ticks.due(t):  # a tick is a frame's time (to rounding)
                if tau < t - TICK_AT_FRAME_S:
                    self._log_event(character_state(tick_t, self.motion.sample(tau)))
                else:
                    at_frame.append(tick_t)
            if controller is not None:
                controller.tick(t)
            living.tick(t)
            pose = self.motion.sample(t)
            living.after_sample(t, pose)
            for tick_t in at_frame:
                self._log_event(character_state(tick_t, pose))
            self.summary.frames = k + 1
            if progress is not None and t >= next_second:
                progress(t)
                next_second = math.floor(t) + 1
