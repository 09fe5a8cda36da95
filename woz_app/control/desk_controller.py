"""The desk controller: operator commands → session log, with the rules the desk enforces.

Widgets call these methods and show what they return or raise; they hold no rules themselves
(house style rule 28).  The controller is pure: it reads time only through the injected session
clock and the injected wall-clock function used for folder names, so tests drive it with a
:class:`~woz_app.session.ManualClock` and a fixed date.

Errors the operator can cause raise :class:`~woz_app.control.errors.DeskError` subclasses (or
:class:`~woz_app.session.SessionFileError`) with a message meant for the operator; the desk shows
it.  Problems found while a session runs (a failing log writer, a frame that could not be drawn)
go through :meth:`DeskController.report`, which keeps them for display, logs them as ``error``
or ``warning`` events, and never stops the session.
"""

from __future__ import annotations

import logging
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from datetime import datetime
from enum import StrEnum
from pathlib import Path

from woz_app.control.character_state import character_state
from woz_app.control.errors import DeskInputError, DeskStateError
from woz_app.motion import Pose
from woz_app.session import (
    Clock,
    Event,
    FileRef,
    JsonValue,
    Session,
    SessionError,
    SessionMetadata,
    SessionStateError,
    Source,
    error,
    marker,
    parameter,
    sanitise_participant,
    warning,
)
from woz_app.session.metadata import read_files

__all__ = ["DeskConfig", "DeskController", "DeskMessage", "DeskState", "Level", "SessionForm"]

_log = logging.getLogger(__name__)


class DeskState(StrEnum):
    """Whether a session is running."""

    IDLE = "idle"
    RUNNING = "running"


class Level(StrEnum):
    """Severity of a desk message."""

    INFO = "info"
    WARNING = "warning"
    ERROR = "error"


@dataclass(frozen=True, slots=True)
class DeskMessage:
    """A message for the operator.

    Attributes
    ----------
    level
        Severity.
    text
        What happened and, where possible, what to do.
    where
        The part concerned (``session``, ``render``, ``frame`` …).
    t
        Session time in seconds when a session was running, else ``None``.
    """

    level: Level
    text: str
    where: str = ""
    t: float | None = None


@dataclass(frozen=True, slots=True)
class SessionForm:
    """What the operator typed into the session panel (free text, stripped on use)."""

    participant: str = ""
    condition: str = ""
    operator: str = ""
    notes: str = ""


@dataclass(frozen=True, slots=True)
class DeskConfig:
    """What the desk runs with, recorded in every ``session.json``.

    Attributes
    ----------
    sessions_dir
        Where session folders are created.
    app_version, git_revision
        Program version and commit (``None`` when unknown).
    character, utterances, behaviour
        Files in use (hashed into ``session.json``), or ``None``.
    seed
        The behaviour seed actually used (the file's or the one drawn), or ``None``.
    files
        ``(role, path)`` of every file the desk read (see
        :mod:`woz_app.control.session_files`), hashed into ``session.json``'s ``files`` at
        each session start.
    """

    sessions_dir: Path
    app_version: str = ""
    git_revision: str | None = None
    character: Path | None = None
    utterances: Path | None = None
    behaviour: Path | None = None
    seed: int | None = None
    files: tuple[tuple[str, Path], ...] = ()


Listener = Callable[[DeskMessage], None]


