"""A microphone that plays a sound file or an array through the speaking detector.

For tests, for piloting on a machine without an input device, and for re-running the
detector over a recorded ``mic.wav``: a :class:`FileMicrophone` cuts its samples into blocks
of ``block_s`` and hands them to the same worker, detector and recorder as the live
:class:`~woz_app.devices.microphone.Microphone`.

Time: the block ending at sample ``k`` is stamped ``t_start + k / rate``, where ``t_start`` is
the desk clock when the source started: the file's own timeline, so the intervals found can
be compared with the file.  The worker paces the blocks by the desk clock at ``speed`` times
real time (1: as a live microphone; ``math.inf``: as fast as the consumer drains, never
dropping a reading — a file can wait, a microphone cannot).  At a speed other than 1 the
stamps run ahead of (or behind) the desk clock.  With ``loop`` the file starts over, on the
same timeline; without it the source ends after the last block (:attr:`FileMicrophone.done`;
a final partial block is dropped).

A file is read under the input limits (:mod:`woz_app.limits`): its size (``max_audio_mb``),
duration (``max_duration_s``) and decoded size (``max_array_mb``) are checked from the header
before any sample is decoded.
"""

from __future__ import annotations

import io
import math
import threading
from collections.abc import Callable
from pathlib import Path

import numpy as np
import numpy.typing as npt
import soundfile as sf

from woz_app.devices.mic_source import DEFAULT_CAPACITY, DEFAULT_STALE_AFTER_S, MicSource
from woz_app.devices.speech_detector import DetectorSettings
from woz_app.errors import InputFileError
from woz_app.limits import Limits, current_limits
from woz_app.safe_files import read_bytes

__all__ = ["ACCEPTED_FORMATS", "FileMicrophone", "load_samples"]

ACCEPTED_FORMATS = frozenset({"WAV", "WAVEX", "RF64", "FLAC", "OGG"})
"""libsndfile container names accepted: WAV (also WAVE_FORMAT_EXTENSIBLE and RF64), FLAC, Ogg."""
MAX_CHANNELS = 64
"""The most channels accepted in a file (mixed down to mono)."""
MAX_SAMPLE_RATE_HZ = 768_000
"""The highest sample rate accepted in a file (Hz)."""
_BACKPRESSURE_WAIT_S = 0.002


def _to_int16(samples: npt.ArrayLike, name: str) -> npt.NDArray[np.int16]:
    """Mono int16 from ``(frames,)`` or ``(frames, channels)`` int16 or floats in [-1, 1]."""
    x = np.asarray(samples)
    if x.ndim == 1:
        x = x[:, None]
    if x.ndim != 2 or x.shape[0] == 0 or x.shape[1] == 0:
        raise ValueError(f"{name}: no audio frames (shape {x.shape})")
    if x.dtype == np.int16:
        mono = x[:, 0] if x.shape[1] == 1 else x.mean(axis=1)
    elif np.issubdtype(x.dtype, np.floating):
        if not np.isfinite(x).all():
            raise ValueError(f"{name}: holds samples that are NaN or infinite")
        mono = (x[:, 0] if x.shape[1] == 1 else x.mean(axis=1)) * 32768.0
    else:
        raise ValueError(f"{name}: samples must be int16 or floats in [-1, 1], not {x.dtype}")
    out: npt.NDArray[np.int16] = np.clip(np.rint(mono), -32768, 32767).astype(np.int16)
    return out


def load_samples(
    path: Path | str,
    *,
    folder: Path | str | None = None,
    limits: Limits | None = None,
) -> tuple[npt.NDArray[np.int16], int]:
    """Read a WAV, FLAC or Ogg file as mono int16 samples and its rate.

    Raises
    ------
    InputFileError
        Missing, not a regular file, outside ``folder``, not a sound file of an accepted
        format, an insane header (rate, channels, no frames) or undecodable data.
    InputLimitError
        The file, its duration or its decoded size is over a limit.
    """
    lim = limits if limits is not None else current_limits()
    data = read_bytes(path, "max_audio_mb", folder=folder, what="microphone file", limits=lim)
    try:
        with sf.SoundFile(io.BytesIO(data)) as f:
            fmt, rate, channels, frames = f.format, f.samplerate, f.channels, f.frames
            _check_header(path, fmt, rate, channels, frames, lim)
            # float32 keeps 16-bit files exact (v / 32768) and scales like _to_int16
            decoded = f.read(frames=frames, dtype="float32", always_2d=True)
    except (sf.SoundFileError, RuntimeError, EOFError) as exc:
        reason = getattr(exc, "error_string", None) or type(exc).__name__
        raise InputFileError(f"{path}: not a readable WAV, FLAC or Ogg file ({reason})") from exc
    if decoded.shape[0] == 0:
        raise InputFileError(f"{path}: no audio frames could be decoded")
    try:
        return _to_int16(decoded, str(path)), int(rate)
    except ValueError as exc:  # NaN or infinite samples in a float file
        raise InputFileError(str(exc)) from exc


