"""Synthesized speech: samples, the synthesizer's own word and phone timings, a lip-sync track.

A synthesizer knows exactly when it speaks each phone, so the lips of free text and of
utterances made with ``--tts`` are driven by those timings: :meth:`Speech.track` maps the
phones (ARPAbet) to viseme cues with :func:`woz_app.lipsync.coarticulation.phones_to_visemes`;
no alignment is needed.
"""

from __future__ import annotations

import dataclasses
import math
import wave
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from woz_app.lipsync.coarticulation import phones_to_visemes
from woz_app.lipsync.track import LipsyncTrack, TrackPhone, TrackWord

__all__ = ["Speech", "read_wav", "write_wav"]


@dataclass(frozen=True, slots=True)
class Speech:
    """What a synthesizer said.

    Attributes
    ----------
    samples
        Mono int16 samples, shape ``(n,)``.
    sample_rate_hz
        Their rate.
    text
        The text as given.
    words
        The words the synthesizer spoke (it may expand "24" to two words), in time order,
        seconds from the first sample.
    phones
        ARPAbet phones (no stress digits) in time order; pauses are the gaps between them.
    synthesizer
        Which synthesizer and voice, e.g. ``"festival:cmu_us_slt_arctic_hts"``.
    synth_s
        Wall-clock seconds the synthesis took (text in to all samples out).
    """

    samples: npt.NDArray[np.int16]
    sample_rate_hz: int
    text: str
    words: tuple[TrackWord, ...]
    phones: tuple[TrackPhone, ...]
    synthesizer: str
    synth_s: float

    @property
    def duration_s(self) -> float:
        """Length of the audio in seconds."""
        return len(self.samples) / self.sample_rate_hz

    def resampled(self, sample_rate_hz: int) -> Speech:
        """Return this speech at another sample rate (polyphase filter; times unchanged)."""
        if sample_rate_hz == self.sample_rate_hz:
            return self
        from scipy.signal import resample_poly

        if not 8000 <= sample_rate_hz <= 192_000:
            raise ValueError(f"sample rate {sample_rate_hz} Hz is not 8000–192000")
        common = math.gcd(int(sample_rate_hz), int(self.sample_rate_hz))
        up, down = sample_rate_hz // common, self.sample_rate_hz // common
        converted = resample_poly(self.samples.astype(np.float64), up, down)
        samples = np.clip(np.round(converted), -32768, 32767).astype(np.int16)
        return dataclasses.replace(self, samples=samples, sample_rate_hz=int(sample_rate_hz))

    def trimmed(self, lead_s: float = 0.02, tail_s: float = 0.1) -> Speech:
        """Return this speech with the silences at its ends cut short (times shifted to match).

        At most ``lead_s`` seconds are kept before the first phone and ``tail_s`` after the
        last.  A synthesizer starts with a pause (festival: 0.165 s) that delays the first sound of
        free text for nothing.  Speech without phones is returned unchanged.
        """
        if not self.phones or lead_s < 0 or tail_s < 0:
            return self
        rate = self.sample_rate_hz
        first = min(p.start for p in self.phones)
        last = max(p.end for p in self.phones)
        start = max(0, int((first - lead_s) * rate))
        stop = min(len(self.samples), max(start, int(np.ceil((last + tail_s) * rate))))
        shift = start / rate
        end_s = (stop - start) / rate

        def moved(t: float) -> float:
            return min(max(t - shift, 0.0), end_s)

        return Speech(
            samples=self.samples[start:stop].copy(),
            sample_rate_hz=rate,
            text=self.text,
            words=tuple(TrackWord(w.word, moved(w.start), moved(w.end)) for w in self.words),
            phones=tuple(TrackPhone(p.phone, moved(p.start), moved(p.end)) for p in self.phones),
            synthesizer=self.synthesizer,
            synth_s=self.synth_s,
        )

    def track(self, audio: str = "") -> LipsyncTrack:
        """Return the lip-sync track of this speech (``audio``: the file name it names)."""
        duration = round(self.duration_s, 4)
        phones = tuple(
            TrackPhone(p.phone, min(p.start, duration), min(p.end, duration)) for p in self.phones
        )
        words = tuple(
            TrackWord(w.word, min(w.start, duration), min(w.end, duration)) for w in self.words
        )
        return LipsyncTrack(
            audio=audio,
            duration=duration,
            words=words,
            phones=phones,
            visemes=phones_to_visemes(phones, duration),
            source="tts:" + self.synthesizer,
        )


def write_wav(path: Path | str, samples: npt.NDArray[np.int16], sample_rate_hz: int) -> None:
    """Write mono int16 ``samples`` as a 16-bit PCM WAV file (replacing ``path``)."""
    data = np.ascontiguousarray(samples, dtype="<i2")
    with wave.open(str(path), "wb") as out:
        out.setnchannels(1)
        out.setsampwidth(2)
        out.setframerate(int(sample_rate_hz))
        out.writeframes(data.tobytes())


def read_wav(path: Path | str) -> tuple[npt.NDArray[np.int16], int]:
    """Read a 16-bit PCM WAV file (as synthesizers write it); return mono samples and rate.

    Several channels are averaged.

    Raises
    ------
    ValueError
        Not 16-bit PCM WAV (``wave.Error`` is a subclass of ``Exception`` only, so it is
        turned into ``ValueError``).
    """
    try:
        with wave.open(str(path), "rb") as source:
            if source.getsampwidth() != 2:
                raise ValueError(f"{path}: not 16-bit PCM")
            channels = source.getnchannels()
            rate = source.getframerate()
            raw = source.readframes(source.getnframes())
    except wave.Error as exc:
        raise ValueError(f"{path}: not a PCM WAV file ({exc})") from None
    samples = np.frombuffer(raw, dtype="<i2")
    if channels > 1:
        usable = len(samples) - len(samples) % channels
        samples = samples[:usable].reshape(-1, channels).mean(axis=1).astype(np.int16)
    return samples.astype(np.int16), rate
