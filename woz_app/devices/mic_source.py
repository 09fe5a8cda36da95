"""What every microphone source shares: the worker thread, the detector, readings, health.

A microphone source is a worker thread that takes int16 blocks from somewhere (a PortAudio
input stream's ring, a file), runs them through a
:class:`~woz_app.devices.speech_detector.SpeechDetector` and, when recording, a
:class:`~woz_app.devices.mic_recorder.MicRecorder`, and queues one
:class:`~woz_app.control.input_samples.MicReading` per block for the frame loop:

::

    blocks ──▶ worker ──▶ recorder (mic.wav, optional)
                  └────▶ detector ──MicReading──▶ queue (capacity N) ──drain()──▶ frame loop
                             └──SpeakingChange──▶ queue ──drain_changes()──▶ the log
                                                   │ full: the oldest is dropped, counted
                                                   ▼ as "overflow"

**Health** (``kind`` ``"microphone"``): ``rate_hz`` is blocks per second over the last 2 s,
``accepted`` the blocks processed, ``dropped`` counts blocks lost by reason (``overflow``:
the reading queue or the input ring was full; ``device_overflow``: PortAudio reported input
lost before it reached us; ``callback_error``: the audio callback failed on a block),
``last_t`` the last block's end (desk clock), ``stale`` no block
within ``stale_after_s`` of the desk clock, ``running`` the worker runs, ``error`` the last
failure.

**Threads.**  :meth:`MicSource.start` opens the input on the caller's thread (so a missing
device raises there) and starts a non-daemon worker; :meth:`MicSource.stop` stops it, joins
it with a timeout, closes the input and ends a recording.  Both are idempotent.  When the
input ends or stops while the participant speaks, the detector's offset is queued with the
stop time.
"""

from __future__ import annotations

import math
import threading
from abc import ABC, abstractmethod
from collections import deque
from collections.abc import Callable
from pathlib import Path
from types import TracebackType

import numpy as np
import numpy.typing as npt

from woz_app.control.input_samples import MicReading, SourceHealth
from woz_app.devices.mic_recorder import MIC_WAV, MicRecorder
from woz_app.devices.speech_detector import (
    SILENCE_DB,
    DetectorSettings,
    SpeakingChange,
    SpeechDetector,
)

__all__ = ["DEFAULT_CAPACITY", "DEFAULT_STALE_AFTER_S", "RATE_WINDOW_S", "MicSource"]

DEFAULT_CAPACITY = 4096
"""Readings queued before the oldest is dropped (about 40 s of 10 ms blocks)."""
DEFAULT_STALE_AFTER_S = 0.5
"""A microphone with no block for this long (s) is stale."""
RATE_WINDOW_S = 2.0
"""The window (s) of :attr:`SourceHealth.rate_hz`."""
_CHANGES_CAPACITY = 1024
_RATE_TIMES = 4096


