"""The event log writer: a thread that appends JSON lines from a queue, flushing each line.

The caller (the Qt main thread in live use) encodes an event to one line of JSON — so a bad
event fails at the call site, not later — and puts it on an unbounded queue; the writer thread
takes lines off and writes and flushes each one, so a crash or ``kill -9`` loses at most the
line being written (DESIGN §7).  ``fsync=True`` also survives a power cut, at a cost per line.

A failure on the writer thread (disk full, file removed …) is never swallowed: it is kept in
:attr:`EventLogWriter.failure`, logged, and re-raised as
:class:`~woz_app.session.errors.SessionFileError` by :meth:`EventLogWriter.check` and by the
next :meth:`~EventLogWriter.write`, which the main loop calls anyway.

::

    main thread           queue            writer thread          events.jsonl
    write(e) --line-->  [l1 l2 …]  --get-->  write + flush  ---->  l1 l2 … (one a line)
    close()  --STOP-->                       drain, close, exit
"""

from __future__ import annotations

import logging
import os
import queue
import threading
from pathlib import Path
from typing import Final, TextIO

from woz_app.session.errors import SessionFileError, SessionStateError
from woz_app.session.events import Event

__all__ = ["EventLogWriter"]

_log = logging.getLogger(__name__)

_STOP: Final = object()


class EventLogWriter:
    """Append events to a JSON-lines file from a dedicated thread.

    Parameters
    ----------
    path
        The log file; created if missing, appended to if present.  It is opened by
        :meth:`start` on the calling thread, so an unwritable path fails there.
    fsync
        Also ``os.fsync`` after every line (default ``False``: flush to the OS only).

    Notes
    -----
    Use as a context manager or call :meth:`start` and :meth:`close`.  After :meth:`close`,
    every event written before it is on disk.
    """

    def __init__(self, path: Path, *, fsync: bool = False) -> None:
        self.path = path
        self._fsync = fsync
        self._queue: queue.SimpleQueue[object] = queue.SimpleQueue()
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._failure: BaseException | None = None
        self._closed = False
        self._lines_written = 0
        self._lines_dropped = 0

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> EventLogWriter:
        """Open the file and start the thread; return ``self``.

        Raises
        ------
        SessionFileError
            If the file cannot be opened for appending.
        """
        if self._thread is not None:
            raise SessionStateError("the event log writer is already started")
        try:
            fh = self.path.open("a", encoding="utf-8", newline="\n")
        except OSError as exc:
            raise SessionFileError(
                f"cannot open the event log {self.path}: {exc.strerror or exc}", self.path
            ) from exc
        self._thread = threading.Thread(
            target=self._run, args=(fh,), name=f"event-log:{self.path.parent.name}", daemon=True
        )
        self._thread.start()
        return self

    def close(self, timeout_s: float = 5.0) -> None:
        """Write everything queued, close the file and join the thread.

        Raises
        ------
        SessionFileError
            If the writer failed at any time (the lines from then on are lost), or the thread
            did not finish within ``timeout_s``.
        """
        if self._closed:
            return
        self._closed = True
        if self._thread is not None:
            self._queue.put(_STOP)
            self._thread.join(timeout_s)
            if self._thread.is_alive():
                self._stop.set()
                raise SessionFileError(
                    f"the event log writer did not finish within {timeout_s} s", self.path
                )
        self.check()

    def __enter__(self) -> EventLogWriter:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ writing
    def write(self, event: Event) -> None:
        """Queue one event for writing (returns at once; encoding happens here).

        Raises
        ------
        SessionLogError
            If the event cannot be encoded as JSON.
        SessionStateError
            If the writer is not started or already closed.
        SessionFileError
            If the writer thread has failed; the event is not written.
        """
        line = event.to_json_line()
        if self._thread is None or self._closed:
            raise SessionStateError("the event log writer is not running")
        if self._failure is not None:
            self._lines_dropped += 1
            self.check()
        self._queue.put(line + "\n")

    def check(self) -> None:
        """Raise :class:`SessionFileError` if the writer thread has failed; else do nothing."""
        failure = self._failure
        if failure is not None:
            raise SessionFileError(
                f"writing the event log {self.path} failed: {failure}", self.path
            ) from failure

    @property
    def failure(self) -> BaseException | None:
        """The exception that stopped the writer thread, or ``None``."""
        return self._failure

    @property
    def running(self) -> bool:
        """Whether the thread is alive."""
        return self._thread is not None and self._thread.is_alive()

    @property
    def lines_written(self) -> int:
        """Number of lines written and flushed so far (read from any thread; approximate)."""
        return self._lines_written

    # ------------------------------------------------------------------ thread
    def _run(self, fh: TextIO) -> None:
        try:
            while not self._stop.is_set():
                item = self._queue.get()
                if item is _STOP:
                    break
                assert isinstance(item, str)
                fh.write(item)
                fh.flush()
                if self._fsync:
                    os.fsync(fh.fileno())
                self._lines_written += 1
        except Exception as exc:  # the thread run-loop boundary: keep it, surface it
            self._failure = exc
            _log.error("event log writer for %s failed: %s", self.path, exc)
        finally:
            try:
                fh.close()
            except OSError as exc:
                if self._failure is None:
                    self._failure = exc
