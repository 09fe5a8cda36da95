r"""Export a session folder as BIDS events and physio files, or as tidy CSV tables.

Both exports write into a new folder and never into one that holds anything, nor into the
session folder (a record, never written to) or through a symbolic link: the files are
written into a hidden temporary folder beside it, which is then renamed into place, so the
output is either complete or absent.

**BIDS** (:func:`export_bids`; BIDS 1.9, datatype ``beh``, task ``woz``)::

    DIR/dataset_description.json  README  participants.tsv  participants.json
    DIR/sub-<label>/beh/sub-<label>_task-woz_events.tsv       (+ _events.json sidecar)
    DIR/sub-<label>/beh/sub-<label>_task-woz_recording-<stream>_physio.tsv.gz  (+ .json)

``<label>`` is the session's participant reduced to the letters and digits BIDS allows
(:func:`bids_label`).  ``_events.tsv`` holds one row per interval or point event of
:func:`woz_app.session.pairing.pair_events`: ``onset``, ``duration`` (s), ``trial_type``,
``source``, ``ended_by``, then every field of the events (the union, in the order first seen);
rows sorted by onset; ``n/a`` where a row has no value.  Cells: numbers as Python's shortest
round-trip form (``repr``: no digit lost), ``true``/``false``, text with ``\`` ``\t`` ``\n``
``\r`` and other control characters escaped as ``\\``, ``\t``, ``\n``, ``\r``, ``\uXXXX`` (so a
cell never holds a tab or a line break), lists and objects as compact JSON (escaped the same
way), an empty text as ``n/a``; tab-separated, LF line ends, UTF-8
(:mod:`woz_app.session.cells`).  The sidecar describes every column (``LongName``,
``Description``, ``Units`` where known, ``Levels`` of ``trial_type`` and ``source``;
:mod:`woz_app.session.sidecars`).

The continuous streams are BIDS physio files: gzip-compressed TSV without a header row, the
columns named in the sidecar's ``Columns``, with ``SamplingFrequency`` (Hz; the median rate:
``tracker`` and ``mic`` samples are stamped on arrival and are not strictly regular, so the
first column ``t`` gives every sample's own session time) and ``StartTime`` (s, the first
sample's ``t``; the events' onsets count from the same session start).  A stream without a
time column or with fewer than two sample times has no sampling frequency and is left out
(with a note; the CSV export has it).  Streams:
``tracker`` (``tracker.tsv``), ``mic`` (``mic.tsv``), ``frames`` (``frames.tsv``, when the
session has one) and ``character`` (the ``character_state`` events: root, heading, facing,
gaze at 10 Hz).  A stream without rows is not written.

**CSV** (:func:`export_csv`): one table per event type ``events_<type>.csv`` (columns of
:func:`woz_app.session.tables.event_table`, vectors split into ``_x``/``_y``/``_z``), one per
interval type ``intervals_<trial_type>.csv`` (the paired rows of the BIDS events), one per
stream ``stream_<name>.csv``; each with a header row, RFC 4180 quoting (the :mod:`csv`
module's ``excel`` dialect with LF line ends), UTF-8; an empty cell where a value is missing,
numbers as in the TSV, lists and objects as JSON.
"""

from __future__ import annotations

import csv
import gzip
import io
import itertools
import json
import os
import secrets
import shutil
import statistics
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Final

from woz_app.session.cells import (
    bids_label,
    column_name,
    csv_cell,
    escape_text,
    tsv_cell,
    unique_name,
)
from woz_app.session.errors import SessionFileError
from woz_app.session.events import JsonValue
from woz_app.session.pairing import STREAM_EVENT_TYPES, Interval, pair_events
from woz_app.session.reader import LoadedSession
from woz_app.session.sidecars import events_sidecar, physio_sidecar
from woz_app.session.tables import Cell, Table, table_length

__all__ = ["BIDS_VERSION", "ExportResult", "events_rows", "export_bids", "export_csv"]

BIDS_VERSION: Final = "1.9.0"
"""The BIDS version the export follows."""

TASK: Final = "woz"
"""The BIDS task label of every export."""


