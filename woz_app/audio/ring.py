"""A preallocated record ring for handing numbers from the audio callback to its owner.

One writer (the audio callback) and one reader (the owner's thread) share a fixed
``(capacity, width)`` float64 array and two counters, without a lock:

::

    writer (callback)                         reader (owner)
    rows[written % capacity] = record         w = written          # read the counter first
    written += 1          # publish last      rows[read % capacity] … rows[(w - 1) % capacity]
                                              read = w

Why this is safe in CPython: every statement above runs under the GIL, so the reader sees
either the old counter or the new one, never half an update, and a row is always complete
before the counter that publishes it moves past it (the writer writes the row, *then* bumps the
counter).  The writer never waits: when the reader falls more than ``capacity - margin`` rows
behind, the oldest rows are overwritten and the reader skips them and counts them in
:attr:`RecordRing.lost` (``margin`` rows are left alone so a row being written is never read).

The writer allocates nothing but the transient Python floats any arithmetic makes; the reader
returns views and copies as it likes, because it is not on the audio thread.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

__all__ = ["RecordRing"]


class RecordRing:
    """A single-writer, single-reader ring of fixed-width float64 records.

    Parameters
    ----------
    capacity
        Rows kept (at least ``2 * margin``).
    width
        Numbers per record.
    margin
        Rows below the writer the reader never reads (default 4), so that a row the writer may
        be overwriting right now is skipped rather than read torn.
    """

    def __init__(self, capacity: int, width: int, *, margin: int = 4) -> None:
        if capacity < 2 * margin or width < 1:
            raise ValueError(f"ring of {capacity} x {width} with margin {margin}")
        self._rows = np.zeros((capacity, width), dtype=np.float64)
        self._capacity = capacity
        self._margin = margin
        self.written = 0
        """Records ever written (only the writer changes it)."""
        self._read = 0
        self.lost = 0
        """Records overwritten before the reader got to them."""

    @property
    def capacity(self) -> int:
        """Rows kept."""
        return self._capacity

    # ---------------------------------------------------------------- writer side
    def push5(self, a: float, b: float, c: float, d: float, e: float) -> None:
        """Write a record of five numbers (the ring must be at least five wide)."""
        row = self._rows[self.written % self._capacity]
        row[0] = a
        row[1] = b
        row[2] = c
        row[3] = d
        row[4] = e
        self.written += 1

    # ---------------------------------------------------------------- reader side
    def drain(self, upto: int | None = None) -> npt.NDArray[np.float64]:
        """Return a copy of the records not read yet (oldest first), up to record ``upto``.

        ``upto`` is a value of :attr:`written` read earlier (default: read it now); records
        written after it stay for the next call.  Records the writer has already overwritten
        are skipped and added to :attr:`lost`.
        """
        w = self.written if upto is None else upto
        oldest_safe = w - (self._capacity - self._margin)
        if self._read < oldest_safe:
            self.lost += oldest_safe - self._read
            self._read = oldest_safe
        if self._read >= w:
            return np.empty((0, self._rows.shape[1]), dtype=np.float64)
        idx = np.arange(self._read, w) % self._capacity
        self._read = w
        return self._rows[idx]  # fancy indexing copies
