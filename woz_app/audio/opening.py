"""Opening an engine on the output device, or on the null backend when there is none."""

from __future__ import annotations

from typing import Any

from woz_app.audio.engine import AudioEngine
from woz_app.audio.errors import AudioDeviceError
from woz_app.audio.events import AudioState
from woz_app.audio.null_backend import NullBackend
from woz_app.audio.sounddevice_backend import SoundDeviceBackend

__all__ = ["open_engine"]


def open_engine(
    device: int | str | None = None,
    *,
    sample_rate_hz: int | None = None,
    channels: int = 2,
    blocksize: int = 0,
    latency: float | str = "low",
    fallback: bool = True,
    **engine_options: Any,
) -> AudioEngine:
    """Open a started engine on an output device, or on the null backend if there is none.

    Parameters
    ----------
    device, sample_rate_hz, channels, blocksize, latency
        See :class:`~woz_app.audio.sounddevice_backend.SoundDeviceBackend`.
    fallback
        When the device cannot be opened or started: ``True`` (default) plays silently on a
        :class:`~woz_app.audio.null_backend.NullBackend` (``sample_rate_hz`` or 48 kHz), state
        ``NO_DEVICE``, with the reason as the first warning of :meth:`AudioEngine.poll`;
        ``False`` raises.
    engine_options
        Passed to :class:`AudioEngine` (``now``, ``max_voices``, ``fade_s`` …).

    Raises
    ------
    AudioDeviceError
        Only with ``fallback=False``.
    """
    try:
        backend = SoundDeviceBackend(
            device,
            sample_rate_hz=sample_rate_hz,
            channels=channels,
            blocksize=blocksize,
            latency=latency,
        )
    except AudioDeviceError as exc:
        if not fallback:
            raise
        reason = f"{exc}; playing silently (null backend)"
    else:
        engine = AudioEngine(backend, **engine_options)
        try:
            return engine.start()
        except AudioDeviceError as exc:
            engine.close()
            if not fallback:
                raise
            reason = f"{exc}; playing silently (null backend)"
    null = NullBackend(sample_rate_hz or 48_000, channels, blocksize or 256)
    engine = AudioEngine(null, state=AudioState.NO_DEVICE, warnings=(reason,), **engine_options)
    return engine.start()
