"""Reading session logs back: ``events.jsonl`` and a whole session folder.

The reader is forgiving exactly where a crash can leave damage and strict elsewhere: the
**last** non-blank line may be cut off (a process killed while writing it): when it is not
complete JSON (or ends inside a UTF-8 character) it is reported in :attr:`EventLog.truncated_line`
and skipped, even when blank lines follow it.  Anything else that is wrong — a malformed line
before it, a complete line that is not a valid event, non-finite numbers (``NaN``), nesting
deeper than ``max_json_depth``, a line longer than ``max_event_line_kb`` — means the file was
corrupted or edited and raises :class:`~woz_app.session.errors.SessionLogError` naming the line.
The file may be at most ``max_log_mb`` (:mod:`woz_app.limits`); a larger one, or one that is
not a regular file, raises :class:`~woz_app.session.errors.SessionFileError`.

A :class:`LoadedSession` gives its events and streams as column tables for analysis
(:mod:`woz_app.session.tables`): :meth:`LoadedSession.table` per event type,
:meth:`LoadedSession.stream_table` for ``tracker``, ``mic``, ``frames`` and
``character_state``, and the same as pandas DataFrames (:meth:`LoadedSession.to_frame`,
:meth:`LoadedSession.stream_frame`) when pandas is installed — it is not a dependency of
woz-app, and is imported only by those two methods.
"""

from __future__ import annotations

import importlib
import json
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

from woz_app.errors import InputFileError, InputLimitError
from woz_app.limits import Limits, current_limits
from woz_app.safe_files import decode_text, parse_json, read_bytes
from woz_app.session.errors import SessionError, SessionFileError, SessionLogError
from woz_app.session.events import Event
from woz_app.session.metadata import read_session_json
from woz_app.session.tables import (
    STREAM_FILES,
    ParsedStream,
    Table,
    character_state_table,
    event_table,
    parse_stream,
)

__all__ = [
    "FALLBACK_FILE",
    "EventLog",
    "LoadedSession",
    "load_session",
    "read_events",
    "read_stream",
]


@dataclass(frozen=True, slots=True)
class EventLog:
    """The events of one log file.

    Attributes
    ----------
    path
        The file read.
    events
        Every complete event, in file order.
    truncated_line
        The text of an incomplete last line that was skipped, or ``None``.
    """

    path: Path
    events: tuple[Event, ...]
    truncated_line: str | None = None

    @property
    def truncated(self) -> bool:
        """Whether an incomplete last line was skipped."""
        return self.truncated_line is not None

    def of_type(self, kind: str) -> list[Event]:
        """Return the events of one type, in order."""
        return [e for e in self.events if e.type == kind]

    def __iter__(self) -> Iterator[Event]:
        return iter(self.events)

    def __len__(self) -> int:
        return len(self.events)


