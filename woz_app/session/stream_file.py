r"""High-rate input streams of a session as tab-separated files (``tracker.tsv``, ``mic.tsv``).

DESIGN §7 keeps high-rate streams out of ``events.jsonl``.  A :class:`StreamFile` writes one
header line (the column names) and one line per row; ``t`` (session seconds) is the first
column by convention.  Rows are buffered and reach the disk at :meth:`StreamFile.flush` (the
owner calls it about twice a second) and at :meth:`StreamFile.close`, so a crash loses at most
the rows since the last flush.  Numbers are written with ``repr`` precision (floats round-trip
exactly), non-finite numbers as ``nan``/``inf``, text with tabs and newlines replaced by spaces.

A write that fails (disk full, folder removed) never raises into the caller: the stream stops,
:attr:`StreamFile.failure` says why and :attr:`StreamFile.rows_lost` counts what was not
written, so the session records an incomplete stream instead of stopping.

>>> import tempfile, pathlib
>>> with tempfile.TemporaryDirectory() as d:
...     s = StreamFile.create(pathlib.Path(d) / "tracker.tsv", ("t", "x", "y", "z"))
...     s.write((0.5, 1.0, 1.6, 2.0))
...     s.close()
...     (pathlib.Path(d) / "tracker.tsv").read_text().splitlines()
['t\tx\ty\tz', '0.5\t1.0\t1.6\t2.0']
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import IO

from woz_app.session.errors import SessionFileError

__all__ = ["StreamCell", "StreamFile"]

StreamCell = float | int | str | bool | None
"""One value of a row (``None`` is written as an empty cell)."""


def _cell(value: StreamCell) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    return str(value).replace("\t", " ").replace("\n", " ").replace("\r", " ")


class StreamFile:
    """One open stream file (use :meth:`create`).

    Attributes
    ----------
    path
        The file.
    columns
        The column names of the header.
    rows_written
        Rows handed to the file so far (buffered or flushed).
    rows_lost
        Rows not written because the stream failed.
    failure
        Why the stream stopped (one line), or ``None``.
    """

    def __init__(self, path: Path, columns: tuple[str, ...], handle: IO[str]) -> None:
        self.path = path
        self.columns = columns
        self._handle: IO[str] | None = handle
        self.rows_written = 0
        self.rows_lost = 0
        self.failure: str | None = None

    @classmethod
    def create(cls, path: Path, columns: Sequence[str]) -> StreamFile:
        """Create ``path`` (which must not exist) and write the header.

        Raises
        ------
        SessionFileError
            If the file exists or cannot be created, or a column name is empty or holds a tab
            or newline.
        """
        names = tuple(columns)
        if not names or any(not c or any(ch in c for ch in "\t\r\n") for c in names):
            raise SessionFileError(f"{path}: invalid stream columns {names!r}")
        try:
            handle = path.open("x", encoding="utf-8", newline="\n")
            handle.write("\t".join(names) + "\n")
        except OSError as exc:
            raise SessionFileError(f"{path}: cannot create the stream file ({exc})") from exc
        return cls(path, names, handle)

    @property
    def closed(self) -> bool:
        """Whether the stream is closed (or failed)."""
        return self._handle is None

    def write(self, row: Sequence[StreamCell]) -> None:
        """Append one row (as many cells as columns; a wrong count is a programming error).

        Raises
        ------
        ValueError
            If the row has the wrong number of cells.
        """
        if len(row) != len(self.columns):
            raise ValueError(
                f"{self.path.name}: a row needs {len(self.columns)} cells, got {len(row)}"
            )
        if self._handle is None:
            self.rows_lost += 1
            return
        try:
            self._handle.write("\t".join(_cell(v) for v in row) + "\n")
        except OSError as exc:
            self._fail(exc)
            self.rows_lost += 1
            return
        self.rows_written += 1

    def flush(self) -> None:
        """Hand the buffered rows to the operating system."""
        if self._handle is None:
            return
        try:
            self._handle.flush()
        except OSError as exc:
            self._fail(exc)

    def close(self) -> None:
        """Flush and close (idempotent)."""
        handle, self._handle = self._handle, None
        if handle is None:
            return
        try:
            handle.close()
        except OSError as exc:
            self.failure = self.failure or f"{self.path}: {exc}"

    def _fail(self, exc: OSError) -> None:
        self.failure = f"{self.path}: {exc}"
        handle, self._handle = self._handle, None
        if handle is not None:
            try:
                handle.close()
            except OSError:
                pass  # already failing; the first failure is the one reported
