"""What the audio engine reports to its owner: clip starts and ends, warnings, health."""

from __future__ import annotations

import enum
from dataclasses import dataclass

from woz_app.audio.mixer import EndReason

__all__ = [
    "AudioEvent",
    "AudioState",
    "AudioStats",
    "AudioWarning",
    "ClipEnded",
    "ClipStarted",
    "EndReason",
]


@dataclass(frozen=True, slots=True)
class ClipStarted:
    """A clip's first sample went to the device.

    Attributes
    ----------
    handle
        What :meth:`~woz_app.audio.engine.AudioEngine.play` returned.
    t
        Session time (s) at which the first sample is heard: the callback's time plus the
        device's output latency, filtered by the playback clock.  This is the time of an
        ``utterance_start`` event.
    position
        Stream position of the first sample.
    callback_t
        Session time of the callback that mixed the first sample (before the output latency).
    trigger_t
        Session time of the :meth:`~woz_app.audio.engine.AudioEngine.play` call.
    """

    handle: int
    t: float
    position: int
    callback_t: float
    trigger_t: float


@dataclass(frozen=True, slots=True)
class ClipEnded:
    """A clip stopped sounding (or never started).

    Attributes
    ----------
    handle
        What :meth:`~woz_app.audio.engine.AudioEngine.play` returned.
    t
        Session time (s) at which the silence after it is heard (its last sample, or the end
        of its fade, has just played); for a clip that never started, the time it was dropped.
    position
        Stream position just after its last sample.
    reason
        Finished, interrupted (faded out), panic (cut at once) or dropped (never started).
    played_s
        Seconds of the clip that were played (0 for a dropped clip).
    """

    handle: int
    t: float
    position: int
    reason: EndReason
    played_s: float


@dataclass(frozen=True, slots=True)
class AudioWarning:
    """Something went wrong with the audio output and was survived (log it, show it).

    Attributes
    ----------
    t
        Session time the engine noticed it.
    message
        One line for the log and the operator.
    """

    t: float
    message: str


AudioEvent = ClipStarted | ClipEnded | AudioWarning
"""Anything :meth:`~woz_app.audio.engine.AudioEngine.poll` returns."""


class AudioState(enum.Enum):
    """The health of the audio output, as the operator's desk should show it."""

    OK = "ok"
    """Playing through a device."""
    NO_DEVICE = "no device"
    """No device could be opened: running on the silent null backend."""
    DEVICE_LOST = "device lost"
    """The device went away during the session: running on the silent null backend."""


@dataclass(frozen=True, slots=True)
class AudioStats:
    """A snapshot of the engine's counters and measurements.

    Attributes
    ----------
    backend
        A readable name of the backend playing now (``"null"`` when silent).
    state
        See :class:`AudioState`.
    sample_rate_hz, channels
        The stream's format.
    output_latency_s
        The output latency of the last buffer (callback to DAC), seconds.
    callbacks, underflows, callback_errors
        Buffers processed, underflows flagged by the host, exceptions caught in the callback.
    lost_records
        Clock or event records the owner read too late to see (polled too rarely).
    callback_us_p50, callback_us_p99, callback_us_max
        Duration of the callback's work over the latest 4096 buffers, microseconds
        (``nan`` before the first).
    clock_rate_hz
        The playback clock's estimate of the device's true rate in session seconds.
    clock_resets
        Times the playback clock restarted (a stall, a new backend).
    """

    backend: str
    state: AudioState
    sample_rate_hz: int
    channels: int
    output_latency_s: float
    callbacks: int
    underflows: int
    callback_errors: int
    lost_records: int
    callback_us_p50: float
    callback_us_p99: float
    callback_us_max: float
    clock_rate_hz: float
    clock_resets: int