@dataclass(frozen=True, slots=True)
class LoadedSession:
    """A session folder read back.

    Attributes
    ----------
    folder
        The session folder.
    metadata
        The parsed ``session.json``.
    log
        The parsed ``events.jsonl``.
    fallback
        The parsed ``events.fallback.jsonl`` when the writer failed during the session and
        wrote one (its first event is the ``error`` that says why), else ``None``.
    """

    folder: Path
    metadata: dict[str, Any]
    log: EventLog
    fallback: EventLog | None = None

    @property
    def log_complete(self) -> bool:
        """Whether the session closed and ``session.json`` says its log is complete.

        ``False`` for a session that never closed (a crash: ``duration_s`` is missing), one
        whose writer failed, and one with a fallback file.  Sessions written before
        ``log_complete`` existed count as complete when they closed.
        """
        return (
            "duration_s" in self.metadata
            and self.metadata.get("log_complete", True) is True
            and self.fallback is None
        )

    @property
    def events(self) -> Sequence[Event]:
        """Shorthand for ``log.events``."""
        return self.log.events

    @property
    def all_events(self) -> tuple[Event, ...]:
        """The events of ``events.jsonl`` and of the fallback file, sorted by ``t``.

        Ties keep their order (``events.jsonl`` first).  Without a fallback file this is
        ``events`` sorted by time (events logged with an age, such as a speaking change the
        detector confirmed later, are written after events that came later).
        """
        extra = self.fallback.events if self.fallback is not None else ()
        return tuple(sorted((*self.log.events, *extra), key=lambda e: float(e.t)))

    @property
    def kinds(self) -> tuple[str, ...]:
        """The event types in the log, in the order they first appear (by time)."""
        return tuple(dict.fromkeys(e.type for e in self.all_events))

    @property
    def streams(self) -> tuple[str, ...]:
        """The streams the session has, in this order.

        ``tracker``, ``mic`` and ``frames`` when their ``.tsv`` file exists, then
        ``character_state`` when the log holds such events.
        """
        names = [n for n in STREAM_FILES if (self.folder / f"{n}.tsv").exists()]
        if any(e.type == "character_state" for e in self.all_events):
            names.append("character_state")
        return tuple(names)

    def table(self, kind: str, *, flat: bool = False) -> Table:
        """Return the events of type ``kind`` as columns (``dict[str, list]``).

        ``t`` (session seconds) and ``source`` first, then one column per field seen in any
        event of that type, ``None`` where an event lacks it; ``flat=True`` splits vector
        fields into ``_x``/``_y``/``_z`` columns (:func:`woz_app.session.tables.event_table`).
        A type the log does not hold gives the two columns with no rows.  The fallback file's
        events are included; rows are in time order.
        """
        return event_table(self.all_events, kind, flat=flat)

    def stream(self, name: str, *, limits: Limits | None = None) -> ParsedStream:
        """Read the stream file ``<name>.tsv`` (``tracker``, ``mic``, ``frames``).

        Raises
        ------
        SessionFileError
            If ``name`` is not a stream file name, or the file is missing, not a regular file,
            larger than ``max_stream_mb``, not UTF-8 or malformed (the message names the file
            and line).
        """
        if name not in STREAM_FILES:
            raise SessionFileError(
                f"{self.folder}: no stream file named {name!r}; the stream files are "
                + ", ".join(STREAM_FILES),
                self.folder,
            )
        return read_stream(self.folder / f"{name}.tsv", limits=limits)

    def stream_table(self, name: str, *, limits: Limits | None = None) -> Table:
        """Return a continuous stream as columns, ``t`` first.

        ``name`` is ``tracker``, ``mic``, ``frames`` (their ``.tsv`` files, see
        :meth:`stream`) or ``character_state`` (those events, flattened:
        :func:`woz_app.session.tables.character_state_table`).

        Raises
        ------
        SessionFileError
            As :meth:`stream`.
        """
        if name == "character_state":
            return character_state_table(self.all_events)
        return self.stream(name, limits=limits).table

    def to_frame(self, kind: str, *, flat: bool = False) -> Any:
        """Return :meth:`table` as a ``pandas.DataFrame`` (pandas is imported only here).

        Raises
        ------
        SessionError
            If pandas is not installed.
        """
        pandas = _pandas(f"to_frame({kind!r})", "table")
        return pandas.DataFrame(self.table(kind, flat=flat))

    def stream_frame(self, name: str, *, limits: Limits | None = None) -> Any:
        """Return :meth:`stream_table` as a ``pandas.DataFrame``.

        Raises
        ------
        SessionError
            If pandas is not installed (checked before the stream is read).
        SessionFileError
            As :meth:`stream`.
        """
        pandas = _pandas(f"stream_frame({name!r})", "stream_table")
        return pandas.DataFrame(self.stream_table(name, limits=limits))


def _pandas(call: str, plain: str) -> Any:
    """Import pandas, or raise a :class:`SessionError` that says it is missing."""
    try:
        return importlib.import_module("pandas")
    except ImportError as exc:
        raise SessionError(
            f"LoadedSession.{call} needs pandas, which is not installed (pip install pandas); "
            f"LoadedSession.{plain}() gives the same columns as a dict of lists"
        ) from exc


def read_stream(path: Path | str, *, limits: Limits | None = None) -> ParsedStream:
    """Read a stream file (``tracker.tsv`` …) as a table (see :func:`parse_stream`).

    Raises
    ------
    SessionFileError
        If the file is missing, not a regular file, larger than ``max_stream_mb``, not UTF-8
        or malformed; the message names the file (and the line) and never quotes it.
    """
    path = Path(path)
    try:
        data = read_bytes(path, "max_stream_mb", what="session stream file", limits=limits)
        text = decode_text(data, path, what="session stream file")
    except (InputFileError, InputLimitError) as exc:
        raise SessionFileError(str(exc), path) from exc
    return parse_stream(text, path)


