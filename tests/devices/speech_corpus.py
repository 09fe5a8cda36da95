"""Real speech with known intervals for the speaking-detector tests.

Sentences are synthesized with espeak-ng (``espeak-ng -w``, two voices) and festival
(``text2wave``, the HTS "slt" voice), which ``scripts/dev setup`` installs.  Each sentence is
trimmed to where its sound starts and ends (10 ms frames within 45 dB of its loudest frame),
scaled to an active level of −26 dBFS, and resampled to the test rate.  A *programme* lays
sentences and silences of chosen lengths end to end; the intervals of speech are known to the
sample.  Noise (white or pink, from a seeded generator) is mixed in over the whole signal at a
signal-to-noise ratio measured against the speech's active level.

Sentences joined by a pause shorter than the detector's hangover are one *utterance*: the
expected speaking intervals merge them.
"""

from __future__ import annotations

import functools
import shutil
import subprocess
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import soundfile as sf
from scipy.signal import resample_poly

from woz_app.devices.speech_detector import DetectorSettings, SpeakingChange, SpeechDetector

SPEECH_LEVEL_DB = -26.0
TRIM_BELOW_PEAK_DB = 45.0

HANGOVER_S = DetectorSettings().hangover_s
ONSET_EARLY_S, ONSET_LATE_S = 0.1, 0.4
OFFSET_TOLERANCE_S = 0.2

# 3 s of noise, s0, 1.5 s, s1, 0.9 s, s2 + 0.25 s pause + s3, 5 s of noise, s4, 2 s,
# s5 + 0.3 s pause + s6, 1.5 s: five utterances.
LAYOUT = (3.0, 0, 1.5, 1, 0.9, 2, 0.25, 3, 5.0, 4, 2.0, 5, 0.3, 6, 1.5)

SENTENCES = (
    ("espeak", "en-us", "Could you tell me how to get to the railway station?"),
    ("festival", "", "I think it would be better to wait a little longer."),
    ("espeak", "en-gb+f3", "The weather has been rather strange this week."),
    ("espeak", "en-us", "Yes, that sounds good to me."),
    ("festival", "", "Please sit down and make yourself comfortable."),
    ("espeak", "en-gb+f3", "We could meet again on Thursday afternoon."),
    ("festival", "", "Thank you very much for coming."),
)


@dataclass(frozen=True)
class Programme:
    """A signal of speech and silence with its known utterance intervals."""

    samples: np.ndarray  # float64 mono, speech only (no noise)
    rate_hz: int
    utterances: tuple[tuple[float, float], ...]  # (start_s, end_s), merged across short pauses
    quiet: tuple[tuple[float, float], ...]  # stretches without speech, (start_s, end_s)

    @property
    def duration_s(self) -> float:
        return self.samples.size / self.rate_hz


def _tool(name: str) -> str:
    path = shutil.which(name)
    if path is None:
        pytest.fail(f"{name} is missing (scripts/dev setup installs it)")
    return path


def _synthesize(engine: str, voice: str, text: str, out: Path) -> None:
    if engine == "espeak":
        argv = [_tool("espeak-ng"), "-v", voice, "-w", str(out), text]
        subprocess.run(argv, check=True, capture_output=True, timeout=60)
    else:
        argv = [_tool("text2wave"), "-eval", "(voice_cmu_us_slt_arctic_hts)", "-o", str(out)]
        subprocess.run(argv, input=text.encode(), check=True, capture_output=True, timeout=120)


