"""Speech audio as the aligner wants it: 16 kHz mono int16 with a noise floor; voiced regions.

:func:`prepare_speech` takes samples as a numpy array (the caller reads the file) and returns
:class:`SpeechAudio`.  Two details matter for alignment:

* pocketsphinx's en-us model expects 16 kHz; any other rate is resampled (polyphase, scipy);
* digital silence (exact zeros, as text-to-speech writes between words) drives the cepstral
  features to their floor and the aligner then takes whole words for silence.  A fixed,
  seeded noise floor 50 dB below the peak makes such pauses look like a quiet room; on a real
  recording, whose own noise is louder, it changes nothing measurable.

:func:`voiced_regions` finds the stretches louder than the background (10 ms frames), for the
last-resort spreading of words and for checking that an aligned word covers sound.

>>> import numpy as np
>>> tone = np.sin(np.arange(8000) * 0.2) * 0.5
>>> audio = prepare_speech(np.concatenate([np.zeros(8000), tone, np.zeros(8000)]), 16000)
>>> round(audio.duration_s, 2), [(round(a, 2), round(b, 2)) for a, b in voiced_regions(audio)]
(1.5, [(0.5, 1.0)])
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.signal import resample_poly

from woz_app.limits import Limits, current_limits
from woz_app.lipsync.errors import LipsyncError

__all__ = [
    "ALIGNER_RATE_HZ",
    "FRAME_S",
    "SpeechAudio",
    "frame_levels_db",
    "prepare_speech",
    "voiced_regions",
]

ALIGNER_RATE_HZ = 16_000
"""The sample rate pocketsphinx's en-us acoustic model was trained on."""
FRAME_S = 0.01
"""The analysis hop of the aligner and of :func:`frame_levels_db` (10 ms)."""

_NOISE_FLOOR_DB = -50.0
_PEAK = 0.5 * 32767.0
_MAX_CHANNELS = 64
_NOISE_SEED = 20240


@dataclass(frozen=True, slots=True)
class SpeechAudio:
    """Mono 16 kHz int16 speech, peak-normalised, with a seeded noise floor.

    Attributes
    ----------
    pcm
        Samples, shape ``(n,)``, int16, peak at half full scale (unless the input was silent).
    duration_s
        ``n / 16000`` seconds.
    """

    pcm: npt.NDArray[np.int16]

    @property
    def duration_s(self) -> float:
        """Length in seconds."""
        return len(self.pcm) / ALIGNER_RATE_HZ

    @property
    def sample_rate_hz(self) -> int:
        """Always :data:`ALIGNER_RATE_HZ`."""
        return ALIGNER_RATE_HZ


