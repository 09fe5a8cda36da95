"""The microphone: a PortAudio input stream (python-sounddevice) feeding the speaking detector.

::

    PortAudio thread                         worker thread ("microphone …")
    callback(indata, frames, time, status)   every 5 ms: ring.read()
      t_end = now() − capture lag              └─▶ recorder, detector ──▶ readings (drain())
      ring.write(indata[:, 0], t_end)
      count status.input_overflow

The callback only copies the block into a preallocated :class:`~woz_app.devices.block_ring.
BlockRing` (about 2 s of audio) and stamps it: no locks, no logging, no allocation beyond the
slice views, nothing that can raise out of it.  The stamp is the desk clock when the callback
runs, less how long ago the block's last sample was captured (``time.currentTime −
time.inputBufferAdcTime − frames/rate`` when the host reports it, between 0 and 0.5 s;
otherwise nothing is subtracted), kept strictly increasing.  The stream is mono 16-bit
(PortAudio converts; a multi-channel device gives its first channel) at the device's default
rate unless told.  A block the worker has no room for is dropped and counted; a recording
gets silence in its place, so ``mic.wav`` keeps the timeline.

Device choice: ``device`` is a PortAudio index, a part of a device's name (as sounddevice
matches it: case-insensitive; several matches are an error), or ``None`` for the default
input.
:func:`input_devices` lists them for the desk.  A missing device, a device without inputs or
a missing PortAudio library raise :class:`~woz_app.devices.errors.DeviceOpenError`.

Device loss: with JACK, a stream whose server went away stops by itself, and ``stop``/``close``
on it then block forever (measured for output streams, see
:mod:`woz_app.audio.sounddevice_backend`).  The worker notices that the stream went inactive
and reports it in ``health().error``; :meth:`Microphone.stop` then abandons the stream instead
of closing it.

``sounddevice`` is imported when a microphone is made, not when this module is: importing it
initialises PortAudio.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from woz_app.devices.block_ring import BlockRing
from woz_app.devices.errors import DeviceOpenError
from woz_app.devices.mic_source import DEFAULT_CAPACITY, DEFAULT_STALE_AFTER_S, MicSource
from woz_app.devices.speech_detector import DetectorSettings

__all__ = ["InputDevice", "Microphone", "input_devices"]

_POLL_S = 0.005
_LOSS_CHECK_S = 0.25
_MAX_CAPTURE_LAG_S = 0.5


def _sd() -> Any:
    try:
        import sounddevice
    except OSError as exc:  # the PortAudio library itself is missing
        raise DeviceOpenError(f"microphone: no audio input ({exc})") from exc
    return sounddevice


@dataclass(frozen=True, slots=True)
class InputDevice:
    """A PortAudio device with inputs, as :func:`input_devices` lists it."""

    index: int
    name: str
    host_api: str
    channels: int
    default_rate_hz: int


def input_devices() -> list[InputDevice]:
    """Return the devices with at least one input channel, in PortAudio's order.

    Raises
    ------
    DeviceOpenError
        The PortAudio library is missing.
    """
    sd = _sd()
    apis = sd.query_hostapis()
    out = []
    for info in sd.query_devices():
        if int(info["max_input_channels"]) > 0:
            out.append(
                InputDevice(
                    index=int(info["index"]),
                    name=str(info["name"]),
                    host_api=str(apis[info["hostapi"]]["name"]),
                    channels=int(info["max_input_channels"]),
                    default_rate_hz=round(float(info["default_samplerate"])),
                )
            )
    return out


class Microphone(MicSource):
    """A live microphone (see the module docs).

    Parameters
    ----------
    device
        A PortAudio device index, a part of its name, or ``None`` (the default input).
    now
        The desk clock (s); called in the audio callback, so it must be cheap and
        thread-safe (``time.monotonic`` less an offset).
    sample_rate_hz
        ``None``: the device's default rate (a JACK server's own rate).
    blocksize
        Frames per callback; 0 (default) lets the host choose (JACK: its period).
    latency
        ``"low"`` (default), ``"high"`` or seconds, as sounddevice takes it.
    settings, capacity, stale_after_s
        As for :class:`~woz_app.devices.mic_source.MicSource`.
    ring_s
        Audio (s) the callback's ring holds before blocks are dropped.

    Raises
    ------
    DeviceOpenError
        No such input device, no input device at all, the format is refused, or PortAudio is
        missing; the message is one line with PortAudio's reason.
    """

    def __init__(
        self,
        device: int | str | None = None,
        *,
        now: Callable[[], float],
        sample_rate_hz: int | None = None,
        blocksize: int = 0,
        latency: float | str = "low",
        settings: DetectorSettings | None = None,
        capacity: int = DEFAULT_CAPACITY,
        stale_after_s: float = DEFAULT_STALE_AFTER_S,
        ring_s: float = 2.0,
    ) -> None:
        sd = _sd()
        which = "(the default input)" if device is None else repr(device)
        try:
            info = sd.query_devices(device, kind="input")
            if int(info["max_input_channels"]) < 1:
                raise ValueError(f"{info['name']!r} has no input channels")
            rate = int(sample_rate_hz or round(float(info["default_samplerate"])))
            api = str(sd.query_hostapis(info["hostapi"])["name"])
        except (sd.PortAudioError, ValueError, TypeError) as exc:
            raise DeviceOpenError(f"microphone {which}: {exc}".splitlines()[0]) from exc
        super().__init__(
            f"{api}: {info['name']}",
            rate,
            now,
            settings=settings,
            capacity=capacity,
            stale_after_s=stale_after_s,
        )
        self.device_index = int(info["index"])
        self._blocksize = blocksize
        self._latency = latency
        self._which = which
        self._ring = BlockRing(max(int(ring_s * rate), 8192))
        self._stream: Any = None
        self._device_overflows = 0  # written by the callback only
        self._callback_errors = 0  # written by the callback only
        self._last_stamp = -math.inf  # written by the callback only
        self._abandoned = False
        self._lost = threading.Event()
        self._capture_lag_s = 0.0

    @property
    def device_overflows(self) -> int:
        """Callbacks in which PortAudio reported lost input (``status.input_overflow``)."""
        return self._device_overflows

    @property
    def lost(self) -> bool:
        """Whether the stream stopped by itself while running (device or server gone)."""
        return self._lost.is_set()

    def _open(self) -> None:
        sd = _sd()
        self._ring = BlockRing(self._ring.capacity_frames)
        self._device_overflows = 0
        self._callback_errors = 0
        self._last_stamp = -math.inf
        self._lost.clear()
        try:
            stream = sd.InputStream(
                device=self.device_index,
                samplerate=self.sample_rate_hz,
                channels=1,
                dtype="int16",
                blocksize=self._blocksize,
                latency=self._latency,
                callback=self._callback,
            )
            stream.start()
        except (sd.PortAudioError, ValueError, TypeError) as exc:
            raise DeviceOpenError(f"microphone {self._which}: {exc}".splitlines()[0]) from exc
        self._stream = stream

    def _close(self) -> None:
        stream, self._stream = self._stream, None
        if stream is None:
            return
        if self._lost.is_set() or not bool(stream.active):
            self._abandon()
            return
        try:
            stream.abort()
            stream.close()
        except _sd().PortAudioError as exc:
            self._set_error(f"closing the input stream: {exc}".splitlines()[0])

    def _abandon(self) -> None:
        """Stop using a lost stream without calling into PortAudio (which would block)."""
        sd = _sd()
        handler = getattr(sd, "_exit_handler", None)
        if handler is not None and not self._abandoned:
            import atexit

            atexit.unregister(handler)
        self._abandoned = True

    def _run(self, stop: threading.Event) -> None:
        ring = self._ring
        seen = {"overflow": 0, "device_overflow": 0, "callback_error": 0}
        since_check = 0.0
        while not stop.wait(_POLL_S):
            for block in ring.read():
                self._block(block.samples, block.t_end, block.lost_before)
            # the callback's counters only grow; count what is new since the last look
            for reason, total in (
                ("overflow", ring.blocks_lost),
                ("device_overflow", self._device_overflows),
                ("callback_error", self._callback_errors),
            ):
                if total != seen[reason]:
                    self._drop(reason, total - seen[reason])
                    seen[reason] = total
            since_check += _POLL_S
            if since_check >= _LOSS_CHECK_S:
                since_check = 0.0
                stream = self._stream
                if stream is not None and not bool(stream.active):
                    self._lost.set()
                    self._set_error("the input stream stopped (device or JACK server gone?)")
                    return

    def _callback(self, indata: Any, frames: int, time: Any, status: Any) -> None:
        try:
            t_end = self._now()
            adc = time.inputBufferAdcTime
            if adc > 0.0:
                lag = time.currentTime - adc - frames / self.sample_rate_hz
                if 0.0 <= lag <= _MAX_CAPTURE_LAG_S:
                    t_end -= lag
            if t_end <= self._last_stamp:  # keep the stamps increasing through lag jitter
                t_end = self._last_stamp + 1e-6
            self._last_stamp = t_end
            if status.input_overflow:
                self._device_overflows += 1
            self._ring.write(indata[:, 0], t_end)
        except Exception:  # the audio callback must survive anything (house rule 15)
            self._callback_errors += 1
