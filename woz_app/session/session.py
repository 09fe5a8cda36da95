"""A running session: its folder, ``session.json``, clock and event log writer together.

:meth:`Session.open` creates the folder (never overwriting one), starts the clock, writes
``session.json`` and logs ``session_start`` at ``t = 0``; :meth:`Session.log` appends events;
:meth:`Session.close` logs ``session_end``, stops the writer and adds the end fields to
``session.json``: ``duration_s``, ``end_reason``, ``log_complete`` (whether every accepted event
is in ``events.jsonl``) and ``events_written`` (its lines); when the log is incomplete also
``log_error`` (one line), ``events_fallback`` (the fallback file or ``null``),
``events_in_fallback`` and ``events_lost``.  A writer failure is written into ``session.json``
(``log_complete: false`` and ``log_error``) as soon as :meth:`Session.log` notices it, so a
session that then crashes does not look complete either.  A ``session.json`` without
``duration_s`` is a session that never closed (a crash): its log may lack the last few
milliseconds of events (see :mod:`woz_app.session.writer`).

>>> import tempfile, datetime
>>> from woz_app.session import ManualClock, SessionMetadata, marker
>>> clock = ManualClock()
>>> with tempfile.TemporaryDirectory() as root:
...     s = Session.open(Path(root), SessionMetadata(participant="P01"), clock,
...                      when=datetime.datetime(2026, 1, 2, 3, 4, 5))
...     clock.advance(1.0)
...     s.log(marker(s.now(), "hello"))
...     s.close()
...     s.folder.name
'20260102-030405_P01'
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from datetime import datetime
from pathlib import Path
from typing import Literal

from woz_app.limits import Limits
from woz_app.session.clock import Clock, ClockEpoch
from woz_app.session.errors import SessionError, SessionStateError
from woz_app.session.events import Event, JsonValue, session_end, session_start
from woz_app.session.folder import create_session_folder
from woz_app.session.metadata import SessionMetadata, write_session_json
from woz_app.session.writer import EventLogWriter, LogStatus

__all__ = ["EVENTS_FILE", "SESSION_FILE", "Session"]

_log = logging.getLogger(__name__)

EVENTS_FILE = "events.jsonl"
SESSION_FILE = "session.json"


class Session:
    """An open session (use :meth:`open`).

    Attributes
    ----------
    folder
        The session folder.
    metadata
        What ``session.json`` records.
    epoch
        The clock's epoch at ``t = 0``.
    """

    def __init__(
        self,
        folder: Path,
        metadata: SessionMetadata,
        clock: Clock,
        epoch: ClockEpoch,
        writer: EventLogWriter,
    ) -> None:
        self.folder = folder
        self.metadata = metadata
        self.epoch = epoch
        self._clock = clock
        self._writer = writer
        self._closed = False
        self._end_t: float | None = None
        self._failure_recorded = False
        self._listeners: list[Callable[[Event], None]] = []
        self._closing_hooks: list[Callable[[float], None]] = []

    @classmethod
    def open(
        cls,
        root: Path,
        metadata: SessionMetadata,
        clock: Clock,
        when: datetime,
        *,
        collision: Literal["suffix", "error"] = "suffix",
        fsync: bool = False,
        max_unwritten_s: float = 0.005,
        limits: Limits | None = None,
        spare_dir: Path | None = None,
    ) -> Session:
        """Create a session folder under ``root``, start ``clock`` and the log.

        Parameters
        ----------
        root
            The sessions directory.
        metadata
            Recorded in ``session.json``.
        clock
            Started here (``t = 0``); its epoch goes into ``session.json``.
        when
            Start time used for the folder name (the caller's wall clock, usually local time).
        collision
            See :func:`~woz_app.session.folder.create_session_folder`.
        fsync, max_unwritten_s, limits, spare_dir
            See :class:`~woz_app.session.writer.EventLogWriter`; ``clock.now`` bounds how far
            :meth:`log` may run ahead of the disk.

        Raises
        ------
        SessionFileError
            If the folder or its files cannot be created.
        """
        folder = create_session_folder(root, metadata.participant, when, collision)
        epoch = clock.start()
        write_session_json(folder, metadata.to_json(epoch, folder.name))
        writer = EventLogWriter(
            folder / EVENTS_FILE,
            fsync=fsync,
            now=clock.now,
            max_unwritten_s=max_unwritten_s,
            limits=limits,
            spare_dir=spare_dir,
        ).start()
        session = cls(folder, metadata, clock, epoch, writer)
        session.log(session_start(0.0, participant=metadata.participant))
        _log.info("session started in %s", folder)
        return session

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` has been called."""
        return self._closed

    @property
    def writer(self) -> EventLogWriter:
        """The event log writer (for health checks)."""
        return self._writer

    @property
    def events_path(self) -> Path:
        """Path of ``events.jsonl``."""
        return self.folder / EVENTS_FILE

    def now(self) -> float:
        """Return the session time in seconds (reads the injected clock)."""
        return self._clock.now()

    def log(self, event: Event) -> None:
        """Append ``event`` to the log (checked here, written by the writer thread).

        A writer failure does not make this raise (the event goes to the fallback file or is
        counted lost; see :attr:`failure`); the first call that sees one records it in
        ``session.json``.

        Raises
        ------
        SessionStateError
            If the session is closed.
        SessionLogError
            If the event cannot be written as JSON (see
            :func:`~woz_app.session.encode.encode_event`).
        """
        if self._closed:
            raise SessionStateError(f"session {self.folder.name} is closed")
        self._writer.write(event)
        if not self._failure_recorded and self._writer.failure is not None:
            self._record_failure()
        self._tell(event)

    def add_listener(self, listener: Callable[[Event], None]) -> None:
        """Call ``listener(event)`` after each event is accepted, ``session_end`` included.

        A listener (an LSL outlet, a monitor) runs on the logging thread after the event is
        queued for the file, so it can never lose one; an exception it raises is logged and
        the listener is dropped.
        """
        self._listeners.append(listener)

    def add_closing_hook(self, hook: Callable[[float], None]) -> None:
        """Call ``hook(end_t)`` when :meth:`close` begins, before ``session_end``.

        The hook may still :meth:`log` events (a clock offset measured at the end).
        """
        self._closing_hooks.append(hook)

    def _tell(self, event: Event) -> None:
        for listener in list(self._listeners):
            try:
                listener(event)
            except Exception as exc:  # a listener is an extra; the log itself carries on
                _log.error("session listener %r failed and was removed: %s", listener, exc)
                self._listeners.remove(listener)

    @property
    def failure(self) -> str | None:
        """One line for the operator when the log is not being written, else ``None``.

        Set from the moment the writer fails (where the events go then is part of the text)
        and while it is stalled; poll it (the desk does, every frame).
        """
        if self._writer.failure is None and not self._writer.stalled:
            return None
        status = self._writer.status()
        if status.failure is not None:
            return status.failure
        if status.stalled:
            return (
                f"the event log {status.path} has not been written for a while (is the disk "
                "hung?); events wait in memory"
            )
        return None

    def status(self) -> LogStatus:
        """Return the log writer's counts and failure (a :class:`~.writer.LogStatus`)."""
        return self._writer.status()

    def check(self) -> None:
        """Raise :class:`~woz_app.session.errors.SessionFileError` if the writer has failed."""
        self._writer.check()

    def _record_failure(self) -> None:
        self._failure_recorded = True
        status = self._writer.status()
        try:
            write_session_json(
                self.folder,
                self.metadata.to_json(
                    self.epoch,
                    self.folder.name,
                    {"log_complete": False, "log_error": status.failure},
                ),
            )
        except SessionError as exc:
            _log.error("cannot record the log failure in session.json: %s", exc)

    def close(self, t: float | None = None, reason: str = "operator") -> None:
        """Log ``session_end`` at ``t`` (default: now), stop the writer, finish ``session.json``.

        Closing twice does nothing.  The writer is stopped and ``session.json`` finished even
        when logging ``session_end`` fails; the first error is raised afterwards.

        Raises
        ------
        SessionFileError
            If the writer failed during the session or the files cannot be finished.
        """
        if self._closed:
            return
        end_t = self._clock.now() if t is None else t
        first_error: Exception | None = None
        for hook in self._closing_hooks:
            try:
                hook(end_t)
            except Exception as exc:  # finish the files whatever happened, then report
                first_error = first_error or exc
        end = session_end(end_t, reason)
        try:
            self._writer.write(end)
        except Exception as exc:  # finish the files whatever happened, then report
            first_error = first_error or exc
        else:
            self._tell(end)
        self._closed = True
        self._end_t = end_t
        try:
            self._writer.close()
        except Exception as exc:
            first_error = first_error or exc
        try:
            write_session_json(
                self.folder,
                self.metadata.to_json(self.epoch, self.folder.name, self._end_fields(reason)),
            )
        except Exception as exc:
            first_error = first_error or exc
        _log.info("session %s closed after %.1f s", self.folder.name, end_t)
        if first_error is not None:
            raise first_error

    def _end_fields(self, reason: str) -> dict[str, JsonValue]:
        status = self._writer.status()
        end: dict[str, JsonValue] = {
            "duration_s": self._end_t,
            "end_reason": reason,
            "log_complete": status.complete,
            "events_written": status.written,
        }
        if not status.complete:
            end["log_error"] = status.failure or "the event log writer stalled"
            end["events_fallback"] = None if status.fallback is None else str(status.fallback)
            end["events_in_fallback"] = status.in_fallback
            end["events_lost"] = status.lost
        return end
