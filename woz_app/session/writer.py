"""The event log writer: a thread that appends lines to ``events.jsonl`` and never dies on them.

::

    caller thread: write(e)                         writer thread                  disk
    encode_event(e) → bytes   ──▶  pending [l1 l2 …]  ──take all──▶  os.write(l1 l2 …)  ──▶ log
    wait while the oldest unwritten  ◀── progress ──   fstat: is the log still there?
    line is older than max_unwritten_s                 on error: error event + lines ──▶ fallback

**Content** is checked on the caller's thread by
:func:`~woz_app.session.encode.encode_event` (surrogates repaired, non-finite numbers written as
``null`` with a ``warning`` event, size and depth bounded), so the writer thread only ever gets
valid UTF-8 lines and cannot fail on what an event holds.

**Crashes.**  Lines go to the operating system with one unbuffered ``os.write`` per batch (all
lines queued when the thread wakes), so a crash of the process, ``kill -9`` included, loses only
lines still queued.  The caller is never further ahead of the disk than ``max_unwritten_s`` of
the clock ``now`` (default 5 ms): :meth:`EventLogWriter.write` waits for the thread when the
oldest line not yet written was accepted longer ago than that.  So at any logging rate, and
however slow the disk, a ``SIGKILL`` loses at most the events accepted in the last
``max_unwritten_s`` (a slow disk slows ``write`` down instead; measured in
``tests/session/test_kill9.py``).  Without ``now`` there is no such bound (tests with a manual
clock).
``fsync=True`` also survives a power cut, at the cost of an ``fsync`` per batch.

**A stalled disk.**  ``write`` waits at most ``stall_timeout_s`` for the thread; then it stops
waiting, :attr:`EventLogWriter.stalled` is true and lines wait in memory (at most
``max_queued_lines``; further ones are dropped and counted as lost) until the thread moves
again.  The time bound above does not hold while the writer is stalled.

**Failures** of the writer thread (disk full, I/O error, the log or its folder removed) are
reported at once in :attr:`EventLogWriter.failure` and :meth:`EventLogWriter.status`, and the
thread carries on in a **fallback file**: ``<log stem>.fallback.jsonl`` next to the log
(``events.fallback.jsonl``), or, when that cannot be written either (the folder is gone, the
disk is full) or the log is not a regular file,
``woz-app-<folder name>.<log stem>.fallback.jsonl`` in ``spare_dir`` (default: the system's
temporary folder).  The fallback file starts with an ``error`` event (``where``:
``"session_log"``, the log's path and how many lines it got) and then holds every later line.
When no fallback can be written, later lines are dropped and counted.  :meth:`write` never raises
because of a writer failure, so the caller's loop goes on; :meth:`check` and :meth:`close` do.
"""

from __future__ import annotations

import errno
import logging
import os
import queue
import stat
import tempfile
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Final

from woz_app.limits import Limits, current_limits
from woz_app.session.encode import encode_event
from woz_app.session.errors import SessionFileError, SessionStateError
from woz_app.session.events import Event, Source, warning

__all__ = ["EventLogWriter", "LogStatus"]

_log = logging.getLogger(__name__)

_APPEND: Final = os.O_WRONLY | os.O_APPEND | os.O_CREAT | getattr(os, "O_CLOEXEC", 0)
_NOFOLLOW: Final = getattr(os, "O_NOFOLLOW", 0)

_Line = tuple[float, bytes]
"""A queued line: the event's ``t`` and its bytes, newline included."""


@dataclass(frozen=True, slots=True)
class LogStatus:
    """How an event log stands (a snapshot; see :meth:`EventLogWriter.status`).

    Attributes
    ----------
    path
        The log file.
    accepted
        Lines :meth:`EventLogWriter.write` accepted (warnings it added included).
    written
        Lines written to the log file.
    in_fallback
        Lines written to the fallback file instead.
    lost
        Lines dropped: no file could take them, or too many waited for a stalled writer.
    failure
        One line saying what went wrong, or ``None``.
    fallback
        The fallback file in use, or ``None``.
    stalled
        Whether the writer has not moved for ``stall_timeout_s`` while lines waited.
    """

    path: Path
    accepted: int
    written: int
    in_fallback: int
    lost: int
    failure: str | None
    fallback: Path | None
    stalled: bool

    @property
    def complete(self) -> bool:
        """Whether every accepted line so far is in the log file."""
        return self.failure is None and self.lost == 0 and not self.stalled


