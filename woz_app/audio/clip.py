"""Audio clips: a prepared, read-only float32 buffer at the engine's rate, and its loader.

A researcher's recording may come at any sample rate and channel count; it is decoded and
converted **once**, on load (never in the audio callback): resampled to the stream's rate with a
polyphase filter (:func:`scipy.signal.resample_poly`), mixed down to at most the stream's
channels, and checked to hold only finite samples.

::

    file ──read_bytes (max_audio_mb)──▶ bytes ──soundfile──▶ float32 (n, c) at r Hz
         ──resample_poly(r → rate)──▶ mix down to 1 or 2 channels ──▶ AudioClip (read-only)

Limits (see :mod:`woz_app.limits`): the file's size (``max_audio_mb``), its duration
(``max_duration_s``) and the decoded size before and after resampling (``max_array_mb``) are
checked from the header *before* any sample is decoded, so a small file that claims hours of
audio fails fast.
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt
import soundfile as sf
from scipy.signal import resample_poly

from woz_app.audio.errors import AudioFileError
from woz_app.errors import InputLimitError
from woz_app.limits import Limits, current_limits
from woz_app.safe_files import read_bytes

__all__ = [
    "ACCEPTED_FORMATS",
    "MAX_CHANNELS",
    "MAX_SAMPLE_RATE_HZ",
    "MIN_SAMPLE_RATE_HZ",
    "AudioClip",
    "load_clip",
    "prepare_samples",
]

FloatFrames = npt.NDArray[np.float32]
"""Samples as ``(frames, channels)`` float32 in [-1, 1] nominally (larger values are allowed)."""

ACCEPTED_FORMATS = frozenset({"WAV", "WAVEX", "RF64", "FLAC", "OGG"})
"""libsndfile container names accepted: WAV (also WAVE_FORMAT_EXTENSIBLE and RF64), FLAC, Ogg."""
MIN_SAMPLE_RATE_HZ = 1_000
"""The lowest sample rate accepted in a file (Hz)."""
MAX_SAMPLE_RATE_HZ = 768_000
"""The highest sample rate accepted in a file (Hz)."""
MAX_CHANNELS = 64
"""The most channels accepted in a file; more than two are mixed down to mono."""


@dataclass(frozen=True, slots=True, eq=False)
class AudioClip:
    """A sound ready to play: float32 frames at the engine's sample rate.

    Attributes
    ----------
    samples
        ``(frames, channels)`` float32, with ``channels`` 1 (mono, played on every output
        channel) or 2 (stereo); never empty.  The clip holds a read-only view of it.
    sample_rate_hz
        The rate the samples are at, which must equal the engine's to play.
    source
        The file it was loaded from, or ``None`` for a clip made from an array.
    """

    samples: FloatFrames
    sample_rate_hz: int
    source: Path | None = None

    def __post_init__(self) -> None:
        s = self.samples
        if s.dtype != np.float32 or s.ndim != 2 or s.shape[1] not in (1, 2) or s.shape[0] == 0:
            raise AudioFileError(
                f"{self._name()}: samples must be non-empty float32 (frames, 1|2), "
                f"got {s.dtype} {s.shape}"
            )
        if self.sample_rate_hz <= 0:
            raise AudioFileError(f"{self._name()}: sample rate {self.sample_rate_hz} Hz")
        if s.flags.writeable:  # a read-only view: the caller's own array keeps its flags
            view = s.view()
            view.flags.writeable = False
            object.__setattr__(self, "samples", view)

    def _name(self) -> str:
        return str(self.source) if self.source is not None else "audio clip"

    @property
    def frames(self) -> int:
        """Number of frames (samples per channel)."""
        return int(self.samples.shape[0])

    @property
    def channels(self) -> int:
        """1 or 2."""
        return int(self.samples.shape[1])

    @property
    def duration_s(self) -> float:
        """Length in seconds (``frames / sample_rate_hz``)."""
        return self.frames / self.sample_rate_hz

    @classmethod
    def from_array(
        cls,
        samples: npt.ArrayLike,
        sample_rate_hz: int,
        *,
        rate_hz: int | None = None,
        channels: int = 2,
        source: Path | None = None,
    ) -> AudioClip:
        """Make a clip from samples (``(frames,)`` or ``(frames, c)``) at ``sample_rate_hz``.

        With ``rate_hz`` the samples are resampled to it; ``channels`` is the most channels
        the clip may keep (the stream's).  See :func:`prepare_samples`.
        """
        target = sample_rate_hz if rate_hz is None else rate_hz
        name = str(source) if source is not None else "audio clip"
        prepared = prepare_samples(np.asarray(samples), sample_rate_hz, target, channels, name=name)
        return cls(prepared, target, source)


def prepare_samples(
    samples: npt.NDArray[np.generic],
    sample_rate_hz: int,
    rate_hz: int,
    channels: int,
    *,
    name: str = "audio clip",
) -> FloatFrames:
    """Return ``samples`` as float32 ``(frames, 1|2)`` at ``rate_hz``, ready for the mixer.

    Parameters
    ----------
    samples
        ``(frames,)`` or ``(frames, c)`` numbers at ``sample_rate_hz``.
    rate_hz
        The engine's rate; a different ``sample_rate_hz`` is resampled with
        :func:`scipy.signal.resample_poly` (the ratio reduced by their gcd; output length
        ``ceil(frames * up / down)``).
    channels
        The stream's channel count (1 or 2).  Mono stays mono; stereo stays stereo on a stereo
        stream and is averaged on a mono one; three or more channels are averaged to mono.

    Raises
    ------
    AudioFileError
        Empty, more than 2-D, or a sample that is NaN or infinite.
    """
    x = np.asarray(samples)
    if x.ndim == 1:
        x = x[:, None]
    if x.ndim != 2 or x.shape[0] == 0 or x.shape[1] == 0:
        raise AudioFileError(f"{name}: no audio frames (shape {x.shape})")
    x = x.astype(np.float32, copy=False)
    if not np.isfinite(x).all():
        raise AudioFileError(f"{name}: holds samples that are NaN or infinite")
    if x.shape[1] > 2 or (x.shape[1] == 2 and channels == 1):
        x = x.mean(axis=1, keepdims=True, dtype=np.float32)
    if sample_rate_hz != rate_hz:
        g = math.gcd(int(sample_rate_hz), int(rate_hz))
        x = resample_poly(x, rate_hz // g, sample_rate_hz // g, axis=0).astype(
            np.float32, copy=False
        )
    return np.ascontiguousarray(x, dtype=np.float32)


def load_clip(
    path: Path | str,
    rate_hz: int,
    channels: int = 2,
    *,
    folder: Path | str | None = None,
    limits: Limits | None = None,
) -> AudioClip:
    """Load a WAV, FLAC or Ogg file as a clip at ``rate_hz`` with at most ``channels``.

    Parameters
    ----------
    path
        The audio file; with ``folder`` it must lie inside that folder
        (:func:`woz_app.safe_files.confine`).
    rate_hz
        The engine's sample rate (Hz); the file's own rate may be anything from
        :data:`MIN_SAMPLE_RATE_HZ` to :data:`MAX_SAMPLE_RATE_HZ`.
    channels
        The stream's channels (1 or 2), see :func:`prepare_samples`.

    Raises
    ------
    InputFileError
        Missing, unreadable or not a regular file; ``OutsideFolderError`` outside ``folder``.
    InputLimitError
        The file, its duration or its decoded size is over a limit.
    AudioFileError
        Not a WAV/FLAC/Ogg file, an insane header (rate, channels, no frames), undecodable
        data, or samples that are not finite.
    """
    lim = limits if limits is not None else current_limits()
    data = read_bytes(path, "max_audio_mb", folder=folder, what="audio file", limits=lim)
    try:
        with sf.SoundFile(io.BytesIO(data)) as f:
            fmt, file_rate, file_channels, frames = f.format, f.samplerate, f.channels, f.frames
            _check_header(path, fmt, file_rate, file_channels, frames, rate_hz, channels, lim)
            decoded = f.read(frames=frames, dtype="float32", always_2d=True)
    except (sf.SoundFileError, RuntimeError, EOFError) as exc:
        reason = getattr(exc, "error_string", None) or type(exc).__name__
        raise AudioFileError(f"{path}: not a readable WAV, FLAC or Ogg file ({reason})") from exc
    if decoded.shape[0] == 0:
        raise AudioFileError(f"{path}: no audio frames could be decoded")
    samples = prepare_samples(decoded, file_rate, rate_hz, channels, name=str(path))
    return AudioClip(samples, rate_hz, Path(path))


def _check_header(
    path: Path | str,
    fmt: str,
    file_rate: int,
    file_channels: int,
    frames: int,
    rate_hz: int,
    channels: int,
    lim: Limits,
) -> None:
    if fmt not in ACCEPTED_FORMATS:
        raise AudioFileError(f"{path}: a {fmt} file; only WAV, FLAC and Ogg are accepted")
    if not MIN_SAMPLE_RATE_HZ <= file_rate <= MAX_SAMPLE_RATE_HZ:
        raise AudioFileError(
            f"{path}: sample rate {file_rate} Hz is outside "
            f"{MIN_SAMPLE_RATE_HZ}..{MAX_SAMPLE_RATE_HZ} Hz"
        )
    if not 1 <= file_channels <= MAX_CHANNELS:
        raise AudioFileError(f"{path}: {file_channels} channels (1..{MAX_CHANNELS} accepted)")
    if frames <= 0:
        raise AudioFileError(f"{path}: no audio frames")
    duration_s = frames / file_rate
    if duration_s > lim.max_duration_s:
        raise InputLimitError(
            f"{path}: {duration_s:.0f} s of audio is over the limit max_duration_s="
            f"{lim.max_duration_s:g}; " + Limits.how_to_raise("max_duration_s")
        )
    out_frames = math.ceil(frames * rate_hz / file_rate)
    biggest = 4 * max(frames * file_channels, out_frames * min(file_channels, channels))
    if biggest > lim.bytes_limit("max_array_mb"):
        raise InputLimitError(
            f"{path}: decoding needs {biggest / 2**20:.0f} MB, over the limit max_array_mb="
            f"{lim.max_array_mb:g}; " + Limits.how_to_raise("max_array_mb")
        )
