"""The runtime that makes the character live: inputs in, decisions out, live parameters.

:class:`LivingCharacter` sits between the input devices (or a scenario) and the character's
motion tree.  Each frame the owner (the desk's frame loop, or ``woz-app simulate``) calls::

    add_tracker_samples(…) / add_mic_readings(…)     as samples arrive (desk-clock times)
    tick(t)                   before sampling: feeds every input the tree reads, at t
    pose = motion.sample(t)
    after_sample(t, pose)     the pose's root and heading for the next frame; decisions → log

**Inputs** (the names of :mod:`woz_app.behaviour.automatic`): ``participant.position`` (the
latest tracker sample), ``participant.present`` (1 while the newest sample is at most
``stale_after_s`` old, else 0: the behaviours fall back to idle), ``participant.speaking``
(the microphone's detector, or :meth:`~LivingCharacter.set_participant_speaking`),
``participant.posture_shift`` (the count of shifts the posture-shift detector found),
``character.speaking`` (the character's own speech is heard) and ``character.root`` /
``character.heading_deg`` (from the previous frame's pose).  Only the inputs the behaviour
file reads are fed.

**Log** (DESIGN §7), through the injected ``log(type, fields, source, t)`` with ``t`` on the
desk clock: every :class:`~woz_app.behaviour.automatic.Decision` of the tree's automatic
behaviours at the decision's time (source ``auto``; tuples become lists);
``participant_speaking`` ``{"speaking": bool}`` and ``participant_posture_shift``
``{"count": n}`` when they change (source ``input``); ``parameter`` ``{"name", "value"}`` for
:meth:`~LivingCharacter.set_parameter` and ``event`` ``{"name"}`` for
:meth:`~LivingCharacter.send`.

**Streams**: between :meth:`~LivingCharacter.start_recording` and
:meth:`~LivingCharacter.stop_recording` every tracker sample goes to ``tracker.tsv`` (``t x y
z qx qy qz qw``) and every microphone reading to ``mic.tsv`` (``t level_db voice speaking
noise_floor_db``), ``t`` in session seconds (desk time − the desk time at the session start),
flushed about twice a second by :meth:`~LivingCharacter.tick`.

Times: automatic behaviours are expected where the tree's time is the desk's (at the top of
``main``, under ``Add``/``Override``/``Mask``, not inside a ``Loop`` or ``TimeWarp``), so a
decision's own time is a desk time; it is logged as it is.

Pure: nothing here reads a clock; every time is a parameter.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Final, Protocol

from woz_app.behaviour.automatic import (
    CHARACTER_HEADING,
    CHARACTER_ROOT,
    CHARACTER_SPEAKING,
    PARTICIPANT_POSITION,
    PARTICIPANT_POSTURE_SHIFT,
    PARTICIPANT_PRESENT,
    PARTICIPANT_SPEAKING,
    AutomaticBehaviour,
    Decision,
    DecisionLog,
    DecisionValue,
    ParameterError,
    ParameterSpec,
)
from woz_app.control.errors import DeskInputError
from woz_app.control.input_samples import MicReading, TrackerSample, Vec3
from woz_app.motion import FSM, Behaviour, Choice, Motion, MotionGraph, Pose, RandomChoice
from woz_app.session import JsonValue, Source
from woz_app.session.stream_file import StreamFile

__all__ = [
    "MIC_COLUMNS",
    "MIC_FILE",
    "TRACKER_COLUMNS",
    "TRACKER_FILE",
    "EventLog",
    "LiveParameter",
    "LivingCharacter",
    "ShiftDetector",
    "listened_events",
    "root_heading_deg",
]

EventLog = Callable[[str, Mapping[str, JsonValue], Source, float], object]
"""``(event type, fields, source, desk-clock time)``: the owner turns it into a session event."""

TRACKER_FILE: Final = "tracker.tsv"
TRACKER_COLUMNS: Final = ("t", "x", "y", "z", "qx", "qy", "qz", "qw")
MIC_FILE: Final = "mic.tsv"
MIC_COLUMNS: Final = ("t", "level_db", "voice", "speaking", "noise_floor_db")

FLUSH_EVERY_S: Final = 0.5
"""How often :meth:`LivingCharacter.tick` hands the stream files' rows to the OS (s)."""

