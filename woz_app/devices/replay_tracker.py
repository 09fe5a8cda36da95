"""A tracker that replays the ``tracker.tsv`` of a recorded session.

``tracker.tsv`` (DESIGN §7) is tab-separated with a header; the columns ``t x y z`` are
required and ``qx qy qz qw`` optional (all four, each row's four cells either numbers or all
empty), any other column is ignored.  ``t`` is session seconds; positions are scene space
already, so replay takes no calibration.

Row ``t`` is delivered when the desk clock passes ``start_t + t`` (``start_t``: the desk time
at :meth:`~woz_app.devices.tracker_source.TrackerSource.start`, unless given), and stamped
with exactly that time, so a replay reproduces the recorded timing up to the frame loop's
own period.  After the last row the source stays quiet and goes stale, as the participant's
tracker did when the recording stopped.  Starting again replays from the beginning.

The file is read whole when the source is made, within the limit ``max_stream_mb`` and
confined to the session folder (:mod:`woz_app.safe_files`).  A row that is not numbers or
has the wrong number of cells counts as ``malformed``, a non-finite ``t`` as ``nan``,
a ``t`` beyond ``max_duration_s`` as ``out_of_range``; those are counted as soon as the
source is made.  The gate judges the rest at delivery (a ``nan`` position, rows out of
order or repeated).
"""

from __future__ import annotations

import io
import math
import threading
from array import array
from collections import Counter
from collections.abc import Callable
from pathlib import Path

from woz_app.devices.errors import DeviceError
from woz_app.devices.tracker_source import (
    DEFAULT_CAPACITY,
    DEFAULT_STALE_AFTER_S,
    DropReason,
    TrackerSource,
)
from woz_app.limits import current_limits
from woz_app.safe_files import decode_text, read_bytes

__all__ = ["TRACKER_FILE", "ReplayTracker", "TrackerFileError"]

TRACKER_FILE = "tracker.tsv"
"""The tracker stream's file name in a session folder."""
_POSITION = ("t", "x", "y", "z")
_QUAT = ("qx", "qy", "qz", "qw")
_WIDTH = 9  # t x y z qx qy qz qw has_q
_MAX_WAIT_S = 0.05  # longest sleep between checks of the clock (bounds stop's wait too)


class TrackerFileError(DeviceError, ValueError):
    """A ``tracker.tsv`` has no usable header; the message names the file."""


class ReplayTracker(TrackerSource):
    """Replay a session's ``tracker.tsv`` against the desk clock.

    Parameters
    ----------
    now
        The desk clock (s).
    session
        The session folder (holding ``tracker.tsv``).
    start_t
        Desk time of session time 0 (s); default: the desk time at ``start()``.
    capacity, stale_after_s
        As for :class:`~woz_app.devices.tracker_source.TrackerSource`.

    Raises
    ------
    InputFileError, OutsideFolderError, InputLimitError
        No ``tracker.tsv``, not a regular file, outside the session folder (a symlink out),
        larger than ``max_stream_mb``, not UTF-8.
    TrackerFileError
        An empty file, or a header without ``t``, ``x``, ``y``, ``z``, with a column twice,
        or with only some of ``qx qy qz qw``.
    """

    def __init__(
        self,
        now: Callable[[], float],
        session: Path | str,
        *,
        start_t: float | None = None,
        capacity: int = DEFAULT_CAPACITY,
        stale_after_s: float = DEFAULT_STALE_AFTER_S,
    ) -> None:
        folder = Path(session)
        super().__init__(f"replay {folder}", now, capacity=capacity, stale_after_s=stale_after_s)
        self.session = folder
        self.start_t = start_t
        self._rows, self.rows_total, dropped = _read(folder / TRACKER_FILE, folder)
        for reason, count in dropped.items():
            for _ in range(count):
                self._reject(reason)
        self._delivered = 0
        self._begin = 0.0

    @property
    def rows(self) -> int:
        """Rows that will be offered to the gate (readable ones)."""
        return len(self._rows) // _WIDTH

    @property
    def finished(self) -> bool:
        """Whether every row has been offered."""
        return self._delivered >= self.rows

    def _open(self) -> None:
        self._delivered = 0
        self._begin = self._now() if self.start_t is None else float(self.start_t)

    def _run(self, stop: threading.Event) -> None:
        rows, count, begin = self._rows, self.rows, self._begin
        while not stop.is_set():
            elapsed = self._now() - begin
            i = self._delivered
            while i < count and rows[i * _WIDTH] <= elapsed:
                base = i * _WIDTH
                t = rows[base]
                position = (rows[base + 1], rows[base + 2], rows[base + 3])
                q = (
                    (rows[base + 4], rows[base + 5], rows[base + 6], rows[base + 7])
                    if rows[base + 8]
                    else None
                )
                self._offer(position, q, t=begin + t)
                i += 1
            self._delivered = i
            if i >= count:
                stop.wait()
                return
            stop.wait(min(max(rows[i * _WIDTH] - elapsed, 0.0), _MAX_WAIT_S))


