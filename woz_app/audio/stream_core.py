"""What every backend's callback runs: mix one buffer, note when it will be heard, count.

:meth:`StreamCore.process` is the whole of the audio thread's work, whichever backend drives it
(a PortAudio stream, the null backend's thread, or a test stepping it by hand):

1. read the session clock once (the callback's time);
2. mix the buffer (:meth:`~woz_app.audio.mixer.Mixer.render`), in chunks of at most
   ``max_frames`` if the host hands over a bigger one;
3. write the observation ``(position, frames, heard_t, callback_t, underflow)`` to a ring for
   the owner's :class:`~woz_app.audio.clock.PlaybackClock`, where
   ``heard_t = callback_t + latency_s`` (an underflow marks a discontinuity of the clock);
4. advance the stream position and the plain-int counters the owner reads.

Nothing here allocates sample memory, takes a lock, logs or does I/O.  Any exception is caught
(this is one of the three places house style allows a broad catch): the buffer is zeroed, the
error is counted and kept for the owner to log, and the stream goes on.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from woz_app.audio.mixer import Mixer
from woz_app.audio.ring import RecordRing

__all__ = ["ProcessFn", "StreamCore"]

ProcessFn = Callable[[npt.NDArray[np.float32], int, float, bool], None]
"""``process(out, frames, latency_s, underflow)``: what a backend calls once per buffer."""

_DURATIONS = 4096


class StreamCore:
    """The callback-side state of an audio engine.

    Parameters
    ----------
    sample_rate_hz, channels
        The stream's format.
    now
        The session clock, seconds (read once per buffer on the audio thread; must not block).
    max_frames
        Largest chunk mixed at once; bigger host buffers are mixed in several chunks.
    max_voices, fade_frames
        See :class:`~woz_app.audio.mixer.Mixer`.
    """

    def __init__(
        self,
        sample_rate_hz: int,
        channels: int,
        now: Callable[[], float],
        *,
        max_frames: int = 4096,
        max_voices: int = 16,
        fade_frames: int,
    ) -> None:
        self.sample_rate_hz = sample_rate_hz
        self.channels = channels
        self.max_frames = max_frames
        self._now = now
        self.events = RecordRing(1024, 5)
        """Mixer events ``(kind, handle, position, reason, callback_t)``."""
        self.observations = RecordRing(1024, 5)
        """Clock observations ``(position, frames, heard_t, callback_t, underflow)``."""
        self.mixer = Mixer(
            channels,
            max_frames,
            max_voices=max_voices,
            fade_frames=fade_frames,
            events=self.events,
        )
        self.position = 0
        """Frames rendered since the stream began (the stream's sample clock)."""
        self.callbacks = 0
        """Buffers processed (incremented last, after everything else of the buffer)."""
        self.underflows = 0
        """Buffers the host flagged as preceded by an output underflow."""
        self.errors = 0
        """Buffers in which an exception was caught (the buffer was zeroed)."""
        self.last_error: BaseException | None = None
        """The latest exception caught, for the owner to log."""
        self.last_callback_t = -1.0
        """Session time of the latest buffer (``-1`` before the first)."""
        self._durations_ns = np.zeros(_DURATIONS, dtype=np.int64)

    def process(
        self, out: npt.NDArray[np.float32], frames: int, latency_s: float, underflow: bool
    ) -> None:
        """Mix one host buffer into ``out[:frames]`` (see the module docstring)."""
        start_ns = time.perf_counter_ns()
        try:
            t = self._now()
            if underflow:
                self.underflows += 1
            done = 0
            position = self.position
            while done < frames:
                n = min(frames - done, self.max_frames)
                self.mixer.render(out[done : done + n], n, position + done, t)
                done += n
            self.observations.push5(position, frames, t + latency_s, t, 1.0 if underflow else 0.0)
            self.position = position + frames
            self.last_callback_t = t
        except Exception as exc:  # the audio callback must survive anything (house rule 15)
            out.fill(0.0)
            self.position += frames
            self.errors += 1
            self.last_error = exc
        self._durations_ns[self.callbacks % _DURATIONS] = time.perf_counter_ns() - start_ns
        self.callbacks += 1

    def callback_durations_us(self) -> npt.NDArray[np.float64]:
        """Return how long the latest (up to 4096) calls of :meth:`process` took, in µs."""
        n = min(self.callbacks, _DURATIONS)
        return self._durations_ns[:n].astype(np.float64) / 1e3