def frame_levels_db(x: np.ndarray, rate_hz: int, frame_s: float = 0.01) -> np.ndarray:
    n = round(rate_hz * frame_s)
    frames = x[: x.size // n * n].reshape(-1, n)
    ms = np.mean(frames.astype(np.float64) ** 2, axis=1)
    return 10 * np.log10(np.maximum(ms, 1e-20))


def active_level_db(x: np.ndarray, rate_hz: int) -> float:
    """The mean power of the frames within 45 dB of the loudest one, in dB (full scale 1.0)."""
    levels = frame_levels_db(x, rate_hz)
    active = levels > levels.max() - TRIM_BELOW_PEAK_DB
    return float(10 * np.log10(np.mean(10 ** (levels[active] / 10))))


@functools.cache
def sentence(index: int, rate_hz: int) -> np.ndarray:
    """Sentence ``index`` trimmed, at −26 dBFS active level, at ``rate_hz`` (float64 mono)."""
    engine, voice, text = SENTENCES[index]
    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder) / "s.wav"
        _synthesize(engine, voice, text, out)
        x, file_rate = sf.read(out, dtype="float64", always_2d=True)
    x = x[:, 0]
    g = np.gcd(file_rate, rate_hz)
    x = resample_poly(x, rate_hz // g, file_rate // g)
    levels = frame_levels_db(x, rate_hz)
    loud = np.flatnonzero(levels > levels.max() - TRIM_BELOW_PEAK_DB)
    n = round(rate_hz * 0.01)
    x = x[loud[0] * n : (loud[-1] + 1) * n]
    return x * 10 ** ((SPEECH_LEVEL_DB - active_level_db(x, rate_hz)) / 20)


def longest_internal_pause_s(x: np.ndarray, rate_hz: int) -> float:
    """The longest run of frames more than 45 dB below the sentence's loudest, in seconds."""
    levels = frame_levels_db(x, rate_hz)
    quiet = levels < levels.max() - TRIM_BELOW_PEAK_DB
    longest = run = 0
    for q in quiet:
        run = run + 1 if q else 0
        longest = max(longest, run)
    return longest * 0.01


def programme(items: Sequence[int | float], rate_hz: int, *, merge_below_s: float) -> Programme:
    """Lay out ``items``: an int is sentence ``i``, a float a silence of that many seconds.

    Sentences separated by less than ``merge_below_s`` of silence are one utterance.
    """
    parts: list[np.ndarray] = []
    spans: list[tuple[float, float]] = []
    t = 0
    for item in items:
        if isinstance(item, int):
            x = sentence(item, rate_hz)
            spans.append((t / rate_hz, (t + x.size) / rate_hz))
        else:
            x = np.zeros(round(item * rate_hz))
        parts.append(x)
        t += x.size
    merged: list[tuple[float, float]] = []
    for start, end in spans:
        if merged and start - merged[-1][1] < merge_below_s:
            merged[-1] = (merged[-1][0], end)
        else:
            merged.append((start, end))
    duration = t / rate_hz
    edges = [0.0, *[e for span in merged for e in span], duration]
    quiet = tuple((edges[i], edges[i + 1]) for i in range(0, len(edges), 2))
    return Programme(np.concatenate(parts), rate_hz, tuple(merged), quiet)


def pink_noise(n: int, rate_hz: int, rng: np.random.Generator) -> np.ndarray:
    """Noise with a 1/f power spectrum (−3 dB per octave) from 20 Hz up, unit RMS.

    Below 20 Hz (where a microphone's own high-pass sits) the spectrum is cut off.
    """
    spectrum = np.fft.rfft(rng.standard_normal(n))
    f = np.fft.rfftfreq(n, 1.0 / rate_hz)
    shape = np.where(f >= 20.0, 1.0 / np.sqrt(np.maximum(f, 20.0)), 0.0)
    x = np.fft.irfft(spectrum * shape, n)
    return x / np.sqrt(np.mean(x**2))


def mix(prog: Programme, noise: str, snr_db: float | None, seed: int = 0) -> np.ndarray:
    """The programme with ``noise`` ("white" or "pink") at ``snr_db``, as int16."""
    x = prog.samples.copy()
    if snr_db is not None:
        rng = np.random.default_rng(seed)
        if noise == "white":
            n = rng.standard_normal(x.size)
        else:
            n = pink_noise(x.size, prog.rate_hz, rng)
        x += n * 10 ** ((SPEECH_LEVEL_DB - snr_db) / 20)
    return np.clip(np.rint(x * 32768), -32768, 32767).astype(np.int16)


def run(detector: SpeechDetector, signal: np.ndarray, block: int) -> list[SpeakingChange]:
    """Feed ``signal`` in blocks, stamped on the signal's own timeline; return the changes."""
    changes: list[SpeakingChange] = []
    rate = detector.sample_rate_hz
    for i in range(0, signal.size - block + 1, block):
        changes += detector.process(signal[i : i + block], (i + block) / rate).changes
    return changes


def intervals(changes: list[SpeakingChange]) -> list[tuple[SpeakingChange, SpeakingChange]]:
    """Pair the onsets and offsets (the changes alternate, starting with an onset)."""
    assert [c.speaking for c in changes] == [i % 2 == 0 for i in range(len(changes))]
    assert len(changes) % 2 == 0, "still speaking at the end"
    return list(zip(changes[::2], changes[1::2], strict=True))


def check_against(prog: Programme, changes: list[SpeakingChange]) -> list[tuple[float, float]]:
    """Assert the detected intervals match the utterances; return (onset, offset) errors."""
    found = intervals(changes)
    for start, end in found:
        hits = [u for u in prog.utterances if start.t < u[1] and end.t > u[0]]
        assert hits, f"false onset at {start.t:.2f} s (speech: {prog.utterances})"
        assert len(hits) == 1, f"{start.t:.2f}–{end.t:.2f} s merges {hits}"
    assert len(found) == len(prog.utterances), (
        f"{len(found)} intervals for {len(prog.utterances)} utterances: "
        f"{[(round(a.t, 2), round(b.t, 2)) for a, b in found]} vs {prog.utterances}"
    )
    errors = []
    for (start, end), (true_start, true_end) in zip(found, prog.utterances, strict=True):
        onset, offset = start.t - true_start, end.t - true_end
        assert -ONSET_EARLY_S <= onset <= ONSET_LATE_S, (true_start, onset)
        assert abs(offset) <= OFFSET_TOLERANCE_S, (true_end, offset)
        assert start.confirmed_t >= start.t
        assert end.confirmed_t <= true_end + HANGOVER_S + OFFSET_TOLERANCE_S
        assert end.confirmed_t - end.t == pytest.approx(HANGOVER_S, abs=1e-6)
        errors.append((onset, offset))
    return errors
