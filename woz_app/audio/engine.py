"""The audio engine: the owner's side of playback (the Qt main thread in live use).

::

    owner thread                                   audio thread (callback)
    play(clip) ── (PLAY, handle, samples) ──deque──▶ Mixer.render: mix, emit events
    interrupt / stop_all / panic ──────────deque──▶
    poll() ◀── events (started/ended at positions) ─ring── StreamCore.process
           ◀── observations (position, heard_t) ────ring── (once per buffer)
           ─▶ PlaybackClock (DLL): position ↔ session time heard
           ─▶ ClipStarted / ClipEnded / AudioWarning for the controller and the log

The stream's sample position is the master clock: :meth:`AudioEngine.clip_time` tells how much
of a clip has been *heard* at a session time, which is what the viseme and gesture tracks of an
utterance should be sampled at.

Failures are survived and reported as :class:`~woz_app.audio.events.AudioWarning` (and logged):
underflows and callback errors are counted by the callback and reported by :meth:`poll`; a device
that goes away is replaced by the silent :class:`~woz_app.audio.null_backend.NullBackend`, so the
clock, the clips' ends and the session go on.  :func:`~woz_app.audio.opening.open_engine` falls
back to the null backend when no device can be opened at all.
"""

from __future__ import annotations

import collections
import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from woz_app.audio.backend import AudioBackend
from woz_app.audio.clip import AudioClip
from woz_app.audio.clock import PlaybackClock
from woz_app.audio.errors import AudioError, VoicesBusyError
from woz_app.audio.events import (
    AudioEvent,
    AudioState,
    AudioStats,
    AudioWarning,
    ClipEnded,
    ClipStarted,
)
from woz_app.audio.health import HealthWatch
from woz_app.audio.mixer import Command, EndReason, EventKind
from woz_app.audio.null_backend import NullBackend
from woz_app.audio.stream_core import StreamCore

__all__ = ["DEFAULT_FADE_S", "AudioEngine"]

_log = logging.getLogger(__name__)

DEFAULT_FADE_S = 0.05
"""The fade-out of an interrupted clip (s)."""
_FINISHED_KEPT = 256


@dataclass(slots=True)
class _Record:
    """The owner's view of one clip it sent."""

    clip: AudioClip | None
    frames: int
    trigger_t: float
    start_position: int | None = None
    end_position: int | None = None