class DeskController:
    """Operator commands and their log entries.

    Parameters
    ----------
    config
        Paths and versions.
    clock
        The session clock (started at each session start).
    wall_clock
        Returns the local date and time, used only for session folder names.
    """

    MAX_MESSAGES = 200

    def __init__(
        self, config: DeskConfig, clock: Clock, wall_clock: Callable[[], datetime]
    ) -> None:
        self.config = config
        self._clock = clock
        self._wall_clock = wall_clock
        self._session: Session | None = None
        self._writer_failure_reported: str | None = None
        self.messages: deque[DeskMessage] = deque(maxlen=self.MAX_MESSAGES)
        self._listeners: list[Listener] = []
        self._state_listeners: list[Callable[[DeskState], None]] = []

    # ------------------------------------------------------------------ observation
    def add_listener(self, listener: Listener) -> None:
        """Call ``listener(message)`` for every new message."""
        self._listeners.append(listener)

    def add_state_listener(self, listener: Callable[[DeskState], None]) -> None:
        """Call ``listener(state)`` whenever a session starts or stops."""
        self._state_listeners.append(listener)

    @property
    def state(self) -> DeskState:
        """Whether a session is running."""
        return DeskState.RUNNING if self._session is not None else DeskState.IDLE

    @property
    def session(self) -> Session | None:
        """The running session, or ``None``."""
        return self._session

    @property
    def can_start(self) -> bool:
        """Whether Start may be pressed."""
        return self._session is None

    @property
    def can_stop(self) -> bool:
        """Whether Stop (and Marker) may be pressed."""
        return self._session is not None

    def session_time(self) -> float | None:
        """Seconds since session start, or ``None`` with no session running."""
        return None if self._session is None else self._session.now()

    # ------------------------------------------------------------------ commands
    def start_session(self, form: SessionForm) -> Session:
        """Start a session with the panel's fields.

        Raises
        ------
        DeskInputError
            If the participant ID is empty or has no usable characters.
        DeskStateError
            If a session is running already.
        SessionFileError
            If the session folder or its files cannot be created (the message says where).
        """
        if self._session is not None:
            raise DeskStateError("A session is already running; stop it first.")
        participant = form.participant.strip()
        if not participant:
            raise DeskInputError("Enter a participant ID before starting the session.")
        try:
            sanitise_participant(participant)
        except SessionError as exc:
            raise DeskInputError(
                f"The participant ID {participant!r} cannot be used in a folder name; "
                "use letters and digits."
            ) from exc
        cfg = self.config
        metadata = SessionMetadata(
            participant=participant,
            condition=form.condition.strip(),
            operator=form.operator.strip(),
            notes=form.notes.strip(),
            app_version=cfg.app_version,
            git_revision=cfg.git_revision,
            character=_ref(cfg.character),
            utterances=_ref(cfg.utterances),
            behaviour=_ref(cfg.behaviour),
            seed=cfg.seed,
            files=read_files(cfg.files),
        )
        session = Session.open(cfg.sessions_dir, metadata, self._clock, self._wall_clock())
        self._session = session
        self._writer_failure_reported = None
        self._emit(DeskMessage(Level.INFO, f"Session started: {session.folder}", "session", 0.0))
        self._emit_state()
        return session

    def stop_session(self, reason: str = "operator") -> Path:
        """Stop the running session; return its folder.

        The session is closed even when its log fails; the failure is then reported.

        Raises
        ------
        DeskStateError
            If no session is running.
        """
        session = self._require_session("stop")
        self._session = None
        try:
            session.close(reason=reason)
        except SessionError as exc:
            self._emit(DeskMessage(Level.ERROR, f"The session log failed: {exc}", "session"))
        else:
            self._emit(DeskMessage(Level.INFO, f"Session stopped: {session.folder}", "session"))
        self._emit_state()
        return session.folder

    def add_marker(self, text: str) -> Event:
        """Log an operator marker with ``text`` (may be empty: a bare time mark).

        Raises
        ------
        DeskStateError
            If no session is running.
        """
        session = self._require_session("add a marker")
        event = marker(session.now(), text.strip())
        self._log(session, event)
        return event

    def set_parameter(self, name: str, value: JsonValue) -> Event:
        """Log that parameter ``name`` was set to ``value`` by the operator.

        Raises
        ------
        DeskStateError
            If no session is running.
        """
        session = self._require_session("log a parameter")
        event = parameter(session.now(), name, value)
        self._log(session, event)
        return event

    def note_setting(self, name: str, value: JsonValue) -> Event | None:
        """Log a desk setting the operator changed (``parameter`` event) if a session runs.

        Unlike :meth:`set_parameter` this is not an error without a session: desk actions such
        as opening the participant window are logged when there is a log to write to.
        """
        session = self._session
        if session is None:
            return None
        event = parameter(session.now(), name, value)
        self._log(session, event)
        return event

    def log_gesture(self, clip: str, source: Source = Source.OPERATOR) -> Event | None:
        """Log a ``gesture`` event (``{"clip": clip}``) if a session runs; else do nothing."""
        session = self._session
        if session is None:
            return None
        event = Event(session.now(), "gesture", source, {"clip": clip})
        self._log(session, event)
        return event

    def log_event(
        self,
        kind: str,
        fields: Mapping[str, JsonValue],
        source: Source = Source.OPERATOR,
        *,
        age_s: float = 0.0,
    ) -> Event | None:
        """Log an event of type ``kind`` that happened ``age_s`` seconds ago, if a session runs.

        Its time is ``session.now() - age_s`` and at least 0 (an event from before the session
        started is logged at its start); a negative ``age_s`` is an event still to come (a
        sound heard after the output latency).  Without a session nothing happens.
        """
        session = self._session
        if session is None:
            return None
        event = Event(max(0.0, session.now() - age_s), kind, source, dict(fields))
        self._log(session, event)
        return event

    def report(self, level: Level, text: str, where: str = "") -> DeskMessage:
        """Show a problem to the operator and, during a session, log it; never raises.

        ``ERROR`` and ``WARNING`` become ``error``/``warning`` events when a session runs.
        """
        session = self._session
        t = session.now() if session is not None else None
        message = DeskMessage(level, text, where, t)
        log = _log.error if level is Level.ERROR else _log.warning
        if level is not Level.INFO:
            log("%s: %s", where or "desk", text)
        if session is not None and t is not None and level is not Level.INFO:
            make = error if level is Level.ERROR else warning
            try:
                session.log(make(t, text, where))
            except SessionError as exc:
                _log.error("could not log the %s: %s", level.value, exc)
        self._emit(message)
        return message

    def log_character_state(self, t: float, pose: Pose) -> Event | None:
        """Log ``character_state`` of ``pose`` at session time ``t`` if a session runs.

        The frame loop calls it at the exact ticks ``t = k / 10`` s with the pose sampled at
        each tick (:class:`~woz_app.control.character_state.StateTicks`).
        """
        session = self._session
        if session is None:
            return None
        event = character_state(t, pose)
        self._log(session, event)
        return event

    def poll(self) -> None:
        """Check the running session's log writer once per frame; report each new failure once.

        A failure (disk full, folder removed, a stalled disk) is shown as an ``ERROR`` message
        naming where the events go now; the writer itself writes an ``error`` event into its
        fallback file.
        """
        session = self._session
        if session is None:
            return
        failure = session.failure
        if failure is None or failure == self._writer_failure_reported:
            return
        self._writer_failure_reported = failure
        self._emit(
            DeskMessage(
                Level.ERROR,
                f"The session log cannot be written: {failure}. The session keeps running; "
                "stop it and check the disk.",
                "session",
                session.now(),
            )
        )

    def shutdown(self) -> None:
        """Stop a running session because the program is closing (no error if none)."""
        if self._session is not None:
            self.stop_session(reason="quit")

    # ------------------------------------------------------------------ helpers
    def _require_session(self, what: str) -> Session:
        if self._session is None:
            raise DeskStateError(f"Start a session to {what}.")
        return self._session

    def _log(self, session: Session, event: Event) -> None:
        try:
            session.log(event)
        except SessionStateError as exc:
            raise DeskStateError(str(exc)) from exc
        except SessionError as exc:
            self.poll()
            self.report(Level.ERROR, f"Could not log {event.type}: {exc}", "session")

    def _emit(self, message: DeskMessage) -> None:
        self.messages.append(message)
        for listener in list(self._listeners):
            listener(message)

    def _emit_state(self) -> None:
        state = self.state
        for listener in list(self._state_listeners):
            listener(state)


def _ref(path: Path | None) -> FileRef | None:
    return None if path is None else FileRef.of(path)
