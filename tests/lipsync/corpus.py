"""The synthesized speech corpus with known timing, and the accuracy measures of lip sync.

Speech comes from espeak-ng's C library; its word and phoneme events (exact sample positions)
are the ground truth (see ``woz_app.lipsync.espeak.TimedWord`` for how word edges are taken).
Two corpora of the same ten sentences: *continuous* (espeak's normal speech) and *apart*
(300 ms extra between words).

Run ``python -m tests.lipsync.corpus`` to print the numbers the tests assert, with the
real-time factor (which the tests only report).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from woz_app.lipsync.espeak import Espeak, Synthesis
from woz_app.lipsync.pipeline import Lipsyncer, LipsyncResult
from woz_app.lipsync.visemes import Viseme

SENTENCES = (
    "Hello world, this is a test.",
    "Please bring me the black cup.",
    "The quick brown fox jumps over the lazy dog.",
    "I would like to see you again tomorrow morning.",
    "She sells sea shells by the sea shore.",
    "My name is Ada and I will be your guide today.",
    "Could you move a little closer to the screen?",
    "We are going to play a short game together.",
    "Thank you very much for coming in today.",
    "Do you remember what we talked about yesterday?",
)
APART_GAP_MS = 300
PAUSE_MIN_S = 0.15
BILABIALS = frozenset({"p", "b", "m"})


@dataclass
class Report:
    """Errors in ms and hit counts over one corpus."""

    start_errors_ms: list[float] = field(default_factory=list)
    end_errors_ms: list[float] = field(default_factory=list)
    sentences: int = 0
    sentences_all_aligned: int = 0
    methods: list[str] = field(default_factory=list)
    bilabials: int = 0
    bilabials_closed: int = 0
    pauses: int = 0
    pauses_at_rest: int = 0
    audio_s: float = 0.0
    compute_s: float = 0.0

    @property
    def boundary_errors_ms(self) -> np.ndarray:
        return np.abs(np.array(self.start_errors_ms + self.end_errors_ms))

    @staticmethod
    def stats(values: list[float] | np.ndarray) -> tuple[float, float]:
        a = np.abs(np.asarray(values, dtype=float))
        return float(np.median(a)), float(np.percentile(a, 90))

    @property
    def closure_rate(self) -> float:
        return self.bilabials_closed / self.bilabials if self.bilabials else 1.0

    @property
    def rest_rate(self) -> float:
        return self.pauses_at_rest / self.pauses if self.pauses else 1.0

    @property
    def realtime_factor(self) -> float:
        return self.audio_s / self.compute_s if self.compute_s else float("inf")


def synthesize(espeak: Espeak, text: str, gap_ms: int) -> Synthesis:
    return espeak.synthesize(text, word_gap_ms=gap_ms)


def _overlap(track_cues, viseme: Viseme, a: float, b: float) -> float:
    total = 0.0
    for cue in track_cues:
        if cue.viseme is viseme:
            total += max(0.0, min(b, cue.end) - max(a, cue.start))
    return total


def score(
    report: Report, synthesis: Synthesis, result: LipsyncResult, *, with_words: bool = True
) -> None:
    """Add one sentence's errors and hits to ``report``."""
    truth = synthesis.words()
    track = result.track
    report.sentences += 1
    report.methods.append(result.method)
    if with_words:
        assert [w.word.lower() for w in track.words] == [w.word.lower() for w in truth], (
            synthesis.text
        )
        if all(w.aligned for w in track.words):
            report.sentences_all_aligned += 1
        for got, want in zip(track.words, truth, strict=True):
            report.start_errors_ms.append((got.start - want.start) * 1000)
            report.end_errors_ms.append((got.end - want.end) * 1000)
    for word in truth:
        for phone in word.phones:
            if phone.phone in BILABIALS:
                report.bilabials += 1
                need = min(0.01, (phone.end - phone.start) / 2)
                if _overlap(track.visemes, Viseme.PP, phone.start, phone.end) >= need:
                    report.bilabials_closed += 1
    for a, b in synthesis.pauses(PAUSE_MIN_S):
        report.pauses += 1
        rest = _overlap(track.visemes, Viseme.SIL, a, b)
        if rest >= 0.5 * (b - a) and track.viseme_at((a + b) / 2) is Viseme.SIL:
            report.pauses_at_rest += 1


def measure(lipsyncer: Lipsyncer, espeak: Espeak, gap_ms: int, *, with_text: bool = True) -> Report:
    report = Report()
    for text in SENTENCES:
        synthesis = synthesize(espeak, text, gap_ms)
        # Time only the lip sync itself, not the synthesis (a measurement, never asserted);
        # CPU time of this process, since the machine is shared and wall time counts the others.
        began = time.process_time()
        result = lipsyncer.make_track(
            synthesis.samples, synthesis.sample_rate_hz, text=text if with_text else None
        )
        report.compute_s += time.process_time() - began
        report.audio_s += synthesis.duration_s
        score(report, synthesis, result, with_words=with_text)
    return report


def plain_set_align_text_failures(espeak: Espeak, gap_ms: int) -> int:
    """Sentences on which pocketsphinx's plain ``set_align_text`` finds no alignment."""
    import pocketsphinx
    from scipy.signal import resample_poly

    from woz_app.lipsync.transcript import dictionary_key, transcript_words

    decoder = pocketsphinx.Decoder(loglevel="FATAL")
    failures = 0
    for text in SENTENCES:
        speech = synthesize(espeak, text, gap_ms)
        pcm = np.clip(resample_poly(speech.samples.astype(float), 320, 441), -32768, 32767)
        decoder.reinit_feat()
        decoder.set_align_text(" ".join(dictionary_key(w) for w in transcript_words(text)))
        decoder.start_utt()
        decoder.process_raw(pcm.astype(np.int16).tobytes(), full_utt=True)
        decoder.end_utt()
        hyp = decoder.hyp()
        words = hyp.hypstr.split() if hyp is not None else []
        failures += len(words) != len(transcript_words(text))
    return failures


def main() -> None:
    espeak = Espeak()
    for name, gap in (("continuous", 0), ("apart", APART_GAP_MS)):
        failed = plain_set_align_text_failures(espeak, gap)
        print(f"{name:<10} plain set_align_text: no full alignment on {failed}/{len(SENTENCES)}")
    began = time.perf_counter()
    lipsyncer = Lipsyncer()
    lipsyncer.make_track(np.zeros(1600, np.int16), 16000, text="warm up")
    print(f"loading the decoders: {time.perf_counter() - began:.2f} s (not in the factors)")
    for name, gap in (("continuous", 0), ("apart", APART_GAP_MS)):
        for with_text in (True, False):
            r = measure(lipsyncer, espeak, gap, with_text=with_text)
            label = f"{name:<10} {'transcript' if with_text else 'no text':<10}"
            if with_text:
                s_med, s_p90 = r.stats(r.start_errors_ms)
                b_med, b_p90 = r.stats(r.boundary_errors_ms)
                print(
                    f"{label} aligned {r.sentences_all_aligned}/{r.sentences} "
                    f"({', '.join(sorted(set(r.methods)))}); word starts median {s_med:.1f} ms "
                    f"p90 {s_p90:.1f}; boundaries median {b_med:.1f} p90 {b_p90:.1f}"
                )
            print(
                f"{label} p/b/m closed {r.bilabials_closed}/{r.bilabials} "
                f"({100 * r.closure_rate:.0f} %); pauses at rest {r.pauses_at_rest}/{r.pauses} "
                f"({100 * r.rest_rate:.0f} %); {r.realtime_factor:.0f}x real time"
            )


if __name__ == "__main__":
    main()