@dataclass(frozen=True, slots=True)
class ExportResult:
    """What an export wrote.

    Attributes
    ----------
    folder
        The output folder.
    files
        The files written, relative to ``folder`` (POSIX separators), sorted.
    notes
        One-line remarks for the user (an incomplete log, a skipped cut-off line).
    """

    folder: Path
    files: tuple[str, ...]
    notes: tuple[str, ...] = ()


# ------------------------------------------------------------------------------ events


_FIXED: Final = ("onset", "duration", "trial_type", "source", "ended_by")


def events_rows(intervals: Sequence[Interval]) -> tuple[list[str], list[str], list[list[Cell]]]:
    """Return the columns, their source field names and the rows of the events table.

    The first five columns are :data:`_FIXED`; every further column is one event field (the
    union over ``intervals``, in the order first seen), renamed when its name clashes with a
    fixed column or holds characters a header may not.  ``fields[k]`` is the field of
    column ``k`` (``""`` for the fixed ones).
    """
    taken: set[str] = set(_FIXED)
    columns = list(_FIXED)
    fields = [""] * len(_FIXED)
    index: dict[str, int] = {}
    for row in intervals:
        for name in row.fields:
            if name not in index:
                index[name] = len(columns)
                columns.append(unique_name(column_name(name), taken))
                fields.append(name)
    rows: list[list[Cell]] = []
    for row in intervals:
        cells: list[Cell] = [None] * len(columns)
        cells[:5] = [row.onset, row.duration, row.trial_type, row.source.value, row.ended_by]
        for name, value in row.fields.items():
            cells[index[name]] = value
        rows.append(cells)
    return columns, fields, rows


# ------------------------------------------------------------------------------ streams


def _streams(session: LoadedSession, notes: list[str]) -> list[tuple[str, Table]]:
    """Return the session's non-empty streams, ``(name, table)``, character last.

    Each stream file is read once; a cut-off last line skipped is added to ``notes``.
    """
    out: list[tuple[str, Table]] = []
    for name in session.streams:
        if name == "character_state":
            continue
        parsed = session.stream(name)
        if parsed.truncated_line is not None:
            notes.append(f"{parsed.path}:{parsed.truncated_line}: a cut-off last line skipped")
        if table_length(parsed.table):
            out.append((name, parsed.table))
    character = session.stream_table("character_state")
    if table_length(character):
        out.append(("character", character))
    return out


def _sampling_hz(times: Sequence[Cell]) -> float | None:
    values = [float(t) for t in times if isinstance(t, int | float) and not isinstance(t, bool)]
    steps = [b - a for a, b in itertools.pairwise(values) if b > a]
    if not steps:
        return None
    return round(1.0 / statistics.median(steps), 6)


def _time_column(table: Table) -> str | None:
    """Return the column that holds the session time of each row, or ``None``.

    ``t`` when there is one, else the first column named ``time`` or with a ``t`` word in
    its name (``t_swap``, ``swap_t``).
    """
    if "t" in table:
        return "t"
    return next((c for c in table if c == "time" or "t" in c.split("_")), None)


def _physio_plan(
    streams: Sequence[tuple[str, Table]], notes: list[str]
) -> list[tuple[str, Table, str, float]]:
    """Return the streams a physio file can be written for: name, table, time column, rate.

    A stream without a time column, or with fewer than two distinct times, has no sampling
    frequency and is left out with a note.
    """
    plan: list[tuple[str, Table, str, float]] = []
    for name, table in streams:
        column = _time_column(table)
        rate = _sampling_hz(table[column]) if column is not None else None
        if column is None or rate is None:
            notes.append(
                f"the {name} stream is not in the BIDS export: it has no time column or fewer "
                "than two sample times (the CSV export has it)"
            )
            continue
        plan.append((name, table, column, rate))
    return plan


def _stream_rows(table: Table) -> Iterable[list[Cell]]:
    return (list(row) for row in zip(*table.values(), strict=True))


# ------------------------------------------------------------------------------ writing


def _write_json(path: Path, data: Mapping[str, JsonValue]) -> None:
    text = json.dumps(data, indent=2, ensure_ascii=False, allow_nan=False) + "\n"
    path.write_text(text, encoding="utf-8", newline="\n")


