"""The null backend: the engine's clock and mixer run in real time without a sound card.

Used when no output device can be opened, after a device is lost, and in tests.  It either runs
its own thread (``audio:null``), which calls ``process`` once per block at the block's due
time on the monotonic clock, or — with ``threaded=False`` — does nothing until a test calls
:meth:`NullBackend.step`, so a test decides exactly when each "callback" happens.
"""

from __future__ import annotations

import threading
import time

import numpy as np

from woz_app.audio.errors import AudioError
from woz_app.audio.stream_core import ProcessFn

__all__ = ["NullBackend"]

_RESYNC_S = 0.25


class NullBackend:
    """A silent backend paced by the monotonic clock, or stepped by hand.

    Parameters
    ----------
    sample_rate_hz, channels
        The format to pretend.
    blocksize
        Frames per call (default 256).
    latency_s
        The output latency to report to ``process`` (default 0).
    threaded
        Run a pacing thread (default); ``False``: call ``process`` only from :meth:`step`.
    """

    def __init__(
        self,
        sample_rate_hz: int = 48_000,
        channels: int = 2,
        blocksize: int = 256,
        *,
        latency_s: float = 0.0,
        threaded: bool = True,
    ) -> None:
        if sample_rate_hz <= 0 or channels not in (1, 2) or blocksize <= 0:
            raise ValueError("positive rate and blocksize, 1 or 2 channels")
        self._rate = sample_rate_hz
        self._channels = channels
        self._blocksize = blocksize
        self._latency_s = latency_s
        self._threaded = threaded
        self._buffer = np.zeros((blocksize, channels), dtype=np.float32)
        self._process: ProcessFn | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.late_resyncs = 0
        """Times the pacing thread fell behind by more than 0.25 s and skipped ahead."""

    @property
    def name(self) -> str:
        """``"null"``."""
        return "null"

    @property
    def sample_rate_hz(self) -> int:
        """The rate pretended (Hz)."""
        return self._rate

    @property
    def channels(self) -> int:
        """Channels pretended."""
        return self._channels

    @property
    def blocksize(self) -> int:
        """Frames per call."""
        return self._blocksize

    @property
    def nominal_latency_s(self) -> float:
        """The latency given to ``process`` (s)."""
        return self._latency_s

    @property
    def buffer(self) -> np.ndarray:
        """The last block ``process`` wrote (what a device would have played)."""
        return self._buffer

    def start(self, process: ProcessFn) -> None:
        """Start calling ``process`` (at once with a thread; else from :meth:`step`)."""
        if self._process is not None:
            raise AudioError("the null backend is already started")
        self._process = process
        if self._threaded:
            self._stop.clear()
            self._thread = threading.Thread(target=self._run, name="audio:null", daemon=True)
            self._thread.start()

    def stop(self) -> None:
        """Stop the thread (if any) and wait for it; idempotent."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
            self._thread = None
        self._process = None

    def lost(self) -> bool:
        """Never: there is no device to lose."""
        return False

    def step(self, blocks: int = 1, *, frames: int | None = None) -> None:
        """Call ``process`` ``blocks`` times now (only without a thread).

        ``frames`` (at most ``blocksize``) overrides the frames of each call, to imitate hosts
        that vary their buffer size.
        """
        if self._threaded or self._process is None:
            raise AudioError("step() needs a started null backend made with threaded=False")
        n = self._blocksize if frames is None else frames
        if not 0 < n <= self._blocksize:
            raise ValueError(f"frames {n} not in 1..{self._blocksize}")
        for _ in range(blocks):
            self._process(self._buffer[:n], n, self._latency_s, False)

    def _run(self) -> None:
        process = self._process
        assert process is not None
        period = self._blocksize / self._rate
        due = time.perf_counter()
        while not self._stop.is_set():
            process(self._buffer, self._blocksize, self._latency_s, False)
            due += period
            now = time.perf_counter()
            if now - due > _RESYNC_S:
                self.late_resyncs += 1
                due = now
            if self._stop.wait(max(0.0, due - now)):
                break
