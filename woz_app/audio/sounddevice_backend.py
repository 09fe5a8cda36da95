"""The device backend: a PortAudio output stream (python-sounddevice) driving the engine.

``sounddevice`` is imported when a backend is made, not when this module is: importing it
initialises PortAudio, which is an import-time side effect no other module should pay for.

The callback is small: it turns PortAudio's timing into the output latency of this buffer
(``time.outputBufferDacTime − time.currentTime``; where a host reports no DAC time, the
stream's own ``latency``), reads the underflow flag, and hands over to
:meth:`~woz_app.audio.stream_core.StreamCore.process`.

Device loss: when the device goes away (or the JACK server dies), PortAudio marks the stream
inactive without calling ``finished_callback``, and — measured with JACK — ``stop``, ``abort`` and
``close`` on that stream then block forever, and so does PortAudio's own clean-up at interpreter
exit.  So :meth:`SoundDeviceBackend.lost` only *reads* ``stream.active``; :meth:`stop` on a lost
stream abandons it without calling into PortAudio, and unregisters sounddevice's exit handler
(which would hang the program's exit) once a stream has been abandoned.
"""

from __future__ import annotations

import atexit
import logging
import threading
from typing import Any

from woz_app.audio.errors import AudioDeviceError
from woz_app.audio.stream_core import ProcessFn

__all__ = ["SoundDeviceBackend", "describe_devices", "find_output_device"]

_log = logging.getLogger(__name__)


def _sd() -> Any:
    try:
        import sounddevice
    except OSError as exc:  # the PortAudio library itself is missing
        raise AudioDeviceError(f"no audio output: {exc}") from exc
    return sounddevice


def describe_devices() -> str:
    """Return sounddevice's table of devices (as ``python -m sounddevice`` prints it)."""
    return str(_sd().query_devices())


def find_output_device(host_api: str) -> int | None:
    """Return the index of the first output device of a host API named like ``host_api``.

    ``host_api`` is matched case-insensitively as a substring (``"jack"`` finds "JACK Audio
    Connection Kit"); ``None`` if there is none.
    """
    sd = _sd()
    needle = host_api.lower()
    for api in sd.query_hostapis():
        if needle in str(api["name"]).lower():
            for index in api["devices"]:
                if sd.query_devices(index)["max_output_channels"] > 0:
                    return int(index)
    return None


class SoundDeviceBackend:
    """Play through a PortAudio output device.

    Parameters
    ----------
    device
        A device index or name substring as sounddevice accepts it; ``None``: the default
        output device.
    sample_rate_hz
        ``None``: the device's default rate (a JACK server's own rate).
    channels
        1 or 2, reduced to what the device has.
    blocksize
        Frames per callback; 0 (default) lets the host choose, which gives the lowest latency
        with JACK (the server's period).
    latency
        ``"low"`` (default), ``"high"`` or seconds, as sounddevice takes it.

    Raises
    ------
    AudioDeviceError
        No such device, no output device at all, or the format is refused; the message is
        PortAudio's reason.
    """

    def __init__(
        self,
        device: int | str | None = None,
        *,
        sample_rate_hz: int | None = None,
        channels: int = 2,
        blocksize: int = 0,
        latency: float | str = "low",
    ) -> None:
        sd = _sd()
        self._process: ProcessFn | None = None
        self._started = False
        self._stopping = False
        self._abandoned = False
        self._finished = threading.Event()
        try:
            info = sd.query_devices(device, kind="output")
            rate = int(sample_rate_hz or round(float(info["default_samplerate"])))
            chans = max(1, min(channels, int(info["max_output_channels"])))
            self._stream = sd.OutputStream(
                device=device if device is not None else info["index"],
                samplerate=rate,
                channels=chans,
                dtype="float32",
                blocksize=blocksize,
                latency=latency,
                callback=self._callback,
                finished_callback=self._finished.set,
            )
        except (sd.PortAudioError, ValueError, TypeError) as exc:
            which = "(the default device)" if device is None else repr(device)
            raise AudioDeviceError(f"audio output {which}: {exc}") from exc
        api = sd.query_hostapis(info["hostapi"])["name"]
        self._name = f"{api}: {info['name']}"
        self._rate = int(self._stream.samplerate)
        self._channels = int(self._stream.channels)
        self._blocksize = int(self._stream.blocksize)
        self._latency_s = float(self._stream.latency)

    @property
    def name(self) -> str:
        """Host API and device name."""
        return self._name

    @property
    def sample_rate_hz(self) -> int:
        """The stream's rate (Hz)."""
        return self._rate

    @property
    def channels(self) -> int:
        """Output channels."""
        return self._channels

    @property
    def blocksize(self) -> int:
        """Frames per callback asked for (0: the host's choice)."""
        return self._blocksize

    @property
    def nominal_latency_s(self) -> float:
        """The output latency PortAudio reports for the stream (``stream.latency``, s)."""
        return self._latency_s

    def start(self, process: ProcessFn) -> None:
        """Start the stream; ``process`` runs on PortAudio's thread from now on."""
        self._process = process
        try:
            self._stream.start()
        except _sd().PortAudioError as exc:
            self._process = None
            raise AudioDeviceError(f"audio output {self._name}: cannot start: {exc}") from exc
        self._started = True

    def lost(self) -> bool:
        """Whether the stream stopped by itself after :meth:`start` (device or server gone)."""
        if not self._started or self._stopping or self._abandoned:
            return self._abandoned
        return self._finished.is_set() or not bool(self._stream.active)

    def stop(self) -> None:
        """Stop and close the stream; a lost stream is abandoned instead (see module docs)."""
        if self._stopping or self._abandoned:
            return
        if self._started and self.lost():
            self.abandon()
            return
        self._stopping = True
        self._process = None
        self._stream.abort()
        self._stream.close()

    def abandon(self) -> None:
        """Stop using a lost stream without calling into PortAudio (which would block)."""
        self._abandoned = True
        self._process = None
        sd = _sd()
        handler = getattr(sd, "_exit_handler", None)
        if handler is not None:
            atexit.unregister(handler)
            _log.info("audio: PortAudio's exit clean-up is skipped after a lost stream")

    def _callback(self, outdata: Any, frames: int, time: Any, status: Any) -> None:
        process = self._process
        if process is None:
            outdata.fill(0)
            return
        try:
            dac = time.outputBufferDacTime
            now = time.currentTime
            latency = dac - now if dac > 0.0 and dac >= now else self._latency_s
            underflow = bool(status.output_underflow)
        except Exception:  # the audio callback must survive anything (house rule 15)
            latency, underflow = self._latency_s, False
        process(outdata, frames, latency, underflow)  # catches its own errors