def _tsv(header: Sequence[str] | None, rows: Iterable[Sequence[Cell]]) -> str:
    lines = [] if header is None else ["\t".join(header)]
    lines += ["\t".join(tsv_cell(v) for v in row) for row in rows]
    return "".join(line + "\n" for line in lines)


def _prepare(out: Path, session: Path) -> Path:
    """Check ``out`` may be written and return a new hidden temporary folder beside it."""
    if out.is_symlink():
        raise SessionFileError(f"{out}: the output is a symbolic link; give a new folder", out)
    if out.exists() and not out.is_dir():
        raise SessionFileError(f"{out}: the output exists and is not a folder", out)
    if out.resolve().is_relative_to(session.resolve()):
        raise SessionFileError(
            f"{out}: the output lies inside the session folder {session}, which is a record "
            "never written to; choose a folder outside it",
            out,
        )
    try:
        occupied = out.is_dir() and any(out.iterdir())
    except OSError as exc:
        raise SessionFileError(f"{out}: cannot read the output folder ({exc})", out) from exc
    if occupied:
        raise SessionFileError(
            f"{out}: the output folder exists and is not empty; export never overwrites, "
            "choose a new folder",
            out,
        )
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        while True:
            tmp = out.parent / f".{out.name}.{secrets.token_hex(4)}.partial"
            try:
                tmp.mkdir()  # with the umask's permissions, as the final folder should have
            except FileExistsError:
                continue
            return tmp
    except OSError as exc:
        raise SessionFileError(f"{out}: cannot create the output folder ({exc})", out) from exc


def _commit(tmp: Path, out: Path, write: Callable[[Path], list[str]]) -> list[str]:
    """Run ``write(tmp)``, then rename ``tmp`` to ``out``; remove ``tmp`` on any failure."""
    try:
        files = write(tmp)
        os.replace(tmp, out)  # succeeds onto a missing or empty folder only
    except BaseException as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        if isinstance(exc, OSError) and not isinstance(exc, SessionFileError):
            raise SessionFileError(f"{out}: cannot write the export ({exc})", out) from exc
        raise
    return files


def _notes(session: LoadedSession) -> list[str]:
    notes: list[str] = []
    if session.log.truncated:
        notes.append(f"{session.log.path}: an incomplete last line was skipped")
    if session.fallback is not None:
        notes.append(f"{session.fallback.path}: its events are included")
    if not session.log_complete:
        notes.append(f"{session.folder}: the log is not complete (the session did not close)")
    return notes


def _readme(session: LoadedSession, label: str) -> str:
    meta = session.metadata
    lines = [
        f"Wizard-of-Oz session {escape_text(session.folder.name)}, recorded with woz-app "
        f"{escape_text(str(meta.get('app_version') or '(version unknown)'))} and exported by "
        "`woz-app export --bids`.",
        "",
        f"Subject sub-{label} (participant ID as entered: see participants.tsv), condition "
        f"{escape_text(str(meta.get('condition', 'n/a')))}, task woz.",
        "sub-*/beh/*_events.tsv: the session's events, with onsets and durations in seconds "
        "since the session started (paired events such as an utterance's start and end "
        "give one row with a duration); its _events.json describes every column.",
        "sub-*/beh/*_physio.tsv.gz: the continuous streams (participant tracker, microphone "
        "levels and speaking detector, the character's position, heading and gaze), each "
        "with a json sidecar naming its columns.",
        "The original session folder (session.json, events.jsonl) is the complete record.",
    ]
    return "\n".join(lines) + "\n"


