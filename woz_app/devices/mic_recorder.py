"""Recording the microphone's raw input to ``mic.wav`` in a session folder.

A :class:`MicRecorder` takes int16 blocks from the microphone's worker thread (never from the
audio callback) and writes them with soundfile on a writer thread of its own, so a slow disk
never stalls the detector:

::

    worker ──write(block)──▶ queue (at most max_queued_s of audio) ──writer thread──▶ mic.wav
              │ full: the block is dropped and counted (frames_lost)     │ flushed every ~1 s
              ▼ never blocks, never raises                               ▼ a failure stops it

The file is 16-bit PCM WAV, mono, at the microphone's rate, created exclusively (a session
folder is never overwritten).  Its first sample was captured at :attr:`MicRecorder.first_t`
(desk clock), which the owner logs to align the file with the session; frames the
microphone's ring dropped are written as silence (:meth:`MicRecorder.write_silence`) so the
file's timeline stays aligned.  A write that fails (disk full, file size limit) stops the
recording: :attr:`MicRecorder.failure` says why, :attr:`MicRecorder.frames_lost` counts every
frame not written, and the file keeps what reached it (the header is updated at each flush,
so a crash loses at most the last second).  A WAV file holds at most 4 GiB, about 12 hours at
48 kHz; the recording stops there with a failure.
"""

from __future__ import annotations

import math
import queue
import threading
from pathlib import Path

import numpy as np
import numpy.typing as npt
import soundfile as sf

from woz_app.session.errors import SessionFileError

__all__ = ["MIC_WAV", "MicRecorder"]

MIC_WAV = "mic.wav"
"""The recording's file name in a session folder."""
_WAV_MAX_DATA_BYTES = 2**32 - 1 - 64  # the RIFF size field, less the header
_FLUSH_EVERY_S = 1.0