class EventLogWriter:
    """Append events to a JSON-lines file from a dedicated thread.

    Parameters
    ----------
    path
        The log file; created if missing, appended to if present.  It is opened by
        :meth:`start` on the calling thread, so an unwritable path fails there.
    fsync
        Also ``os.fsync`` after every batch (default ``False``: write to the OS only).
    now
        The caller's clock in seconds (the session clock's ``now``), used to bound how far the
        caller may run ahead of the disk; ``None``: no bound.
    max_unwritten_s
        That bound: :meth:`write` waits while the oldest unwritten line is older.
    stall_timeout_s
        The longest :meth:`write` waits for the thread before declaring it stalled.
    max_queued_lines
        The most lines that may wait in memory; further ones are dropped (and counted).
    limits
        Event size and depth limits (default: :func:`~woz_app.limits.current_limits` at
        construction).
    spare_dir
        The second place for a fallback file (default: the system's temporary folder).

    Notes
    -----
    Use as a context manager or call :meth:`start` and :meth:`close`.  After :meth:`close`,
    every line accepted before it is on disk (in the log or the fallback file) or counted lost.
    """

    def __init__(
        self,
        path: Path | str,
        *,
        fsync: bool = False,
        now: Callable[[], float] | None = None,
        max_unwritten_s: float = 0.005,
        stall_timeout_s: float = 1.0,
        max_queued_lines: int = 1_000_000,
        limits: Limits | None = None,
        spare_dir: Path | str | None = None,
    ) -> None:
        self.path = Path(path)
        self._fsync = fsync
        self._now = now
        self._max_unwritten_s = max_unwritten_s
        self._stall_timeout_s = stall_timeout_s
        self._max_queued = max_queued_lines
        self._limits = limits if limits is not None else current_limits()
        self._spare_dir = Path(spare_dir) if spare_dir is not None else None
        self._thread: threading.Thread | None = None
        self._closed = False
        # Shared state, guarded by _lock.
        self._lock = threading.Lock()
        self._wake: queue.SimpleQueue[None] = queue.SimpleQueue()  # a token a new batch
        self._progress = threading.Condition(self._lock)
        self._waiting = 0
        self._pending: list[_Line] = []
        self._pending_since: float | None = None
        self._inflight_since: float | None = None
        self._accepted = 0
        self._done = 0
        self._stop = False
        self._stalled = False
        # Written by the writer thread only (reads elsewhere are snapshots).
        self._fd = -1
        self._regular = True
        self._fallback_fd = -1
        self._fallback: Path | None = None
        self._failure: BaseException | None = None
        self._failure_text: str | None = None
        self._lines_written = 0
        self._lines_fallback = 0
        self._lines_lost = 0
        self._dead = False

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> EventLogWriter:
        """Open the file and start the thread; return ``self``.

        Raises
        ------
        SessionFileError
            If the file cannot be opened for appending.
        SessionStateError
            If already started.
        """
        if self._thread is not None:
            raise SessionStateError("the event log writer is already started")
        try:
            self._fd = os.open(self.path, _APPEND, 0o644)
            self._regular = stat.S_ISREG(os.fstat(self._fd).st_mode)
        except OSError as exc:
            raise SessionFileError(
                f"cannot open the event log {self.path}: {exc.strerror or exc}", self.path
            ) from exc
        self._thread = threading.Thread(
            target=self._run, name=f"event-log:{self.path.parent.name}", daemon=True
        )
        self._thread.start()
        return self

    def close(self, timeout_s: float = 5.0) -> None:
        """Write everything queued, close the files and join the thread.

        Raises
        ------
        SessionFileError
            If the writer failed at any time (see :meth:`check`), or the thread did not finish
            within ``timeout_s`` (its lines are then counted as lost).
        """
        if self._closed:
            return
        self._closed = True
        thread = self._thread
        if thread is not None:
            with self._lock:
                self._stop = True
            self._wake.put(None)
            thread.join(timeout_s)
            if thread.is_alive():
                with self._lock:
                    self._lines_lost += self._accepted - self._done
                    self._done = self._accepted
                    self._dead = True
                self._set_failure(
                    TimeoutError(errno.ETIMEDOUT, f"did not finish within {timeout_s} s"),
                    f"the event log writer for {self.path} did not finish within {timeout_s} s",
                )
        self.check()

    def __enter__(self) -> EventLogWriter:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ writing
    def write(self, event: Event) -> None:
        """Check and queue one event (encoding happens here, on the caller's thread).

        Returns at once unless the writer is more than ``max_unwritten_s`` behind (then it
        waits, at most ``stall_timeout_s``).  A failed writer does not make it raise: the
        line goes to the fallback file or is counted lost (see :meth:`status`).

        Raises
        ------
        SessionLogError
            If the event cannot be written as JSON (see
            :func:`~woz_app.session.encode.encode_event`).
        SessionStateError
            If the writer is not started or already closed.
        """
        encoded = encode_event(event, self._limits)
        if self._thread is None or self._closed:
            raise SessionStateError("the event log writer is not running")
        lines: list[_Line] = [(event.t, encoded.data + b"\n")]
        if encoded.replaced:
            note = warning(
                event.t,
                f"non-finite numbers in a {event.type} event were written as null: "
                + ", ".join(encoded.replaced),
                "session_log",
                Source.SYSTEM,
            )
            lines.append((event.t, encode_event(note, self._limits).data + b"\n"))
        stamp = self._now() if self._now is not None else 0.0
        with self._lock:
            oldest = self._inflight_since
            if oldest is None:
                oldest = self._pending_since
            if oldest is not None and stamp - oldest > self._max_unwritten_s:
                self._wait_for_writer()
            self._accepted += len(lines)
            if self._dead or len(self._pending) >= self._max_queued:
                self._lines_lost += len(lines)
                self._done += len(lines)
                return
            if not self._pending:
                self._pending_since = stamp
                self._wake.put(None)
            self._pending.extend(lines)

    def _wait_for_writer(self) -> None:
        """Wait (the lock held) until every accepted line is written, or the writer stalls."""
        if self._now is None or self._stalled or self._dead:
            return
        target = self._accepted
        self._waiting += 1
        try:
            moved = self._progress.wait_for(
                lambda: self._done >= target or self._dead, self._stall_timeout_s
            )
        finally:
            self._waiting -= 1
        if not moved:
            self._stalled = True
            _log.error(
                "the event log writer for %s has not moved for %.1f s",
                self.path,
                self._stall_timeout_s,
            )

    def check(self) -> None:
        """Raise :class:`SessionFileError` if the writer has failed; else do nothing."""
        failure = self._failure
        if failure is not None:
            raise SessionFileError(self._describe_failure() or str(failure), self.path) from failure

    def _describe_failure(self) -> str | None:
        failure = self._failure
        if failure is None:
            return None
        text = self._failure_text or f"writing the event log {self.path} failed: {failure}"
        if self._fallback is not None:
            return f"{text}; events from then on go to {self._fallback}"
        if self._dead:
            return f"{text}; no fallback file could be written, events from then on are lost"
        return text

    # ------------------------------------------------------------------ state
    @property
    def failure(self) -> BaseException | None:
        """The first error of the writer (the log is incomplete from then on), or ``None``."""
        return self._failure

    @property
    def stalled(self) -> bool:
        """Whether the writer has not moved for ``stall_timeout_s`` while lines waited."""
        return self._stalled

    @property
    def running(self) -> bool:
        """Whether the thread is alive."""
        return self._thread is not None and self._thread.is_alive()

    @property
    def lines_written(self) -> int:
        """Lines written to the log file so far (read from any thread; a snapshot)."""
        return self._lines_written

    def status(self) -> LogStatus:
        """Return a snapshot of the counts and the failure, if any."""
        with self._lock:
            return LogStatus(
                path=self.path,
                accepted=self._accepted,
                written=self._lines_written,
                in_fallback=self._lines_fallback,
                lost=self._lines_lost,
                failure=self._describe_failure(),
                fallback=self._fallback,
                stalled=self._stalled,
            )

    # ------------------------------------------------------------------ thread
    def _run(self) -> None:
        try:
            while True:
                self._wake.get()
                with self._lock:
                    batch, self._pending = self._pending, []
                    self._inflight_since, self._pending_since = self._pending_since, None
                    stop = self._stop
                if batch:
                    self._write(batch)
                with self._lock:
                    self._done += len(batch)
                    self._inflight_since = None
                    self._stalled = False
                    if self._waiting:
                        self._progress.notify_all()
                    if stop and not self._pending:
                        break
        except Exception as exc:  # the thread's boundary: never die silently
            self._set_failure(exc, f"the event log writer for {self.path} failed: {exc}")
            with self._lock:
                self._dead = True
                self._lines_lost += self._accepted - self._done
                self._done = self._accepted
                self._progress.notify_all()
        finally:
            for fd in (self._fd, self._fallback_fd):
                if fd >= 0:
                    try:
                        os.close(fd)
                    except OSError as exc:
                        _log.error("closing the event log %s: %s", self.path, exc)
            self._fd = self._fallback_fd = -1

    def _write(self, batch: list[_Line]) -> None:
        if self._failure is None and self._fd >= 0:
            data = b"".join(line for _, line in batch)
            done = 0
            try:
                done = _write_all(self._fd, data)
                if self._fsync:
                    os.fsync(self._fd)
                if os.fstat(self._fd).st_nlink == 0:
                    raise FileNotFoundError(
                        errno.ENOENT, "the file (or its folder) was removed", str(self.path)
                    )
            except OSError as exc:
                removed = isinstance(exc, FileNotFoundError)
                kept = 0 if removed else _whole_lines(batch, getattr(exc, "bytes_done", done))
                self._lines_written += kept
                what = "was removed" if removed else f"failed ({exc.strerror or exc})"
                self._set_failure(exc, f"writing the event log {self.path} {what}")
                self._to_fallback(batch[kept:], first=True)
                return
            self._lines_written += len(batch)
            return
        self._to_fallback(batch, first=False)

    def _to_fallback(self, lines: list[_Line], *, first: bool) -> None:
        if self._dead:
            self._lines_lost += len(lines)
            return
        if self._fallback_fd >= 0:
            try:
                _write_all(self._fallback_fd, b"".join(line for _, line in lines))
                if self._fsync:
                    os.fsync(self._fallback_fd)
                self._lines_fallback += len(lines)
                return
            except OSError as exc:
                _log.error("the fallback log %s failed too: %s", self._fallback, exc)
                os.close(self._fallback_fd)
                self._fallback_fd = -1
        tried = {self._fallback} if not first else set()
        for candidate in self._fallback_candidates():
            if candidate in tried:
                continue
            if self._open_fallback(candidate, lines):
                return
        self._dead = True
        self._fallback = None
        self._lines_lost += len(lines)
        _log.error("no fallback file for %s could be written; events are lost", self.path)

    def _fallback_candidates(self) -> list[Path]:
        name = f"{self.path.stem}.fallback{self.path.suffix}"
        spare = self._spare_dir if self._spare_dir is not None else Path(tempfile.gettempdir())
        beside = [self.path.parent / name] if self._regular else []  # not next to /dev/full
        return [*beside, spare / f"woz-app-{self.path.parent.name}.{name}"]

    def _open_fallback(self, candidate: Path, lines: list[_Line]) -> bool:
        t = lines[0][0] if lines else 0.0
        note = Event(
            t,
            "error",
            Source.SYSTEM,
            {
                "message": self._failure_text or "the event log could not be written",
                "where": "session_log",
                "log": str(self.path),
                "log_lines": self._lines_written,
            },
        )
        data = encode_event(note, self._limits).data + b"\n"
        try:
            fd = os.open(candidate, _APPEND | _NOFOLLOW, 0o644)
        except OSError as exc:
            _log.error("cannot open the fallback log %s: %s", candidate, exc)
            return False
        try:
            _write_all(fd, data + b"".join(line for _, line in lines))
            if self._fsync:
                os.fsync(fd)
        except OSError as exc:
            _log.error("cannot write the fallback log %s: %s", candidate, exc)
            os.close(fd)
            return False
        self._fallback_fd = fd
        self._fallback = candidate
        self._lines_fallback += len(lines)
        _log.error("events of %s now go to %s", self.path, candidate)
        return True

    def _set_failure(self, exc: BaseException, text: str) -> None:
        if self._failure is None:
            self._failure_text = text
            self._failure = exc
            _log.error("%s", text)


class _ShortWriteError(OSError):
    """An ``os.write`` loop that failed after writing ``bytes_done`` bytes."""

    bytes_done: int = 0


def _write_all(fd: int, data: bytes) -> int:
    """Write all of ``data`` to ``fd``; return its length.

    Raises
    ------
    OSError
        With the attribute ``bytes_done`` (bytes written before the error).
    """
    view = memoryview(data)
    done = 0
    while done < len(data):
        try:
            n = os.write(fd, view[done:])
        except OSError as exc:
            error = _ShortWriteError(exc.errno, exc.strerror)
            error.bytes_done = done
            raise error from exc
        if n == 0:
            error = _ShortWriteError(errno.EIO, "the file took no more bytes")
            error.bytes_done = done
            raise error
        done += n
    return done


def _whole_lines(batch: list[_Line], bytes_done: int) -> int:
    """Return how many lines of ``batch`` lie wholly within its first ``bytes_done`` bytes."""
    total = 0
    for count, (_, line) in enumerate(batch):
        total += len(line)
        if total > bytes_done:
            return count
    return len(batch)
