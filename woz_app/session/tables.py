r"""A session's events and streams as column tables (``dict[str, list]``), ready for pandas.

A *table* maps column names to equally long lists, in column order, so ``pandas.DataFrame(t)``
(or ``polars.DataFrame(t)``) takes it as it is; this module needs neither.

* :func:`event_table`: the events of one type, one row per event, columns ``t`` (session
  seconds) and ``source`` first, then one column per field seen in *any* event of that type
  (in the order first seen), ``None`` where an event lacks the field.  Values stay as logged
  (a list stays a list); with ``flat=True`` a field holding short numeric lists becomes one
  column per component (``root`` → ``root_x``, ``root_y``, ``root_z``; see :func:`flatten`).
* :func:`character_state_table`: the ``character_state`` events flattened, the continuous
  stream of the character (``t``, ``root_x`` … ``gaze_z``).
* :func:`parse_stream`: a high-rate stream file (``tracker.tsv``, ``mic.tsv``, ``frames.tsv``:
  header line, tab-separated rows, :mod:`woz_app.session.stream_file`) as a table: numbers
  as ``int``/``float`` (``nan``/``inf`` as floats), empty cells as ``None``, other text as
  ``str``.  A last line without its newline (the writer ends every row with one, so a crash
  cut it) is skipped and reported; a line with the wrong number of cells raises
  :class:`~woz_app.session.errors.SessionFileError` naming the file and line.

>>> from woz_app.session.events import Event, Source
>>> evs = [Event(1.0, "blink", Source.AUTO, {"double": False}),
...        Event(2.5, "blink", Source.AUTO, {"cause": "gaze_shift"})]
>>> event_table(evs, "blink")  # doctest: +NORMALIZE_WHITESPACE
{'t': [1.0, 2.5], 'source': ['auto', 'auto'], 'double': [False, None],
 'cause': [None, 'gaze_shift']}
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Final, TypeAlias

from woz_app.session.errors import SessionFileError
from woz_app.session.events import Event, JsonValue

__all__ = [
    "STREAM_FILES",
    "Cell",
    "ParsedStream",
    "Table",
    "character_state_table",
    "event_table",
    "flatten",
    "parse_stream",
    "table_length",
]

Cell: TypeAlias = JsonValue
"""One value of a table: what JSON can hold (stream cells are ``int``, ``float``, ``str`` or
``None``)."""

Table: TypeAlias = dict[str, list[Cell]]
"""Columns by name, all of one length, in column order."""

STREAM_FILES: Final = ("tracker", "mic", "frames")
"""The high-rate stream files a session folder may hold, as ``<name>.tsv`` (DESIGN §7)."""

_AXES: Final = ("x", "y", "z", "w")


def table_length(table: Mapping[str, Sequence[Cell]]) -> int:
    """Return the number of rows of ``table`` (0 for a table without columns)."""
    return len(next(iter(table.values()))) if table else 0


def event_table(events: Iterable[Event], kind: str, *, flat: bool = False) -> Table:
    """Return the events of type ``kind`` as a table (see the module docstring).

    Parameters
    ----------
    events
        Events in log order; other types are skipped.
    kind
        The event type, e.g. ``"utterance_start"``.
    flat
        Split short numeric list fields into one column per component (:func:`flatten`).

    Returns
    -------
    Table
        ``t``, ``source``, then the fields; no rows (but ``t`` and ``source``) when there is
        no event of that type.
    """
    rows = [e for e in events if e.type == kind]
    names: dict[str, None] = {}
    for e in rows:
        names.update(dict.fromkeys(e.fields))
    table: Table = {
        "t": [float(e.t) for e in rows],
        "source": [e.source.value for e in rows],
    }
    for name in names:
        table[_free_name(name, table)] = [e.fields.get(name) for e in rows]
    return flatten(table) if flat else table


def _free_name(name: str, taken: Mapping[str, object]) -> str:
    """``name``, or ``name_field``, ``name_field2`` … when a column of that name exists."""
    if name not in taken:
        return name
    candidate = f"{name}_field"
    k = 2
    while candidate in taken:
        candidate = f"{name}_field{k}"
        k += 1
    return candidate


def _is_number(value: Cell) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def flatten(table: Mapping[str, Sequence[Cell]]) -> Table:
    """Split the columns that hold short numeric lists into one column per component.

    A column is split when every non-``None`` value is a list of at most 4 numbers (vectors
    such as ``root``, quaternions): components are named ``<name>_x``, ``_y``, ``_z``, ``_w``;
    a shorter list (or a missing value) gives ``None`` in the components it lacks.  Any other
    column (text, mixed values, longer lists, objects) is kept as it is.  A component name
    that is already a column gets a ``_field`` suffix.

    >>> flatten({"t": [0.0, 0.1], "root": [[1.0, 0.0, 2.0], None]})
    {'t': [0.0, 0.1], 'root_x': [1.0, None], 'root_y': [0.0, None], 'root_z': [2.0, None]}
    """
    out: Table = {}
    for name, column in table.items():
        width = _vector_width(column)
        if width == 0:
            out[_free_name(name, out)] = list(column)
            continue
        for k in range(width):
            values: list[Cell] = []
            for value in column:
                values.append(value[k] if isinstance(value, list) and k < len(value) else None)
            out[_free_name(f"{name}_{_AXES[k]}", {**table, **out})] = values
    return out


def _vector_width(column: Sequence[Cell]) -> int:
    """Return the widest list of a vector column, or 0 when the column is not a vector column."""
    width = 0
    for value in column:
        if value is None:
            continue
        if not isinstance(value, list) or not 1 <= len(value) <= len(_AXES):
            return 0
        if not all(_is_number(v) for v in value):
            return 0
        width = max(width, len(value))
    return width


def character_state_table(events: Iterable[Event]) -> Table:
    """Return the ``character_state`` events as the character's continuous stream.

    Columns ``t``, ``root_x``, ``root_y``, ``root_z`` (m), ``heading_deg``, ``facing_x`` …
    ``gaze_z`` (unit vectors), then any further fields, flattened; ``source`` is dropped
    (always ``auto``).  Empty columns when the log holds no ``character_state``.
    """
    table = event_table(events, "character_state", flat=True)
    del table["source"]
    order = ["t", "root_x", "root_y", "root_z", "heading_deg"]
    order += [f"{n}_{a}" for n in ("facing", "gaze") for a in _AXES[:3]]
    rows = len(table["t"])
    first = {k: table.get(k, [None] * rows) for k in order}
    return {**first, **{k: v for k, v in table.items() if k not in first}}


@dataclass(frozen=True, slots=True)
class ParsedStream:
    """A stream file read back.

    Attributes
    ----------
    path
        The file.
    table
        Its columns (header order).
    truncated_line
        The 1-based number of an incomplete last line that was skipped, or ``None``.
    """

    path: Path
    table: Table
    truncated_line: int | None = None


def _parse_cell(text: str) -> Cell:
    if not text:
        return None
    if not text.isascii():
        return text
    try:
        value = float(text)
    except ValueError:
        return text
    if "_" in text or text[0].isspace() or text[-1].isspace():
        return text  # float() reads "1_000" and " 5"; the writer writes neither
    if text.isdigit() or (text[0] in "+-" and text[1:].isdigit()):
        return int(text)
    return value


def parse_stream(text: str, path: Path) -> ParsedStream:
    """Parse the text of a stream file (see the module docstring).

    Raises
    ------
    SessionFileError
        If the header is missing or has empty or repeated names, or a line other than the
        last has a different number of cells than the header.
    """
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines.pop()
        complete = True
    else:
        complete = False  # no newline after the last line: it may have been cut
    if not lines or not lines[0].strip():
        raise SessionFileError(f"{path}:1: the stream file has no header line", path)
    header = lines[0].rstrip("\r").split("\t")
    if any(not name for name in header) or len(set(header)) != len(header):
        raise SessionFileError(
            f"{path}:1: the header must name each column once (empty or repeated names)", path
        )
    columns: list[list[Cell]] = [[] for _ in header]
    truncated: int | None = None
    if not complete and len(lines) > 1:
        truncated = len(lines)  # the writer ends every row with a newline: this one was cut
        lines.pop()
    for index in range(1, len(lines)):
        line = lines[index].rstrip("\r")
        if not line:
            continue
        count = line.count("\t") + 1  # counted before splitting: no list for a wild line
        if count != len(header):
            raise SessionFileError(
                f"{path}:{index + 1}: {count} cells where the header names {len(header)}",
                path,
            )
        cells = line.split("\t")
        for column, cell in zip(columns, cells, strict=True):
            column.append(_parse_cell(cell))
    table: Table = dict(zip(header, columns, strict=True))
    return ParsedStream(path=path, table=table, truncated_line=truncated)