def prepare_speech(
    samples: npt.ArrayLike, sample_rate_hz: float, *, limits: Limits | None = None
) -> SpeechAudio:
    """Return ``samples`` as 16 kHz mono int16 with a noise floor (see the module docstring).

    Parameters
    ----------
    samples
        Shape ``(n,)`` or ``(n, channels)`` (channels are averaged); integers are read as PCM
        of their type (int16 full scale 32768), floats as full scale 1.0.
    sample_rate_hz
        A whole number of Hz, 1000–384000.

    Raises
    ------
    LipsyncError
        Wrong shape, too many channels, non-finite samples or a bad rate.
    InputLimitError
        Longer than ``max_duration_s``.
    """
    lim = limits if limits is not None else current_limits()
    array = np.asarray(samples)
    if array.ndim == 2:
        if not 1 <= array.shape[1] <= _MAX_CHANNELS:
            raise LipsyncError(
                f"audio has {array.shape[1]} channels (1–{_MAX_CHANNELS} expected, as columns)"
            )
    elif array.ndim != 1:
        raise LipsyncError(f"audio must have shape (n,) or (n, channels), not {array.shape}")
    rate = float(sample_rate_hz)
    if not math.isfinite(rate) or rate != round(rate) or not 1000 <= rate <= 384_000:
        raise LipsyncError(f"audio sample rate {sample_rate_hz} Hz is not a whole 1000–384000")
    duration = array.shape[0] / rate
    if duration > lim.max_duration_s:
        from woz_app.errors import InputLimitError

        raise InputLimitError(
            f"audio of {duration:.0f} s is longer than the limit "
            f"max_duration_s={lim.max_duration_s}; {Limits.how_to_raise('max_duration_s')}"
        )
    signal = _as_float(array)
    if signal.ndim == 2:
        signal = signal.mean(axis=1)
    if not np.all(np.isfinite(signal)):
        raise LipsyncError("audio has non-finite samples (NaN or infinity)")
    hz = round(rate)
    if hz != ALIGNER_RATE_HZ and len(signal):
        g = math.gcd(hz, ALIGNER_RATE_HZ)
        signal = resample_poly(signal, ALIGNER_RATE_HZ // g, hz // g)
    peak = float(np.max(np.abs(signal))) if len(signal) else 0.0
    scaled = signal * (_PEAK / peak) if peak > 0 else np.zeros_like(signal)
    rng = np.random.default_rng(_NOISE_SEED)
    noise_std = _PEAK * 10.0 ** (_NOISE_FLOOR_DB / 20.0)
    noisy = scaled + rng.normal(0.0, noise_std, len(scaled))
    pcm = np.clip(np.round(noisy), -32768, 32767).astype(np.int16)
    return SpeechAudio(pcm)


def _as_float(array: npt.NDArray[np.generic]) -> npt.NDArray[np.float64]:
    if array.dtype == np.bool_:
        raise LipsyncError("audio samples are booleans, not sound")
    if np.issubdtype(array.dtype, np.integer):
        info = np.iinfo(array.dtype)  # type: ignore[type-var]
        scale = float(max(abs(int(info.min)), int(info.max)))
        offset = 0.0 if int(info.min) < 0 else (float(info.max) + 1.0) / 2.0
        return (array.astype(np.float64) - offset) / scale
    if np.issubdtype(array.dtype, np.floating):
        return array.astype(np.float64)
    raise LipsyncError(f"audio samples of type {array.dtype} are not numbers")


def frame_levels_db(audio: SpeechAudio, *, window_s: float = 0.025) -> npt.NDArray[np.float64]:
    """Return the RMS level of each 10 ms frame in dB re full scale, shape ``(frames,)``.

    Frame ``k`` is centred at ``(k + 0.5) * FRAME_S`` seconds; its window is ``window_s`` long.
    """
    hop = int(FRAME_S * ALIGNER_RATE_HZ)
    count = len(audio.pcm) // hop
    if count == 0:
        return np.zeros(0)
    x = audio.pcm.astype(np.float64) / 32768.0
    power = np.concatenate([[0.0], np.cumsum(x * x)])
    half = int(window_s * ALIGNER_RATE_HZ) // 2
    centres = np.arange(count) * hop + hop // 2
    lo = np.clip(centres - half, 0, len(x))
    hi = np.clip(centres + half, 0, len(x))
    mean = (power[hi] - power[lo]) / np.maximum(hi - lo, 1)
    levels: npt.NDArray[np.float64] = 10.0 * np.log10(np.maximum(mean, 1e-12))
    return levels


def voiced_regions(
    audio: SpeechAudio, *, min_pause_s: float = 0.1, min_sound_s: float = 0.03
) -> list[tuple[float, float]]:
    """Return the ``(start, end)`` seconds of the stretches louder than the background.

    The threshold lies between the quiet level (5th percentile of the frame levels) and the
    loud level (99th percentile): 25 % of the way up in dB, and at least 10 dB above the quiet
    level.  Gaps shorter than ``min_pause_s`` are bridged; sounds shorter than
    ``min_sound_s`` are dropped.  Silent or empty audio gives ``[]``.
    """
    levels = frame_levels_db(audio, window_s=FRAME_S)
    if len(levels) == 0:
        return []
    quiet = float(np.percentile(levels, 5))
    loud = float(np.percentile(levels, 99))
    if loud - quiet < 10.0:
        return []
    threshold = max(quiet + 0.25 * (loud - quiet), quiet + 10.0)
    above = levels > threshold
    runs: list[list[float]] = []
    k = 0
    while k < len(above):
        if above[k]:
            j = k
            while j < len(above) and above[j]:
                j += 1
            start, end = k * FRAME_S, j * FRAME_S
            if runs and start - runs[-1][1] < min_pause_s:
                runs[-1][1] = end
            else:
                runs.append([start, end])
            k = j
        else:
            k += 1
    return [(a, b) for a, b in runs if b - a >= min_sound_s]