class MicSource(ABC):
    """A threaded microphone source: detector, recorder, reading queue, health.

    Subclasses implement :meth:`_run` (the worker's loop, handing blocks to :meth:`_block`
    until the stop event is set or the input ends) and may implement :meth:`_open` and
    :meth:`_close`.

    Parameters
    ----------
    name
        What the desk shows (``microphone JACK: system``).
    sample_rate_hz
        The input's rate (Hz).
    now
        The desk clock (s); called from the worker (and the audio callback), so it must be
        thread-safe.
    settings
        The speaking detector's settings (``None``: the defaults).
    capacity
        Readings queued before the oldest is dropped (positive).
    stale_after_s
        Health reports ``stale`` after this long (s, positive) without a block.
    """

    kind = "microphone"

    def __init__(
        self,
        name: str,
        sample_rate_hz: int,
        now: Callable[[], float],
        *,
        settings: DetectorSettings | None = None,
        capacity: int = DEFAULT_CAPACITY,
        stale_after_s: float = DEFAULT_STALE_AFTER_S,
    ) -> None:
        if capacity < 1:
            raise ValueError(f"capacity must be at least 1, not {capacity}")
        if not (math.isfinite(stale_after_s) and stale_after_s > 0):
            raise ValueError(f"stale_after_s must be positive, not {stale_after_s!r}")
        self.name = name
        self.sample_rate_hz = int(sample_rate_hz)
        self._now = now
        self.capacity = capacity
        self.stale_after_s = stale_after_s
        self.detector = SpeechDetector(self.sample_rate_hz, settings)
        self._lock = threading.Lock()  # queues, counts, arrival times, error, recorder
        self._readings: deque[MicReading] = deque()
        self._changes: deque[SpeakingChange] = deque(maxlen=_CHANGES_CAPACITY)
        self._arrivals: deque[float] = deque(maxlen=_RATE_TIMES)
        self._accepted = 0
        self._frames = 0
        self._dropped: dict[str, int] = {}
        self._last: MicReading | None = None
        self._started_at: float | None = None
        self._error: str | None = None
        self._recorder: MicRecorder | None = None
        self._control = threading.Lock()  # start/stop
        self._stop_event = threading.Event()
        self._thread: threading.Thread | None = None

    # ------------------------------------------------------------------ life cycle
    def start(self) -> None:
        """Open the input and start the worker (nothing if it runs already).

        Raises
        ------
        DeviceOpenError
            The input cannot be opened (raised by the subclass's :meth:`_open`).
        """
        with self._control:
            if self._thread is not None and self._thread.is_alive():
                return
            self._stop_event = threading.Event()
            with self._lock:
                self._error = None
            self.detector.reset()
            self._open()
            self._started_at = self._now()
            thread = threading.Thread(
                target=self._thread_main,
                args=(self._stop_event,),
                name=f"microphone {self.name}",
                daemon=False,
            )
            self._thread = thread
            thread.start()

    def stop(self, timeout_s: float = 2.0) -> None:
        """Stop the worker, close the input and end a recording (idempotent)."""
        with self._control:
            thread = self._thread
            if thread is not None:
                self._stop_event.set()
                thread.join(timeout_s)
                if thread.is_alive():
                    self._set_error(f"the microphone worker did not stop within {timeout_s} s")
                self._thread = None
                self._close()
        self.stop_recording()

    @property
    def running(self) -> bool:
        """Whether the worker runs."""
        thread = self._thread
        return thread is not None and thread.is_alive()

    def __enter__(self) -> MicSource:
        self.start()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.stop()

    def _thread_main(self, stop: threading.Event) -> None:
        try:
            self._run(stop)
        except Exception as exc:  # the thread's run-loop boundary (house style rule 15)
            self._set_error(f"{type(exc).__name__}: {exc}".splitlines()[0])
        finally:
            self._finish_utterance()

    # ------------------------------------------------------------------ recording
    def start_recording(self, folder: Path | str, *, max_queued_s: float = 10.0) -> MicRecorder:
        """Record the raw input to ``folder/mic.wav`` from the next block on.

        A recording in progress is ended first.  The recorder is returned so the caller can
        log :attr:`MicRecorder.first_t` and show :attr:`MicRecorder.failure`.

        Raises
        ------
        SessionFileError
            ``mic.wav`` exists or cannot be created in ``folder``.
        """
        self.stop_recording()
        recorder = MicRecorder.create(
            Path(folder) / MIC_WAV, self.sample_rate_hz, max_queued_s=max_queued_s
        )
        with self._lock:
            self._recorder = recorder
        return recorder

    def stop_recording(self) -> MicRecorder | None:
        """End the recording (the file is complete when this returns); return its recorder."""
        with self._lock:
            recorder, self._recorder = self._recorder, None
        if recorder is not None:
            recorder.close()
        return recorder

    @property
    def recorder(self) -> MicRecorder | None:
        """The recording in progress, or ``None``."""
        return self._recorder

    # ------------------------------------------------------------------ for subclasses
    @abstractmethod
    def _run(self, stop: threading.Event) -> None:
        """Read the input until ``stop`` is set (or it ends), handing blocks to :meth:`_block`."""

    def _open(self) -> None:  # noqa: B027 - an optional hook
        """Open the input (on the caller's thread, before the worker starts)."""

    def _close(self) -> None:  # noqa: B027 - an optional hook
        """Release the input (after the worker ended or the join timed out)."""

    def _block(self, samples: npt.NDArray[np.int16], t_end: float, lost_before: int = 0) -> None:
        """Process one block ending at desk time ``t_end``; ``lost_before`` frames were lost."""
        recorder = self._recorder
        if recorder is not None:
            if lost_before:
                recorder.write_silence(lost_before)
            recorder.write(samples, t_end)
        step = self.detector.process(samples, t_end)
        with self._lock:
            if len(self._readings) >= self.capacity:
                self._readings.popleft()
                self._count("overflow")
            self._readings.append(step.reading)
            self._changes.extend(step.changes)
            self._arrivals.append(t_end)
            self._accepted += 1
            self._frames += int(samples.shape[0])
            self._last = step.reading

    def _count(self, reason: str, n: int = 1) -> None:
        """Count ``n`` blocks dropped for ``reason`` (call under the lock, or use :meth:`_drop`)."""
        self._dropped[reason] = self._dropped.get(reason, 0) + n

    def _drop(self, reason: str, n: int = 1) -> None:
        """Count ``n`` blocks dropped for ``reason``."""
        if n > 0:
            with self._lock:
                self._count(reason, n)

    def _set_error(self, message: str | None) -> None:
        """Show ``message`` (one line) as the source's error; ``None`` clears it."""
        with self._lock:
            self._error = message

    def _finish_utterance(self, t: float | None = None) -> None:
        """Queue the offset of an utterance in progress: the input ended at ``t`` (default: now)."""
        change = self.detector.finish(self._now() if t is None else t)
        if change is not None:
            with self._lock:
                self._changes.append(change)
                if self._last is not None:
                    last = self._last
                    self._last = MicReading(
                        last.t, last.level_db, False, False, last.noise_floor_db
                    )

    # ------------------------------------------------------------------ for the frame loop
    def drain(self) -> list[MicReading]:
        """Return every queued reading, oldest first, and empty the queue."""
        with self._lock:
            readings = list(self._readings)
            self._readings.clear()
        return readings

    def drain_changes(self) -> list[SpeakingChange]:
        """Return the speaking changes since the last call, oldest first."""
        with self._lock:
            changes = list(self._changes)
            self._changes.clear()
        return changes

    @property
    def frames_processed(self) -> int:
        """Samples the detector has taken since the source was made."""
        return self._frames

    @property
    def last_reading(self) -> MicReading | None:
        """The latest reading (for the desk's level display), ``None`` before any."""
        return self._last

    @property
    def level_db(self) -> float:
        """The latest block's level (dBFS; :data:`SILENCE_DB` before any)."""
        last = self._last
        return SILENCE_DB if last is None else last.level_db

    @property
    def speaking(self) -> bool:
        """The detector's speaking state after the latest block."""
        last = self._last
        return last is not None and last.speaking

    @property
    def noise_floor_db(self) -> float:
        """The detector's noise floor (dBFS; :data:`SILENCE_DB` before any block)."""
        last = self._last
        return SILENCE_DB if last is None else last.noise_floor_db

    def health(self) -> SourceHealth:
        """Rate, counts, staleness and the last error, as of ``now()``."""
        now = self._now()
        with self._lock:
            window = RATE_WINDOW_S
            if self._started_at is not None:
                window = min(window, max(now - self._started_at, 1e-3))
            recent = sum(1 for a in self._arrivals if now - window < a <= now)
            last_t = None if self._last is None else self._last.t
            stale = last_t is None or now - last_t > self.stale_after_s
            return SourceHealth(
                name=self.name,
                kind=self.kind,
                rate_hz=recent / window,
                accepted=self._accepted,
                dropped=dict(self._dropped),
                last_t=last_t,
                stale=stale,
                running=self.running,
                error=self._error,
            )