_RESERVED: Final = frozenset({"t", "type", "source"})


class ShiftDetector(Protocol):
    """What the runtime needs of a participant posture-shift detector.

    ``woz_app.control.posture_shift.PostureShiftDetector`` has this shape; tests give fakes.
    """

    def update(self, sample: TrackerSample) -> bool:
        """Take the next tracker sample; return whether a new posture shift was detected."""
        ...


@dataclass(frozen=True, slots=True)
class LiveParameter:
    """One live parameter as the behaviour panel shows it.

    Attributes
    ----------
    name
        ``<behaviour>.<parameter>`` (``blink.rate_per_min``).
    behaviour
        The behaviour's name (``blink``).
    spec
        Range, default, units, step and tooltip.
    value
        The current value.
    """

    name: str
    behaviour: str
    spec: ParameterSpec
    value: float


def listened_events(motion: Motion) -> tuple[str, ...]:
    """Return the named events ``motion``'s tree reacts to, sorted, each once.

    These are the child names of every ``Choice`` and ``RandomChoice`` (an event naming one
    switches to it, or forces the next pick), the ``on`` of every ``FSM`` transition, and the
    clip names of every ``MotionGraph`` (an event routes the walk there).
    """
    names: set[str] = set()
    for node in motion.walk():
        if isinstance(node, Choice):
            names.update(node.names)
        elif isinstance(node, FSM):
            names.update(tr.on for tr in node.transitions)
        elif isinstance(node, RandomChoice):
            names.update(c.name for c in node.children if c.name)
        elif isinstance(node, MotionGraph):
            names.update(c.name for c in node.clips if c.name)
    return tuple(sorted(names))


def root_heading_deg(pose: Pose) -> float:
    """Return the pose's heading about +Y in degrees, as :func:`~.character_state.heading_deg`.

    The same convention (0 = facing +Z, ``(-180, 180]``, 0 when the root faces straight up or
    down), computed from the root quaternion directly: it runs every frame.
    """
    x, y, z, w = (float(c) for c in pose.root_rotation)
    fx = 2.0 * (x * z + w * y)
    fz = 1.0 - 2.0 * (x * x + y * y)
    if abs(fx) < 1e-12 and abs(fz) < 1e-12:
        return 0.0
    return math.degrees(math.atan2(fx, fz))


def _json(value: DecisionValue) -> JsonValue:
    if isinstance(value, tuple):
        return [float(v) for v in value]
    return value