class AudioEngine:
    """Play prepared clips through a backend, with the stream as the master clock.

    Parameters
    ----------
    backend
        What drives the callback (:class:`~woz_app.audio.sounddevice_backend.SoundDeviceBackend`
        or :class:`~woz_app.audio.null_backend.NullBackend`); the engine owns it from now on.
    now
        The session clock in seconds (default :func:`time.perf_counter`).  It is read on the
        audio thread once per buffer, so it must be cheap and never raise (e.g.
        ``SessionClock.now`` once the clock is started).
    max_voices
        Clips that can sound at once (default 16).
    fade_s
        Fade-out of an interrupted clip (default 50 ms).
    stall_s
        Warn when no buffer was processed for this long while running (default 0.5 s).
    clock_phase_time_s
        Time constant of the playback clock's phase filter (see
        :class:`~woz_app.audio.clock.PlaybackClock`).
    state
        The state to report while this backend plays (``NO_DEVICE`` for a fallback null).
    warnings
        Warnings to report at the first :meth:`poll` (e.g. why the fallback was needed).

    Notes
    -----
    Every method is for the owner's thread only.  Use as a context manager, or call
    :meth:`start` and :meth:`close`.
    """

    def __init__(
        self,
        backend: AudioBackend,
        *,
        now: Callable[[], float] | None = None,
        max_voices: int = 16,
        fade_s: float = DEFAULT_FADE_S,
        stall_s: float = 0.5,
        clock_phase_time_s: float = 0.25,
        state: AudioState = AudioState.OK,
        warnings: tuple[str, ...] = (),
    ) -> None:
        if not fade_s > 0:
            raise ValueError("fade_s must be positive")
        self._now = now if now is not None else time.perf_counter
        self._backend = backend
        self._rate = backend.sample_rate_hz
        self._channels = backend.channels
        self._core = StreamCore(
            self._rate,
            self._channels,
            self._now,
            max_voices=max_voices,
            fade_frames=max(1, round(fade_s * self._rate)),
        )
        self._clock = PlaybackClock(self._rate, phase_time_s=clock_phase_time_s)
        self._max_voices = max_voices
        self._stall_s = stall_s
        self._state = state
        self._records: dict[int, _Record] = {}
        self._finished: collections.OrderedDict[int, _Record] = collections.OrderedDict()
        self._graveyard: list[tuple[int, AudioClip]] = []
        self._pending: list[AudioEvent] = []
        self._next_handle = 1
        self._started = False
        self._closed = False
        self._latency_s = backend.nominal_latency_s
        self._health = HealthWatch(stall_s)
        for message in warnings:
            self._warn(self._safe_now(), message)

    # ---------------------------------------------------------------- lifecycle
    def start(self) -> AudioEngine:
        """Start the backend; return ``self``.

        Raises
        ------
        AudioDeviceError
            The device refused to start (use :func:`open_engine` to fall back instead).
        """
        if self._started or self._closed:
            raise AudioError("the audio engine was already started")
        self._backend.start(self._core.process)
        self._started = True
        self._health.restart(self._core.callbacks, self._safe_now())
        return self

    def close(self) -> None:
        """Stop the backend (no callback runs after this returns); idempotent."""
        if self._closed:
            return
        self._closed = True
        self._backend.stop()
        self._graveyard.clear()
        self._records.clear()

    def __enter__(self) -> AudioEngine:
        return self.start() if not self._started else self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ---------------------------------------------------------------- properties
    @property
    def sample_rate_hz(self) -> int:
        """The stream's rate: clips must be prepared at it (:func:`~woz_app.audio.load_clip`)."""
        return self._rate

    @property
    def channels(self) -> int:
        """Output channels (1 or 2)."""
        return self._channels

    @property
    def state(self) -> AudioState:
        """See :class:`~woz_app.audio.events.AudioState`."""
        return self._state

    @property
    def backend_name(self) -> str:
        """The name of the backend playing now."""
        return self._backend.name

    @property
    def backend(self) -> AudioBackend:
        """The backend playing now (it changes when a lost device is replaced)."""
        return self._backend

    # ---------------------------------------------------------------- commands
    def play(self, clip: AudioClip, *, gain: float = 1.0) -> int:
        """Queue ``clip`` to start at the next buffer; return its handle.

        The clip's :class:`~woz_app.audio.events.ClipStarted` (with the time its first sample
        is heard) and :class:`~woz_app.audio.events.ClipEnded` come from :meth:`poll`.

        Raises
        ------
        AudioError
            The engine is not running, the clip is at another rate, or has more channels than
            the stream, or ``gain`` is negative or not finite.
        VoicesBusyError
            All ``max_voices`` voices are playing.
        """
        self._check_running()
        if clip.sample_rate_hz != self._rate:
            raise AudioError(
                f"{clip.source or 'audio clip'}: prepared at {clip.sample_rate_hz} Hz, "
                f"the stream runs at {self._rate} Hz"
            )
        if clip.channels > self._channels:
            raise AudioError(
                f"{clip.source or 'audio clip'}: {clip.channels} channels, "
                f"the stream has {self._channels}"
            )
        if not (math.isfinite(gain) and gain >= 0):
            raise AudioError(f"gain must be finite and not negative, got {gain}")
        self._sync()
        if len(self._records) >= self._max_voices:
            raise VoicesBusyError(f"all {self._max_voices} audio voices are playing")
        handle = self._next_handle
        self._next_handle += 1
        self._records[handle] = _Record(clip, clip.frames, self._now())
        self._core.mixer.send((Command.PLAY, handle, clip.samples, float(gain)))
        return handle

    def interrupt(self, handle: int) -> bool:
        """Fade the clip ``handle`` out (``fade_s``); return whether it was still playing."""
        self._check_running()
        if handle not in self._records:
            return False
        self._core.mixer.send((Command.INTERRUPT, handle, None, 0.0))
        return True

    def stop_all(self) -> None:
        """Fade every playing clip out (``fade_s``)."""
        self._check_running()
        self._core.mixer.send((Command.INTERRUPT_ALL, 0, None, 0.0))

    def panic(self) -> None:
        """Silence everything at the next buffer, without a fade.

        Sound already handed to the device (the output latency) still plays: with JACK's
        dummy server at 256 frames that is about 11 ms, plus at most one buffer.
        """
        self._check_running()
        self._core.mixer.send((Command.PANIC, 0, None, 0.0))

    def _check_running(self) -> None:
        if not self._started or self._closed:
            raise AudioError("the audio engine is not running")

    # ---------------------------------------------------------------- the clock
    def clip_time(self, handle: int, t: float | None = None) -> float | None:
        """Seconds of clip ``handle`` heard by session time ``t`` (default: now).

        This is the master clock for the clip's viseme and gesture tracks.  ``None`` while
        its first sample has not been heard yet (or for an unknown handle); after the clip
        ended, the seconds it played (a finished clip: its duration).
        """
        self._sync()
        record = self._records.get(handle) or self._finished.get(handle)
        if record is None or record.start_position is None:
            return None
        t = self._now() if t is None else t
        raw = self._clock.position_at(t)
        p = self._clock.heard_position(t)
        if raw is None or p is None or raw < record.start_position:
            return None
        end = record.end_position
        if end is None:
            end = record.start_position + record.frames
        return (min(p, end) - record.start_position) / self._rate

    def heard_position(self, t: float | None = None) -> float | None:
        """Return the stream position heard at ``t`` (default: now); ``None`` before any buffer.

        Never decreasing for non-decreasing ``t``; held while the stream stalls.
        """
        self._sync()
        return self._clock.heard_position(self._now() if t is None else t)

    def time_of_position(self, position: float) -> float | None:
        """Return the session time stream sample ``position`` is (or was) heard."""
        self._sync()
        return self._clock.time_of(position)

    # ---------------------------------------------------------------- reporting
    def poll(self) -> list[AudioEvent]:
        """Return what happened since the last poll: clip starts and ends, warnings.

        Call it every frame tick.  It also notices a lost device and moves playback to the
        null backend (reported as a warning; :attr:`state` becomes ``DEVICE_LOST``).
        """
        self._sync()
        if self._started and not self._closed:
            self._check_health()
        events, self._pending = self._pending, []
        return events

    def stats(self) -> AudioStats:
        """Return a snapshot of the counters and measurements (see :class:`AudioStats`)."""
        self._sync()
        core = self._core
        durations = core.callback_durations_us()
        if durations.size:
            p50, p99 = (float(v) for v in np.percentile(durations, [50, 99]))
            worst = float(durations.max())
        else:
            p50 = p99 = worst = math.nan
        return AudioStats(
            backend=self._backend.name,
            state=self._state,
            sample_rate_hz=self._rate,
            channels=self._channels,
            output_latency_s=self._latency_s,
            callbacks=core.callbacks,
            underflows=core.underflows,
            callback_errors=core.errors,
            lost_records=core.events.lost + core.observations.lost,
            callback_us_p50=p50,
            callback_us_p99=p99,
            callback_us_max=worst,
            clock_rate_hz=self._clock.rate_hz,
            clock_resets=self._clock.resets,
        )

    # ---------------------------------------------------------------- internals
    def _safe_now(self) -> float:
        try:
            return self._now()
        except Exception:  # a session clock not started yet: report at time 0
            return 0.0

    def _warn(self, t: float, message: str) -> None:
        _log.warning("%s", message)
        self._pending.append(AudioWarning(t, message))

    def _sync(self) -> None:
        core = self._core
        # Events up to here; the observations drained next then cover (nearly) all of their
        # buffers, and a start without its own buffer's observation is extrapolated by one.
        events_upto = core.events.written
        for position, frames, heard_t, callback_t, jump in core.observations.drain().tolist():
            self._clock.observe(
                position, int(frames), heard_t, not_before=callback_t, discontinuity=jump != 0.0
            )
            self._latency_s = heard_t - callback_t
        for kind, handle, position, reason, callback_t in core.events.drain(events_upto).tolist():
            self._on_event(int(kind), int(handle), int(position), int(reason), callback_t)
        # A clip's samples may be dropped once a callback has finished since its end was read,
        # so the last reference never goes away on the audio thread.
        if self._graveyard:
            done = core.callbacks
            self._graveyard = [(c, clip) for c, clip in self._graveyard if c >= done]

    def _on_event(
        self, kind: int, handle: int, position: int, reason: int, callback_t: float
    ) -> None:
        record = self._records.get(handle)
        if record is None:
            return
        if kind == EventKind.STARTED:
            record.start_position = position
            t = self._heard_t(position, callback_t, buffer_start=True)
            self._pending.append(ClipStarted(handle, t, position, callback_t, record.trigger_t))
            return
        record.end_position = position
        if record.start_position is None:
            t, played = callback_t, 0.0
        else:
            t = self._heard_t(position, callback_t, buffer_start=False)
            played = (position - record.start_position) / self._rate
        self._pending.append(ClipEnded(handle, t, position, EndReason(reason), played))
        del self._records[handle]
        if record.clip is not None:
            self._graveyard.append((self._core.callbacks, record.clip))
            record.clip = None
        self._finished[handle] = record
        while len(self._finished) > _FINISHED_KEPT:
            self._finished.popitem(last=False)

    def _heard_t(self, position: int, callback_t: float, *, buffer_start: bool) -> float:
        # The filtered clock, kept within what the callback that mixed the sample allows: not
        # before it ran, and (for the buffer's first sample) not after it ran plus the latency.
        heard = self._clock.time_of(position)
        if heard is None:
            return callback_t + self._latency_s
        heard = max(heard, callback_t)
        return min(heard, callback_t + self._latency_s) if buffer_start else heard

    def _check_health(self) -> None:
        t = self._safe_now()
        for message in self._health.check(self._core, self._backend.name, t):
            self._warn(t, message)
        if self._backend.lost():
            self._fail_over(t)

    def _fail_over(self, t: float) -> None:
        old = self._backend
        old.stop()
        playing = len(self._records)
        self._backend = NullBackend(self._rate, self._channels, old.blocksize or 256, latency_s=0.0)
        self._backend.start(self._core.process)
        self._state = AudioState.DEVICE_LOST
        self._health.restart(self._core.callbacks, t)
        self._warn(
            t,
            f"audio device lost ({old.name}): going on silently with the null backend; "
            f"{playing} clip(s) keep their timing",
        )