def _check_header(
    path: Path | str, fmt: str, rate: int, channels: int, frames: int, lim: Limits
) -> None:
    if fmt not in ACCEPTED_FORMATS:
        raise InputFileError(f"{path}: a {fmt} file; only WAV, FLAC and Ogg are accepted")
    if not 8_000 <= rate <= MAX_SAMPLE_RATE_HZ:
        raise InputFileError(f"{path}: sample rate {rate} Hz is outside 8000..768000 Hz")
    if not 1 <= channels <= MAX_CHANNELS:
        raise InputFileError(f"{path}: {channels} channels (1..{MAX_CHANNELS} accepted)")
    if frames <= 0:
        raise InputFileError(f"{path}: no audio frames")
    if frames / rate > lim.max_duration_s:
        raise lim.exceeded(f"{path}: {frames / rate:.0f} s of audio", "max_duration_s")
    decoded_bytes = 4 * frames * channels
    if decoded_bytes > lim.bytes_limit("max_array_mb"):
        raise lim.exceeded(
            f"{path}: decoding needs {decoded_bytes / 2**20:.0f} MiB", "max_array_mb"
        )


class FileMicrophone(MicSource):
    """Samples played through the speaking detector as if a microphone heard them.

    Parameters
    ----------
    samples
        ``(frames,)`` or ``(frames, channels)``: int16, or floats in [-1, 1]; channels are
        averaged to mono.
    sample_rate_hz
        Their rate (Hz; the detector's rules apply: ≥ 8000 and dividing into 10, 20 or 30 ms).
    now
        The desk clock (s).
    block_s
        The block length (s, rounded to whole samples, at least one).
    speed
        Real-time multiple the blocks are paced at (positive; ``math.inf``: unpaced).
    loop
        Start over at the end instead of ending.
    name
        What the desk shows (default ``"file"``).
    settings, capacity, stale_after_s
        As for :class:`~woz_app.devices.mic_source.MicSource`.

    Raises
    ------
    ValueError
        Empty or non-finite samples, a wrong dtype, a rate the detector cannot take, or a
        ``block_s``/``speed`` that is not positive.
    """

    def __init__(
        self,
        samples: npt.ArrayLike,
        sample_rate_hz: int,
        *,
        now: Callable[[], float],
        block_s: float = 0.01,
        speed: float = 1.0,
        loop: bool = False,
        name: str = "file",
        settings: DetectorSettings | None = None,
        capacity: int = DEFAULT_CAPACITY,
        stale_after_s: float = DEFAULT_STALE_AFTER_S,
    ) -> None:
        if not (math.isfinite(block_s) and block_s > 0):
            raise ValueError(f"{name}: block_s must be positive, not {block_s!r}")
        if not (speed > 0):  # inf is allowed, NaN is not
            raise ValueError(f"{name}: speed must be positive, not {speed!r}")
        super().__init__(
            name,
            sample_rate_hz,
            now,
            settings=settings,
            capacity=capacity,
            stale_after_s=stale_after_s,
        )
        self.samples = _to_int16(samples, name)
        self.samples.flags.writeable = False
        self.blocksize = max(1, round(block_s * self.sample_rate_hz))
        self.speed = float(speed)
        self.loop = loop
        self._done = threading.Event()

    @classmethod
    def from_file(
        cls,
        path: Path | str,
        *,
        now: Callable[[], float],
        folder: Path | str | None = None,
        limits: Limits | None = None,
        **options: object,
    ) -> FileMicrophone:
        """Make a microphone playing a WAV, FLAC or Ogg file (see :func:`load_samples`).

        ``options`` are the constructor's keywords; ``name`` defaults to the file's name.

        Raises
        ------
        InputFileError, InputLimitError
            As :func:`load_samples`.
        InputFileError
            The file's rate is one the detector cannot take.
        """
        samples, rate = load_samples(path, folder=folder, limits=limits)
        options.setdefault("name", f"file {Path(path).name}")
        try:
            return cls(samples, rate, now=now, **options)  # type: ignore[arg-type]
        except ValueError as exc:
            raise InputFileError(f"{path}: {exc}") from exc

    @property
    def duration_s(self) -> float:
        """The samples' length (s)."""
        return self.samples.size / self.sample_rate_hz

    @property
    def done(self) -> bool:
        """Whether the last block was processed (never with ``loop``)."""
        return self._done.is_set()

    def wait(self, timeout_s: float | None = None) -> bool:
        """Wait until :attr:`done` (or ``timeout_s``); return :attr:`done`."""
        return self._done.wait(timeout_s)

    def _open(self) -> None:
        self._done.clear()

    def _run(self, stop: threading.Event) -> None:
        rate = self.sample_rate_hz
        n = self.blocksize
        total = self.samples.size
        t_start = self._now()
        position = 0  # samples played since start, over every loop
        while not stop.is_set():
            offset = position % total if self.loop else position
            if offset + n > total:
                if not self.loop:
                    break
                # the block wraps to the start of the file
                block = np.concatenate((self.samples[offset:], self.samples[: offset + n - total]))
            else:
                block = self.samples[offset : offset + n]
            t_end = t_start + (position + n) / rate
            if math.isinf(self.speed):
                while len(self._readings) >= self.capacity and not stop.is_set():
                    stop.wait(_BACKPRESSURE_WAIT_S)
            else:
                delay = t_start + (t_end - t_start) / self.speed - self._now()
                if delay > 0 and stop.wait(delay):
                    break
            if stop.is_set():
                break
            self._block(block, t_end)
            position += n
        if not stop.is_set():
            self._finish_utterance(t_start + position / rate)
            self._done.set()