class LivingCharacter:
    """Feeds a behaviour's inputs, logs its decisions, exposes its live parameters.

    Parameters
    ----------
    behaviour
        The loaded behaviour file (its inputs are fed); ``None``: a tree without inputs (the
        built-in idle motion).
    decisions
        The decision log the behaviour's automatic behaviours record into (the one their tags
        were built with).
    motion
        The tree that runs (the desk's ``ClipLayer(UtteranceLayer(main))``); default
        ``behaviour.main``.  Its automatic behaviours and events are found by walking it.
    log
        Where events go (see the module docstring); ``None``: nothing is logged.
    stale_after_s
        A tracker whose newest sample is older than this is stale (``participant.present`` 0).
    posture_detector
        Finds the participant's posture shifts in the tracker samples (``None``: none are
        detected; :meth:`note_posture_shift` still counts them).

    Raises
    ------
    ValueError
        Neither ``behaviour`` nor ``motion`` given, or ``stale_after_s`` not positive.
    """

    def __init__(
        self,
        behaviour: Behaviour | None,
        decisions: DecisionLog,
        *,
        motion: Motion | None = None,
        log: EventLog | None = None,
        stale_after_s: float = 0.5,
        posture_detector: ShiftDetector | None = None,
    ) -> None:
        if motion is None:
            if behaviour is None:
                raise ValueError("LivingCharacter needs a behaviour or a motion")
            motion = behaviour.main
        if not (math.isfinite(stale_after_s) and stale_after_s > 0):
            raise ValueError(f"stale_after_s must be > 0, got {stale_after_s}")
        self._behaviour = behaviour
        self.decisions = decisions
        self.motion = motion
        self._log = log
        self.stale_after_s = float(stale_after_s)
        self._detector = posture_detector
        self._inputs: frozenset[str] = behaviour.inputs if behaviour is not None else frozenset()
        groups: dict[str, list[AutomaticBehaviour]] = {}
        for node in motion.walk():
            if isinstance(node, AutomaticBehaviour):
                groups.setdefault(node.label, []).append(node)
        self._groups = groups
        self._events = listened_events(motion)
        self._t: float | None = None
        self._latest: TrackerSample | None = None
        self._dropped_seen = decisions.dropped
        self._utterances_heard = 0
        self._streams: dict[str, StreamFile] = {}
        self._desk_t0 = 0.0
        self._flushed_t: float | None = None
        self.participant_position: Vec3 | None = None
        """The newest tracker position (scene space, m), or ``None`` before any sample."""
        self.participant_present = False
        """Whether the tracker was fresh at the last :meth:`tick`."""
        self.participant_speaking = False
        """Whether the participant speaks (the last reading or call)."""
        self.character_speaking = False
        """Whether the character's own speech is heard."""
        self.character_root: Vec3 = (0.0, 0.0, 0.0)
        """The root of the last pose (scene space, m)."""
        self.character_heading_deg = 0.0
        """The heading of the last pose about +Y (degrees, 0 = facing +Z)."""
        self.posture_shifts = 0
        """Participant posture shifts detected so far."""

    # ------------------------------------------------------------------ structure
    @property
    def behaviours(self) -> Mapping[str, AutomaticBehaviour]:
        """The tree's automatic behaviours by name, in tree order (the first of each name)."""
        return {name: group[0] for name, group in self._groups.items()}

    @property
    def events(self) -> tuple[str, ...]:
        """The named events the tree listens for (see :func:`listened_events`), sorted."""
        return self._events

    @property
    def inputs(self) -> frozenset[str]:
        """The inputs the behaviour file reads (only these are fed)."""
        return self._inputs

    # ------------------------------------------------------------------ parameters
    def parameters(self) -> list[LiveParameter]:
        """Every live parameter, behaviours in tree order, ``enabled`` first in each."""
        out: list[LiveParameter] = []
        for label, group in self._groups.items():
            first = group[0]
            for spec in first.specs.values():
                out.append(
                    LiveParameter(f"{label}.{spec.name}", label, spec, first.parameter(spec.name))
                )
        return out

    def _resolve(self, name: str) -> tuple[list[AutomaticBehaviour], ParameterSpec]:
        label, dot, key = name.partition(".")
        group = self._groups.get(label) if dot else None
        spec = group[0].specs.get(key) if group else None
        if group is None or spec is None:
            known = [p.name for p in self.parameters()]
            listed = ", ".join(known) if known else "none: the behaviour has no live parameters"
            raise ParameterError(f"unknown parameter {name!r}; known parameters: {listed}")
        return group, spec

    def check_parameter(self, name: str, value: float) -> float:
        """Return ``value`` as the float :meth:`set_parameter` would set, without setting it.

        Raises
        ------
        ParameterError
            An unknown name (the message lists the known ones) or a value out of range.
        """
        _, spec = self._resolve(name)
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ParameterError(f"{name} must be a number, got {value!r}")
        return spec.check(value, name.partition(".")[0])

    def set_parameter(
        self,
        name: str,
        value: float,
        source: Source = Source.OPERATOR,
        t: float | None = None,
    ) -> None:
        """Set parameter ``name`` (``<behaviour>.<parameter>``) from time ``t`` on.

        ``t`` ``None``: from the next sample (logged at the last tick's time).  Every
        behaviour of that name gets it.  Logs ``parameter`` ``{"name", "value"}``.

        Raises
        ------
        ParameterError
            An unknown name (the message lists the known ones) or a value out of range.
        """
        group, _ = self._resolve(name)
        number = self.check_parameter(name, value)
        key = name.partition(".")[2]
        for behaviour in group:
            behaviour.set_parameter(key, number, t)
        self._emit("parameter", {"name": name, "value": number}, source, self._when(t))

    # ------------------------------------------------------------------ events
    def send(self, event: str, t: float | None = None, source: Source = Source.OPERATOR) -> None:
        """Send the named ``event`` to the tree at ``t`` (``None``: the last tick's time).

        Logs ``event`` ``{"name": event}``.

        Raises
        ------
        DeskInputError
            The tree does not listen for ``event``.
        """
        if event not in self._events:
            known = ", ".join(self._events) if self._events else "none"
            raise DeskInputError(f"the behaviour does not listen for {event!r} (events: {known})")
        when = self._when(t)
        self.motion.send(event, when)
        self._emit("event", {"name": event}, source, when)

    # ------------------------------------------------------------------ inputs
    def add_tracker_samples(self, samples: Iterable[TrackerSample]) -> None:
        """Take accepted tracker samples (desk-clock times, in order).

        Each is written to ``tracker.tsv`` while recording and given to the posture-shift
        detector; a detected shift logs ``participant_posture_shift``.
        """
        stream = self._streams.get(TRACKER_FILE)
        for sample in samples:
            if self._latest is None or sample.t >= self._latest.t:
                self._latest = sample
                self.participant_position = sample.position
            if stream is not None:
                q = sample.orientation
                stream.write(
                    (
                        self._session_t(sample.t),
                        *sample.position,
                        *(q if q is not None else (None, None, None, None)),
                    )
                )
            if self._detector is not None and self._detector.update(sample):
                self.note_posture_shift(sample.t)

    def note_posture_shift(self, t: float) -> None:
        """Count a participant posture shift at desk time ``t``; log it."""
        self.posture_shifts += 1
        self._emit("participant_posture_shift", {"count": self.posture_shifts}, Source.INPUT, t)

    def add_mic_readings(
        self, readings: Iterable[MicReading], *, update_speaking: bool = True
    ) -> None:
        """Take microphone readings: ``mic.tsv`` rows, and the speaking state from each.

        With ``update_speaking=False`` only the rows are written: the caller sets the state
        with :meth:`set_participant_speaking` from the detector's changes, which carry the
        time the voice really started or stopped.
        """
        stream = self._streams.get(MIC_FILE)
        for r in readings:
            if stream is not None:
                stream.write(
                    (self._session_t(r.t), r.level_db, r.voice, r.speaking, r.noise_floor_db)
                )
            if update_speaking:
                self.set_participant_speaking(r.t, r.speaking)

    def set_participant_speaking(
        self, t: float, speaking: bool, *, delay_s: float | None = None
    ) -> None:
        """Set whether the participant speaks from desk time ``t``; a change is logged.

        ``delay_s``: how long after ``t`` the detector knew (logged as ``delay_s``).
        """
        speaking = bool(speaking)
        if speaking != self.participant_speaking:
            self.participant_speaking = speaking
            fields: dict[str, JsonValue] = {"speaking": speaking}
            if delay_s is not None and math.isfinite(delay_s):
                fields["delay_s"] = round(max(0.0, delay_s), 4)
            self._emit("participant_speaking", fields, Source.INPUT, t)

    def set_character_speaking(self, t: float, speaking: bool) -> None:
        """Set whether the character's own speech is heard (from desk time ``t``)."""
        del t  # fed at the next tick, which is the next time the tree is sampled
        self.character_speaking = bool(speaking)

    def note_utterance_event(self, kind: str, t: float) -> None:
        """Follow the utterance log: ``utterance_start``/``utterance_end`` → character speaking.

        Counts sounds heard, so an interrupted utterance's end, heard after its successor
        started, does not silence the successor.  Other kinds are ignored.
        """
        if kind == "utterance_start":
            self._utterances_heard += 1
        elif kind == "utterance_end":
            self._utterances_heard = max(0, self._utterances_heard - 1)
        else:
            return
        self.set_character_speaking(t, self._utterances_heard > 0)

    # ------------------------------------------------------------------ the frame
    def tick(self, t: float) -> None:
        """Feed every input the behaviour reads at desk time ``t`` (call before sampling)."""
        self._t = t
        latest = self._latest
        self.participant_present = latest is not None and t - latest.t <= self.stale_after_s
        behaviour = self._behaviour
        if behaviour is not None and self._inputs:
            values: dict[str, float | tuple[float, ...]] = {
                PARTICIPANT_PRESENT: 1.0 if self.participant_present else 0.0,
                PARTICIPANT_SPEAKING: 1.0 if self.participant_speaking else 0.0,
                PARTICIPANT_POSTURE_SHIFT: float(self.posture_shifts),
                CHARACTER_SPEAKING: 1.0 if self.character_speaking else 0.0,
                CHARACTER_ROOT: self.character_root,
                CHARACTER_HEADING: self.character_heading_deg,
            }
            if self.participant_position is not None:
                values[PARTICIPANT_POSITION] = self.participant_position
            for name, value in values.items():
                if name in self._inputs:
                    behaviour.feed(name, t, value)
        if self._streams and (self._flushed_t is None or t - self._flushed_t >= FLUSH_EVERY_S):
            self.flush()
            self._flushed_t = t

    def after_sample(self, t: float, pose: Pose) -> None:
        """Take the frame's pose (root and heading for the next tick); log the decisions."""
        self._t = t if self._t is None else max(self._t, t)
        root = pose.root_position
        self.character_root = (float(root[0]), float(root[1]), float(root[2]))
        self.character_heading_deg = root_heading_deg(pose)
        for decision in self.decisions.drain():
            self._log_decision(decision)
        dropped = self.decisions.dropped
        if dropped > self._dropped_seen:
            self._emit(
                "warning",
                {
                    "message": f"{dropped - self._dropped_seen} behaviour decisions were not "
                    "logged (nobody drained the decision log in time)",
                    "where": "behaviour",
                },
                Source.SYSTEM,
                t,
            )
            self._dropped_seen = dropped

    def _log_decision(self, decision: Decision) -> None:
        fields = {k: _json(v) for k, v in decision.fields.items() if k not in _RESERVED}
        self._emit(decision.type, fields, Source.AUTO, decision.t)

    # ------------------------------------------------------------------ recording
    def start_recording(self, folder: Path, desk_time_at_start: float) -> None:
        """Start writing ``tracker.tsv`` and ``mic.tsv`` into the session ``folder``.

        Stream times are session seconds: desk time − ``desk_time_at_start``.  A recording
        already running is stopped first.

        Raises
        ------
        SessionFileError
            A stream file exists already or cannot be created.
        """
        self.stop_recording()
        tracker = StreamFile.create(folder / TRACKER_FILE, TRACKER_COLUMNS)
        try:
            mic = StreamFile.create(folder / MIC_FILE, MIC_COLUMNS)
        except Exception:
            tracker.close()
            raise
        self._streams = {TRACKER_FILE: tracker, MIC_FILE: mic}
        self._desk_t0 = float(desk_time_at_start)
        self._flushed_t = None

    def stop_recording(self) -> None:
        """Close the stream files (nothing when not recording)."""
        streams, self._streams = self._streams, {}
        for stream in streams.values():
            stream.close()

    def flush(self) -> None:
        """Hand the stream files' buffered rows to the operating system."""
        for stream in self._streams.values():
            stream.flush()

    @property
    def recording(self) -> bool:
        """Whether the stream files are open."""
        return bool(self._streams)

    @property
    def stream_failures(self) -> Sequence[str]:
        """Why a stream file stopped (one line each), for the desk to show."""
        return [s.failure for s in self._streams.values() if s.failure is not None]

    # ------------------------------------------------------------------ helpers
    def _session_t(self, t: float) -> float:
        return max(0.0, t - self._desk_t0)

    def _when(self, t: float | None) -> float:
        if t is not None:
            return t
        return self._t if self._t is not None else 0.0

    def _emit(self, kind: str, fields: Mapping[str, JsonValue], source: Source, t: float) -> None:
        if self._log is not None and math.isfinite(t):
            self._log(kind, fields, source, float(t))
