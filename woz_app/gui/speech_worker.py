"""Free text → speech on a thread, behind a request/response queue (no Qt; DESIGN §9).

The Say field must never block the frame loop: festival takes about 0.2 s for a 10-word
sentence and a second to load its voice.  :class:`SpeechWorker` owns the synthesizer on its own
thread (``speech:synth``): :meth:`~SpeechWorker.request` queues a text and returns at once;
the thread synthesizes it, cuts the leading silence (:meth:`woz_app.speech.Speech.trimmed`),
prepares the samples for the audio engine (resampled to its rate, as an
:class:`~woz_app.audio.AudioClip`) and makes the viseme track from the synthesizer's own phone
timings (:meth:`~woz_app.speech.Speech.track`); the frame tick picks the reply up with
:meth:`~SpeechWorker.poll`.  It implements :class:`woz_app.control.SpeechPort`.

The synthesizer is opened on the thread too, so the desk starts without waiting for the voice;
until it is ready (or if it cannot be opened) :attr:`~SpeechWorker.unavailable` says why.
"""

from __future__ import annotations

import collections
import logging
import queue
import threading
import time
from collections.abc import Callable

import numpy as np

from woz_app.audio import AudioClip
from woz_app.control import SpeechReply
from woz_app.control.errors import DeskStateError
from woz_app.errors import WozError
from woz_app.speech import Synthesizer

__all__ = ["SpeechWorker"]

_log = logging.getLogger(__name__)

_STOP = object()
_NOT_STARTED = "the voice is not started yet"
_STARTING = "the voice is starting"


class SpeechWorker:
    """Synthesize texts on a thread (see the module docstring).

    Parameters
    ----------
    open_synthesizer
        Opens the synthesizer (called once, on the worker's thread), e.g.
        :func:`woz_app.speech.open_synthesizer`.
    sample_rate_hz, channels
        The audio engine's format: replies carry clips ready for it.
    max_pending
        Requests that may wait for the thread (more are refused).
    """

    def __init__(
        self,
        open_synthesizer: Callable[[], Synthesizer],
        sample_rate_hz: int,
        channels: int = 2,
        *,
        max_pending: int = 8,
    ) -> None:
        self._open = open_synthesizer
        self._rate = int(sample_rate_hz)
        self._channels = int(channels)
        self._requests: queue.Queue[object] = queue.Queue()
        self._replies: collections.deque[SpeechReply] = collections.deque()
        self._cancelled: set[int] = set()
        self._lock = threading.Lock()
        self._pending = 0
        self._max_pending = max_pending
        self._next = 1
        self._state = _NOT_STARTED
        self._name = ""
        self._thread: threading.Thread | None = None

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> SpeechWorker:
        """Start the thread (it opens the synthesizer); return ``self``."""
        if self._thread is None:
            with self._lock:
                if self._state == _NOT_STARTED:
                    self._state = _STARTING
            self._thread = threading.Thread(target=self._run, name="speech:synth", daemon=True)
            self._thread.start()
        return self

    def close(self, timeout_s: float = 5.0) -> None:
        """Stop the thread after the synthesis in progress and close the synthesizer."""
        thread, self._thread = self._thread, None
        with self._lock:
            self._state = "the voice is closed"
        if thread is None:
            return
        self._requests.put(_STOP)
        thread.join(timeout=timeout_s)

    def wait_ready(self, timeout_s: float = 30.0) -> bool:
        """Wait until the synthesizer is open (or failed); whether it is ready."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            with self._lock:
                state = self._state
            if state not in (_STARTING, _NOT_STARTED):
                return state == ""
            time.sleep(0.01)
        return False

    # ------------------------------------------------------------------ SpeechPort
    @property
    def unavailable(self) -> str:
        """Why text cannot be spoken now (``""``: the voice is ready)."""
        with self._lock:
            return self._state

    @property
    def name(self) -> str:
        """The synthesizer and voice (``""`` until it is open)."""
        with self._lock:
            return self._name

    def request(self, text: str) -> int:
        """Queue ``text``; return its request id.

        Raises
        ------
        DeskStateError
            The voice is not ready, or ``max_pending`` requests are waiting.
        """
        with self._lock:
            if self._state:
                raise DeskStateError(f"The character cannot speak typed text: {self._state}.")
            if self._pending >= self._max_pending:
                raise DeskStateError(
                    f"{self._pending} sentences are still being synthesized; wait a moment."
                )
            request = self._next
            self._next += 1
            self._pending += 1
        self._requests.put((request, text, time.perf_counter()))
        return request

    def cancel(self, request: int) -> None:
        """Forget ``request``: it is skipped if not started, its reply dropped otherwise."""
        with self._lock:
            self._cancelled.add(request)

    def poll(self) -> list[SpeechReply]:
        """Return the replies finished since the last poll (cancelled ones left out)."""
        out: list[SpeechReply] = []
        while self._replies:
            reply = self._replies.popleft()
            with self._lock:
                if reply.request in self._cancelled:
                    self._cancelled.discard(reply.request)
                    continue
            out.append(reply)
        return out

    # ------------------------------------------------------------------ the thread
    def _run(self) -> None:
        try:
            synthesizer = self._open()
        except (WozError, OSError, ValueError) as exc:
            with self._lock:
                if self._state == _STARTING:
                    self._state = str(exc) or type(exc).__name__
            _log.warning("speech: %s", exc)
            self._drain()
            return
        with self._lock:
            if self._state == _STARTING:
                self._state = ""
            self._name = synthesizer.name
        try:
            while True:
                item = self._requests.get()
                if item is _STOP:
                    return
                assert isinstance(item, tuple)
                request, text, asked = item
                with self._lock:
                    skip = request in self._cancelled
                    if skip:
                        self._cancelled.discard(request)
                if not skip:
                    self._replies.append(self._synthesize(synthesizer, request, text, asked))
                with self._lock:
                    self._pending -= 1
        finally:
            synthesizer.close()

    def _drain(self) -> None:
        while True:
            item = self._requests.get()
            if item is _STOP:
                return
            with self._lock:
                self._pending -= 1

    def _synthesize(
        self, synthesizer: Synthesizer, request: int, text: str, asked: float
    ) -> SpeechReply:
        try:
            speech = synthesizer.synthesize(text).trimmed()
            samples = speech.samples.astype(np.float32) / np.float32(32768.0)
            clip = AudioClip.from_array(
                samples, speech.sample_rate_hz, rate_hz=self._rate, channels=self._channels
            )
            track = speech.track()
        except (WozError, OSError, ValueError) as exc:
            return SpeechReply(request, None, None, str(exc), time.perf_counter() - asked)
        return SpeechReply(request, clip, track, "", time.perf_counter() - asked)