def _read(path: Path, folder: Path) -> tuple[array[float], int, dict[DropReason, int]]:
    """Parse ``path`` into flat rows of :data:`_WIDTH` doubles; also the drops by reason."""
    what = "tracker stream"
    text = decode_text(read_bytes(path, "max_stream_mb", folder=folder, what=what), path, what=what)
    lines = io.StringIO(text)
    header = lines.readline().rstrip("\r\n").split("\t")
    names = [name.strip() for name in header]
    if not any(names):
        raise TrackerFileError(f"{path}: empty; expected a header line 't x y z …'")
    missing = [n for n in _POSITION if n not in names]
    twice = sorted(n for n, count in Counter(names).items() if n and count > 1)
    quats = [n for n in _QUAT if n in names]
    if missing or twice or len(quats) not in (0, 4):
        problem = (
            f"no column {missing[0]}"
            if missing
            else f"column {twice[0][:20]!r} twice"
            if twice
            else "only some of qx qy qz qw"
        )
        raise TrackerFileError(
            f"{path}: line 1: {problem}; expected tab-separated t x y z [qx qy qz qw]"
        )
    width = len(names)
    index = [names.index(n) for n in (*_POSITION, *quats)]
    max_t = current_limits().max_duration_s
    rows: array[float] = array("d")
    dropped: dict[DropReason, int] = {}
    total = 0
    for line in lines:
        line = line.rstrip("\r\n")
        if not line.strip():
            continue
        total += 1
        cells = line.split("\t")
        row = _row(cells, width, index)
        if isinstance(row, DropReason):
            dropped[row] = dropped.get(row, 0) + 1
            continue
        if not math.isfinite(row[0]):
            dropped[DropReason.NAN] = dropped.get(DropReason.NAN, 0) + 1
            continue
        if abs(row[0]) > max_t:
            dropped[DropReason.OUT_OF_RANGE] = dropped.get(DropReason.OUT_OF_RANGE, 0) + 1
            continue
        rows.extend(row)
    return rows, total, dropped


def _row(cells: list[str], width: int, index: list[int]) -> tuple[float, ...] | DropReason:
    """One row as :data:`_WIDTH` numbers, or why it cannot be read."""
    if len(cells) != width:
        return DropReason.MALFORMED
    try:
        t, x, y, z = (float(cells[i]) for i in index[:4])
    except ValueError:
        return DropReason.MALFORMED
    quat_cells = [cells[i].strip() for i in index[4:]]
    if not quat_cells or not any(quat_cells):
        return (t, x, y, z, 0.0, 0.0, 0.0, 1.0, 0.0)
    try:
        qx, qy, qz, qw = (float(c) for c in quat_cells)
    except ValueError:
        return DropReason.MALFORMED
    return (t, x, y, z, qx, qy, qz, qw, 1.0)
