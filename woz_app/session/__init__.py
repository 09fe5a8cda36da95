"""The session log (DESIGN §7): clock, events, folder, writer thread and reader.

A session is a folder ``sessions/<YYYYmmdd-HHMMSS>_<participant>/`` holding ``session.json``
(who, what, which files, the clock's epoch) and ``events.jsonl`` (one event a line, ``t`` in
seconds since session start).  :func:`load_session` reads one back, with its events and
streams as tables (:mod:`~woz_app.session.tables`); :mod:`~woz_app.session.pairing` turns
paired events into intervals and :mod:`~woz_app.session.export` writes BIDS or CSV files.
This package is pure: the only clock it can read is the injected one inside
:class:`SessionClock`, and it imports no Qt, GL or audio.

>>> from woz_app.session import marker, Source
>>> e = marker(2.0, "note")
>>> (e.t, e.type, e.source is Source.OPERATOR, e.fields["text"])
(2.0, 'marker', True, 'note')
"""

from __future__ import annotations

from woz_app.session.cells import bids_label
from woz_app.session.clock import Clock, ClockEpoch, ManualClock, SessionClock
from woz_app.session.encode import EncodedEvent, encode_event
from woz_app.session.errors import (
    SessionError,
    SessionFileError,
    SessionLogError,
    SessionStateError,
)
from woz_app.session.events import (
    EVENT_TYPES,
    Event,
    JsonValue,
    Source,
    error,
    marker,
    parameter,
    session_end,
    session_start,
    warning,
)
from woz_app.session.export import ExportResult, export_bids, export_csv
from woz_app.session.folder import create_session_folder, sanitise_participant, session_folder_name
from woz_app.session.metadata import (
    FileRef,
    SessionMetadata,
    file_sha256,
    read_session_json,
    write_session_json,
)
from woz_app.session.pairing import Interval, pair_events
from woz_app.session.reader import (
    FALLBACK_FILE,
    EventLog,
    LoadedSession,
    load_session,
    read_events,
    read_stream,
)
from woz_app.session.session import EVENTS_FILE, SESSION_FILE, Session
from woz_app.session.tables import STREAM_FILES, Table, character_state_table, event_table
from woz_app.session.writer import EventLogWriter, LogStatus

__all__ = [
    "EVENTS_FILE",
    "EVENT_TYPES",
    "FALLBACK_FILE",
    "SESSION_FILE",
    "STREAM_FILES",
    "Clock",
    "ClockEpoch",
    "EncodedEvent",
    "Event",
    "EventLog",
    "EventLogWriter",
    "ExportResult",
    "FileRef",
    "Interval",
    "JsonValue",
    "LoadedSession",
    "LogStatus",
    "ManualClock",
    "Session",
    "SessionClock",
    "SessionError",
    "SessionFileError",
    "SessionLogError",
    "SessionMetadata",
    "SessionStateError",
    "Source",
    "Table",
    "bids_label",
    "character_state_table",
    "create_session_folder",
    "encode_event",
    "error",
    "event_table",
    "export_bids",
    "export_csv",
    "file_sha256",
    "load_session",
    "marker",
    "pair_events",
    "parameter",
    "read_events",
    "read_session_json",
    "read_stream",
    "sanitise_participant",
    "session_end",
    "session_folder_name",
    "session_start",
    "warning",
    "write_session_json",
]