class MicRecorder:
    """Write int16 blocks to a WAV file on a writer thread (use :meth:`create`).

    Attributes
    ----------
    path
        The file.
    sample_rate_hz
        Its rate (Hz).
    first_t
        Desk-clock time (s) at which the first recorded sample was captured, ``None`` until a
        block with a time arrives.
    frames_written
        Frames the file holds so far (silence for dropped input included).
    frames_lost
        Frames not written: the queue was full, or the recording had failed (the block
        whose write failed counts as lost, though part of it may have reached the file).
    failure
        Why the recording stopped early (one line), or ``None``.
    """

    def __init__(
        self, path: Path, sample_rate_hz: int, handle: sf.SoundFile, max_queued_s: float
    ) -> None:
        self.path = path
        self.sample_rate_hz = sample_rate_hz
        self.first_t: float | None = None
        self.frames_written = 0
        self.frames_lost = 0
        self.failure: str | None = None
        self._handle: sf.SoundFile | None = handle
        self._max_queued = max(1, int(max_queued_s * sample_rate_hz))
        self._max_frames = _WAV_MAX_DATA_BYTES // 2
        self._queued = 0
        self._lock = threading.Lock()  # _queued, frames_lost, _closing
        self._closing = False
        self._queue: queue.SimpleQueue[npt.NDArray[np.int16] | None] = queue.SimpleQueue()
        self._thread = threading.Thread(
            target=self._writer, name=f"microphone recorder {path.name}", daemon=False
        )
        self._thread.start()

    @classmethod
    def create(
        cls, path: Path | str, sample_rate_hz: int, *, max_queued_s: float = 10.0
    ) -> MicRecorder:
        """Create ``path`` (which must not exist) and start the writer thread.

        Parameters
        ----------
        path
            The WAV file, usually ``<session>/mic.wav``.
        sample_rate_hz
            The microphone's rate (Hz, positive).
        max_queued_s
            Audio (s) the queue holds before blocks are dropped (positive).

        Raises
        ------
        SessionFileError
            The file exists, or its folder is missing or not writable.
        ValueError
            A rate or queue length that is not positive.
        """
        p = Path(path)
        if int(sample_rate_hz) != sample_rate_hz or sample_rate_hz <= 0:
            raise ValueError(f"{p}: sample rate {sample_rate_hz!r} Hz")
        if not (math.isfinite(max_queued_s) and max_queued_s > 0):
            raise ValueError(f"{p}: max_queued_s {max_queued_s!r}")
        try:
            handle = sf.SoundFile(
                p,
                mode="x",
                samplerate=int(sample_rate_hz),
                channels=1,
                subtype="PCM_16",
                format="WAV",
            )
        except (OSError, sf.SoundFileError) as exc:
            raise SessionFileError(f"{p}: cannot create the recording ({exc})", p) from exc
        return cls(p, int(sample_rate_hz), handle, max_queued_s)

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` was called."""
        return self._closing

    @property
    def queued_frames(self) -> int:
        """Frames waiting for the writer thread."""
        return self._queued

    def write(self, block: npt.NDArray[np.int16], t_end: float | None = None) -> None:
        """Queue a copy of ``block`` (``(frames,)`` int16); never blocks, never raises.

        ``t_end`` is the desk-clock time of the block's end; the first one sets
        :attr:`first_t`.  After :meth:`close` blocks are ignored.
        """
        n = int(block.shape[0])
        if n == 0:
            return
        with self._lock:
            if self._closing:
                return
            if self.first_t is None and t_end is not None:
                self.first_t = t_end - n / self.sample_rate_hz
            if self.failure is not None or self._queued + n > self._max_queued:
                self.frames_lost += n
                return
            self._queued += n
        self._queue.put(np.array(block, dtype=np.int16, copy=True).reshape(-1))

    def write_silence(self, frames: int) -> None:
        """Queue ``frames`` frames of silence (input the microphone dropped)."""
        if frames > 0:
            self.write(np.zeros(int(frames), dtype=np.int16))

    def close(self, timeout_s: float = 10.0) -> None:
        """Write what is queued, finish the file and join the writer (idempotent).

        If the writer does not finish within ``timeout_s`` the failure says so.
        """
        with self._lock:
            already = self._closing
            self._closing = True
        if not already:
            self._queue.put(None)
        self._thread.join(timeout_s)
        if self._thread.is_alive():
            with self._lock:
                self.failure = self.failure or (
                    f"{self.path}: the writer did not finish within {timeout_s} s"
                )

    # ---------------------------------------------------------------- writer thread
    def _writer(self) -> None:
        since_flush = 0
        flush_every = int(_FLUSH_EVERY_S * self.sample_rate_hz)
        while True:
            block = self._queue.get()
            if block is None:
                break
            n = int(block.shape[0])
            with self._lock:
                self._queued -= n
            if self._handle is None:
                with self._lock:
                    self.frames_lost += n
                continue
            if self.frames_written + n > self._max_frames:
                self._fail(f"{self.path}: the WAV file is full (4 GiB); recording stopped", n)
                continue
            try:
                self._handle.write(block)
                since_flush += n
                if since_flush >= flush_every:
                    self._handle.flush()
                    since_flush = 0
            except (OSError, RuntimeError, AssertionError) as exc:
                # soundfile raises LibsndfileError (a RuntimeError) for a failed write, and an
                # AssertionError when fewer frames were written than given (a full disk)
                self._fail(f"{self.path}: writing failed ({exc or type(exc).__name__})", n)
                continue
            self.frames_written += n
        self._finish()

    def _fail(self, message: str, frames: int) -> None:
        with self._lock:
            self.failure = self.failure or message
            self.frames_lost += frames
        self._finish()

    def _finish(self) -> None:
        handle, self._handle = self._handle, None
        if handle is None:
            return
        try:
            handle.close()
        except (OSError, RuntimeError, AssertionError) as exc:
            with self._lock:
                self.failure = self.failure or f"{self.path}: closing failed ({exc})"