def export_bids(session: LoadedSession, out: Path | str) -> ExportResult:
    """Write ``session`` as a BIDS dataset into the new or empty folder ``out``.

    Raises
    ------
    SessionFileError
        If ``out`` exists and is not an empty folder, cannot be written, or a stream file of
        the session is unreadable or malformed.
    """
    out = Path(out)
    meta = session.metadata
    participant = str(meta.get("participant") or session.folder.name.partition("_")[2] or "")
    label = bids_label(participant)
    intervals = pair_events(session.all_events)
    columns, fields, rows = events_rows(intervals)
    notes = _notes(session)
    physio = _physio_plan(_streams(session, notes), notes)  # read first: fails early
    tmp = _prepare(out, session.folder)

    def write(root: Path) -> list[str]:
        beh = root / f"sub-{label}" / "beh"
        beh.mkdir(parents=True)
        stem = f"sub-{label}_task-{TASK}"
        files: list[str] = []

        def put_text(rel: str, text: str) -> None:
            (root / rel).write_text(text, encoding="utf-8", newline="\n")
            files.append(rel)

        def put_json(rel: str, data: Mapping[str, JsonValue]) -> None:
            _write_json(root / rel, data)
            files.append(rel)

        put_json(
            "dataset_description.json",
            {
                "Name": f"woz-app session {session.folder.name}",
                "BIDSVersion": BIDS_VERSION,
                "DatasetType": "raw",
                "GeneratedBy": [
                    {
                        "Name": "woz-app export",
                        "Version": str(meta.get("app_version", "unknown")),
                        "Description": "Wizard-of-Oz session log exported as BIDS events",
                    }
                ],
            },
        )
        put_text("README", _readme(session, label))
        put_text(
            "participants.tsv",
            _tsv(
                ["participant_id", "woz_participant", "condition"],
                [[f"sub-{label}", participant, meta.get("condition")]],
            ),
        )
        put_json(
            "participants.json",
            {
                "participant_id": {"Description": "BIDS label of the participant."},
                "woz_participant": {"Description": "The participant ID as entered at the desk."},
                "condition": {"Description": "The session's condition."},
            },
        )
        rel = f"sub-{label}/beh/{stem}"
        put_text(f"{rel}_events.tsv", _tsv(columns, rows))
        put_json(f"{rel}_events.json", events_sidecar(columns, fields, rows, len(_FIXED)))
        for name, table, column, rate in physio:
            body = _tsv(None, _stream_rows(table)).encode("utf-8")
            target = f"{rel}_recording-{name}_physio"
            with gzip.GzipFile(root / f"{target}.tsv.gz", "wb", compresslevel=6, mtime=0) as fh:
                fh.write(body)
            files.append(f"{target}.tsv.gz")
            put_json(f"{target}.json", physio_sidecar(name, table, column, rate))
        return files

    files = _commit(tmp, out, write)
    return ExportResult(out, tuple(sorted(files)), tuple(notes))


def _csv_text(header: Sequence[str], rows: Iterable[Sequence[Cell]]) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    for row in rows:
        writer.writerow([csv_cell(v) for v in row])
    return buffer.getvalue()


def export_csv(session: LoadedSession, out: Path | str) -> ExportResult:
    """Write ``session`` as tidy CSV tables into the new or empty folder ``out``.

    Raises
    ------
    SessionFileError
        As :func:`export_bids`.
    """
    out = Path(out)
    events = session.all_events
    kinds = [k for k in session.kinds if k not in STREAM_EVENT_TYPES]
    intervals = pair_events(events)
    paired = [i for i in intervals if i.ended_by is not None]
    notes = _notes(session)
    streams = _streams(session, notes)
    tmp = _prepare(out, session.folder)

    def write(root: Path) -> list[str]:
        files: list[str] = []
        taken: set[str] = set()

        def put(stem: str, header: Sequence[str], rows: Iterable[Sequence[Cell]]) -> None:
            name = unique_name(stem, taken) + ".csv"
            (root / name).write_text(_csv_text(header, rows), encoding="utf-8", newline="")
            files.append(name)

        for kind in kinds:
            table = session.table(kind, flat=True)
            put(f"events_{kind}", list(table), _stream_rows(table))
        for trial_type in dict.fromkeys(i.trial_type for i in paired):
            columns, _, rows = events_rows([i for i in paired if i.trial_type == trial_type])
            put(f"intervals_{trial_type}", columns, rows)
        for name, table in streams:
            put(f"stream_{name}", list(table), _stream_rows(table))
        return files

    files = _commit(tmp, out, write)
    return ExportResult(out, tuple(sorted(files)), tuple(notes))
