"""Reading session logs back: ``events.jsonl`` and a whole session folder.

The reader is forgiving exactly where a crash can leave damage and strict elsewhere: an
incomplete **last** line (a process killed while writing it) is reported in
:attr:`EventLog.truncated_line` and skipped; a malformed line anywhere else means the file was
corrupted or edited and raises :class:`~woz_app.session.errors.SessionLogError` naming the line.
"""

from __future__ import annotations

import json
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from woz_app.session.errors import SessionFileError, SessionLogError
from woz_app.session.events import Event
from woz_app.session.metadata import read_session_json

__all__ = ["EventLog", "LoadedSession", "load_session", "read_events"]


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
    """

    folder: Path
    metadata: dict[str, Any]
    log: EventLog

    @property
    def events(self) -> Sequence[Event]:
        """Shorthand for ``log.events``."""
        return self.log.events


def read_events(path: Path) -> EventLog:
    """Read an ``events.jsonl`` file.

    Blank lines are ignored.  The last line may be incomplete (see the module docstring).

    Raises
    ------
    SessionFileError
        If the file cannot be read.
    SessionLogError
        If a line other than the last is not a valid event.
    """
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise SessionFileError(f"cannot read {path}: {exc.strerror or exc}", path) from exc
    raw_lines = data.split(b"\n")
    # A file that ends in "\n" splits into [..., b""]; anything else after the last newline is
    # a line whose write did not finish (or finished without the newline).
    tail = raw_lines.pop()
    events: list[Event] = []
    for number, raw in enumerate(raw_lines, start=1):
        if not raw.strip():
            continue
        events.append(_parse(raw, number, path))
    truncated: str | None = None
    if tail.strip():
        try:
            events.append(_parse(tail, len(raw_lines) + 1, path))
        except SessionLogError:
            truncated = tail.decode("utf-8", errors="replace")
    return EventLog(path=path, events=tuple(events), truncated_line=truncated)


def load_session(folder: Path) -> LoadedSession:
    """Read a session folder: ``session.json`` and ``events.jsonl``.

    Raises
    ------
    SessionFileError
        If either file is missing or unreadable.
    SessionLogError
        If the log is corrupt before its last line.
    """
    metadata = read_session_json(folder)
    return LoadedSession(folder=folder, metadata=metadata, log=read_events(folder / "events.jsonl"))


def _parse(raw: bytes, number: int, path: Path) -> Event:
    try:
        record = json.loads(raw)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise SessionLogError(f"{path}:{number}: not valid JSON: {exc}", number) from exc
    if not isinstance(record, dict):
        raise SessionLogError(f"{path}:{number}: not a JSON object", number)
    try:
        return Event.from_record(record, line=number)
    except SessionLogError as exc:
        raise SessionLogError(f"{path}:{number}: {exc}", number) from exc
