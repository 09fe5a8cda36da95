"""How long a synthesizer takes from text to its first sound (DESIGN §10: ``tts_to_audio``).

Neither festival nor the espeak-ng binding streams here, so the first sample is ready when the
whole text is synthesized: the latency of one text is its :attr:`Speech.synth_s`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from woz_app.speech.synthesizer import Synthesizer

__all__ = ["TEN_WORD_SENTENCES", "LatencyStats", "measure_latency"]

TEN_WORD_SENTENCES: tuple[str, ...] = (
    "Hello there, how has your day been so far today?",
    "I would really like to hear more about that story.",
    "Could you tell me what you did this morning, please?",
    "That sounds like a lovely way to spend the weekend.",
    "I am sorry to hear that things have been difficult.",
    "Do you usually walk to work or take the bus?",
    "Thank you so much for taking part in our study.",
    "What kind of music do you enjoy listening to most?",
    "It was very nice talking with you today, goodbye now.",
    "Let me think about that for a moment before answering.",
)
"""Ten-word sentences of a conversation experiment (the latency goal is for 10 words)."""


@dataclass(frozen=True, slots=True)
class LatencyStats:
    """Synthesis times of a set of texts, milliseconds."""

    synthesizer: str
    count: int
    p50_ms: float
    p99_ms: float
    max_ms: float
    audio_s_mean: float


def measure_latency(
    synthesizer: Synthesizer, texts: Sequence[str] = TEN_WORD_SENTENCES, *, rounds: int = 2
) -> LatencyStats:
    """Synthesize each text ``rounds`` times (after one warm-up); return the time statistics.

    Raises
    ------
    SpeechError
        A synthesis failed.
    ValueError
        No texts, or ``rounds`` < 1.
    """
    if not texts or rounds < 1:
        raise ValueError("measure_latency needs at least one text and one round")
    synthesizer.synthesize(texts[0])
    times: list[float] = []
    lengths: list[float] = []
    for _ in range(rounds):
        for text in texts:
            speech = synthesizer.synthesize(text)
            times.append(speech.synth_s * 1000.0)
            lengths.append(speech.duration_s)
    values = np.asarray(times)
    return LatencyStats(
        synthesizer=synthesizer.name,
        count=len(times),
        p50_ms=float(np.percentile(values, 50)),
        p99_ms=float(np.percentile(values, 99)),
        max_ms=float(values.max()),
        audio_s_mean=float(np.mean(lengths)),
    )