FALLBACK_FILE: Final = "events.fallback.jsonl"
"""Where the writer puts events it could not write to ``events.jsonl``
(see :mod:`woz_app.session.writer`)."""


def read_events(path: Path | str, *, limits: Limits | None = None) -> EventLog:
    """Read an ``events.jsonl`` file.

    Blank lines are ignored.  The last non-blank line may be incomplete (see the module
    docstring).

    Raises
    ------
    SessionFileError
        If the file cannot be read, is not a regular file or is larger than ``max_log_mb``.
    SessionLogError
        If a line is not a valid event (other than an incomplete last line).
    """
    path = Path(path)
    lim = limits if limits is not None else current_limits()
    try:
        data = read_bytes(path, "max_log_mb", what="session event log", limits=lim)
    except (InputFileError, InputLimitError) as exc:
        raise SessionFileError(str(exc), path) from exc
    raw_lines = data.split(b"\n")
    last = len(raw_lines) - 1
    while last >= 0 and not raw_lines[last].strip():
        last -= 1
    max_line = lim.bytes_limit("max_event_line_kb")
    events: list[Event] = []
    truncated: str | None = None
    for index in range(last + 1):
        raw = raw_lines[index]
        if not raw.strip():
            continue
        number = index + 1
        if len(raw) > max_line + 1:  # the writer never writes longer lines (+1: a "\r")
            raise SessionLogError(
                f"{path}:{number}: the line has {len(raw) / 1024:.0f} KiB, more than the limit "
                f"max_event_line_kb={lim.max_event_line_kb}; "
                + Limits.how_to_raise("max_event_line_kb"),
                number,
            )
        try:
            events.append(_parse(raw, number, path, lim, last_line=index == last))
        except _Truncated:
            truncated = raw.decode("utf-8", errors="replace")
    return EventLog(path=path, events=tuple(events), truncated_line=truncated)


def load_session(folder: Path | str, *, limits: Limits | None = None) -> LoadedSession:
    """Read a session folder: ``session.json``, ``events.jsonl`` and a fallback file if any.

    Raises
    ------
    SessionFileError
        If ``session.json`` or ``events.jsonl`` is missing, unreadable, too large or (for
        ``session.json``) not a JSON object; the message names the file.
    SessionLogError
        If a log is corrupt (see :func:`read_events`).
    """
    folder = Path(folder)
    metadata = read_session_json(folder)
    log = read_events(folder / "events.jsonl", limits=limits)
    fallback_path = folder / FALLBACK_FILE
    fallback = read_events(fallback_path, limits=limits) if fallback_path.exists() else None
    return LoadedSession(folder=folder, metadata=metadata, log=log, fallback=fallback)


class _Truncated(Exception):
    """The last line is an incomplete write (internal signal of :func:`_parse`)."""


def _parse(raw: bytes, number: int, path: Path, lim: Limits, *, last_line: bool) -> Event:
    where = f"{path}:{number}"
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        # A write cut inside a multi-byte character leaves a bad tail on the last line only.
        if last_line and exc.end >= len(raw) - 1 and exc.reason == "unexpected end of data":
            raise _Truncated from None
        raise SessionLogError(
            f"{where}: not UTF-8 text (invalid byte at offset {exc.start})", number
        ) from None
    try:
        record = parse_json(text, where, what="event line", limits=lim)
    except InputLimitError as exc:
        raise SessionLogError(str(exc), number) from None
    except json.JSONDecodeError as exc:
        if last_line:
            raise _Truncated from None
        raise SessionLogError(f"{where}: not valid JSON ({exc})", number) from None
    except ValueError as exc:  # NaN / Infinity, an integer too long
        raise SessionLogError(f"{where}: {exc}", number) from None
    if not isinstance(record, dict):
        raise SessionLogError(f"{where}: not a JSON object", number)
    try:
        return Event.from_record(record, line=number)
    except SessionLogError as exc:
        raise SessionLogError(f"{where}: {exc}", number) from exc
