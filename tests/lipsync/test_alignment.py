"""Forced alignment on speech with known timing, and the fallbacks that keep every word.

The accuracy goals of issue 10 are asserted on the synthesized corpus (tests/lipsync/corpus.py):
words spoken apart within 30 ms median / 60 ms p90 (starts and ends), continuous speech with
every sentence aligned and word starts within 20 ms median / 40 ms p90, lips closed at ≥ 90 %
of p/b/m, mouth at rest in ≥ 90 % of pauses.  The real-time factor is only recorded.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pytest

from tests.lipsync import corpus
from woz_app.lipsync import Lipsyncer, Viseme
from woz_app.lipsync.align import Pronouncer, align_transcript
from woz_app.lipsync.espeak import Espeak
from woz_app.lipsync.speech_audio import SpeechAudio, prepare_speech
from woz_app.lipsync.sphinx import Segment, Sphinx, Transition


@pytest.fixture(scope="module")
def espeak() -> Espeak:
    return Espeak()


@pytest.fixture(scope="module")
def lipsyncer() -> Lipsyncer:
    return Lipsyncer()


@pytest.fixture(scope="module")
def continuous(lipsyncer: Lipsyncer, espeak: Espeak) -> corpus.Report:
    return corpus.measure(lipsyncer, espeak, 0)


@pytest.fixture(scope="module")
def apart(lipsyncer: Lipsyncer, espeak: Espeak) -> corpus.Report:
    return corpus.measure(lipsyncer, espeak, corpus.APART_GAP_MS)


def test_continuous_speech_every_sentence_aligned(continuous: corpus.Report) -> None:
    assert continuous.sentences == len(corpus.SENTENCES) >= 8
    assert continuous.sentences_all_aligned == continuous.sentences


def test_continuous_speech_word_starts(continuous: corpus.Report, record_property) -> None:
    median, p90 = continuous.stats(continuous.start_errors_ms)
    record_property("continuous_start_median_ms", round(median, 1))
    record_property("continuous_start_p90_ms", round(p90, 1))
    record_property("continuous_realtime_factor", round(continuous.realtime_factor, 1))
    assert median <= 20.0 and p90 <= 40.0, (median, p90)


def test_words_spoken_apart_boundaries(apart: corpus.Report, record_property) -> None:
    assert apart.sentences_all_aligned == apart.sentences >= 8
    median, p90 = apart.stats(apart.boundary_errors_ms)
    record_property("apart_boundary_median_ms", round(median, 1))
    record_property("apart_boundary_p90_ms", round(p90, 1))
    record_property("apart_realtime_factor", round(apart.realtime_factor, 1))
    assert median <= 30.0 and p90 <= 60.0, (median, p90)


def test_lips_close_for_p_b_m(continuous: corpus.Report, apart: corpus.Report) -> None:
    closed = continuous.bilabials_closed + apart.bilabials_closed
    total = continuous.bilabials + apart.bilabials
    assert total >= 40
    assert closed / total >= 0.9, (closed, total)


def test_mouth_rests_in_pauses(continuous: corpus.Report, apart: corpus.Report) -> None:
    rest = continuous.pauses_at_rest + apart.pauses_at_rest
    total = continuous.pauses + apart.pauses
    assert total >= 60
    assert rest / total >= 0.9, (rest, total)


def test_a_word_outside_the_dictionary_is_aligned_through_espeak(
    lipsyncer: Lipsyncer, espeak: Espeak
) -> None:
    text = "Hello Zorblax, please sit down."
    speech = espeak.synthesize(text)
    result = lipsyncer.make_track(speech.samples, speech.sample_rate_hz, text=text)
    words = result.track.words
    assert [w.word for w in words] == ["Hello", "Zorblax", "please", "sit", "down"]
    assert all(w.aligned for w in words), result.notes
    truth = speech.words()[1]
    assert abs(words[1].start - truth.start) < 0.06 and abs(words[1].end - truth.end) < 0.06


def test_without_espeak_an_unknown_word_is_read_letter_by_letter(espeak: Espeak) -> None:
    sphinx = Sphinx()
    text = "Please bring the qwxzt cup."  # espeak-ng spells it out when it speaks
    speech = espeak.synthesize(text)
    audio = prepare_speech(speech.samples, speech.sample_rate_hz)
    alignment = align_transcript(audio, text, sphinx, Pronouncer(sphinx, None))
    assert [w.aligned for w in alignment.words] == [True] * 5
    truth = speech.words()[3]
    got = alignment.words[3]
    assert abs(got.start - truth.start) < 0.06 and abs(got.end - truth.end) < 0.06


def test_without_espeak_an_unpronounceable_word_is_estimated_and_reported(espeak: Espeak) -> None:
    sphinx = Sphinx()
    text = "Please bring the жж cup."
    speech = espeak.synthesize(text)
    audio = prepare_speech(speech.samples, speech.sample_rate_hz)
    alignment = align_transcript(audio, text, sphinx, Pronouncer(sphinx, None))
    words = alignment.words
    assert [w.word for w in words] == ["Please", "bring", "the", "жж", "cup"]
    assert not words[3].aligned and words[4].aligned and words[0].aligned
    assert alignment.notes == (
        "word 4 'жж': no pronunciation (not in the dictionary, espeak-ng unavailable)",
    )
    assert words[2].end <= words[3].start < words[3].end <= words[4].start


def test_a_wrong_transcript_keeps_every_word_in_order(lipsyncer: Lipsyncer, espeak: Espeak) -> None:
    speech = espeak.synthesize("Please bring me the black cup.")
    text = "Completely different words are written here instead."
    result = lipsyncer.make_track(speech.samples, speech.sample_rate_hz, text=text)
    words = result.track.words
    assert [w.word for w in words] == text.rstrip(".").split()
    assert not all(w.aligned for w in words)
    assert len(result.notes) == sum(not w.aligned for w in words)
    starts = [w.start for w in words]
    assert starts == sorted(starts)
    assert all(0.0 <= w.start <= w.end <= result.track.duration + 1e-9 for w in words)


def test_extra_words_at_the_end_are_estimated(lipsyncer: Lipsyncer, espeak: Espeak) -> None:
    speech = espeak.synthesize("Thank you very much.")
    result = lipsyncer.make_track(
        speech.samples, speech.sample_rate_hz, text="Thank you very much for coming in today."
    )
    flags = [w.aligned for w in result.track.words]
    assert flags[:3] == [True, True, True]
    assert flags[4:] == [False] * 4
    # A known weakness: the relaxed aligner may also skip the last spoken word ("much").


def test_silence_with_a_transcript_gives_estimated_words_at_rest(lipsyncer: Lipsyncer) -> None:
    result = lipsyncer.make_track(np.zeros(32000, np.int16), 16000, text="nobody speaks here")
    track = result.track
    assert len(track.words) == 3 and not any(w.aligned for w in track.words)
    assert all(0.0 <= w.start <= w.end <= track.duration for w in track.words)
    assert track.visemes[0].start == 0.0 and track.visemes[-1].end == track.duration


def test_phone_recognition_without_a_transcript(lipsyncer: Lipsyncer, espeak: Espeak) -> None:
    speech = espeak.synthesize("Please bring me the black cup.", word_gap_ms=200)
    result = lipsyncer.make_track(speech.samples, speech.sample_rate_hz)
    track = result.track
    assert result.method == "phone-recognition" and track.words == ()
    assert len(track.phones) >= 10
    visemes = {c.viseme for c in track.visemes}
    assert Viseme.SIL in visemes and len(visemes) >= 5
    for a, b in speech.pauses(0.15):
        assert track.viseme_at((a + b) / 2) is Viseme.SIL


def test_other_sample_rates_and_stereo_give_the_same_words(
    lipsyncer: Lipsyncer, espeak: Espeak
) -> None:
    text = "Could you move a little closer?"
    speech = espeak.synthesize(text)
    base = lipsyncer.make_track(speech.samples, speech.sample_rate_hz, text=text).track
    stereo = np.stack([speech.samples, speech.samples], axis=1).astype(np.float32) / 32768
    other = lipsyncer.make_track(stereo, speech.sample_rate_hz, text=text).track
    for a, b in zip(base.words, other.words, strict=True):
        assert abs(a.start - b.start) <= 0.02 and abs(a.end - b.end) <= 0.02


# ------------------------------------------------------------------ the ladder, with fakes
class FakeSphinx(Sphinx):
    """Decodes by a script: strict and relaxed answers given, phones never (second pass)."""

    def __init__(self, strict: list[Segment] | None, relaxed: list[Segment] | None) -> None:
        self.answers = {False: strict, True: relaxed}
        self.calls: list[bool] = []

    def pronunciations(self, word: str) -> list[str]:
        return ["AH B"]

    def decode(
        self,
        audio: SpeechAudio,
        transitions: Sequence[Transition],
        final_state: int,
        *,
        relaxed: bool = False,
    ) -> list[Segment] | None:
        self.calls.append(relaxed)
        return self.answers[relaxed]

    def phone_alignment(self) -> None:
        return None


def seg(name: str, start: float, end: float) -> Segment:
    return Segment(name, name, start, end, name.startswith("<"))


@pytest.fixture(scope="module")
def three_tones() -> SpeechAudio:
    rate = 16000
    t = np.arange(rate // 4) / rate
    tone = 0.5 * np.sin(2 * np.pi * 220 * t)
    quiet = np.zeros(rate // 4)
    return prepare_speech(np.concatenate([quiet, tone, quiet, tone, quiet, tone, quiet]), rate)


def test_strict_success_stops_the_ladder(three_tones: SpeechAudio) -> None:
    sphinx = FakeSphinx([seg("one", 0.25, 0.5), seg("<sil>", 0.5, 0.75), seg("two", 0.75, 1.0),
                         seg("three", 1.25, 1.5)], None)  # fmt: skip
    alignment = align_transcript(three_tones, "one two three", sphinx, Pronouncer(sphinx, None))
    assert sphinx.calls == [False] and alignment.method == "strict"
    assert [(w.start, w.end, w.aligned) for w in alignment.words] == [
        (0.25, 0.5, True), (0.75, 1.0, True), (1.25, 1.5, True),
    ]  # fmt: skip


def test_relaxed_retry_estimates_the_skipped_words(three_tones: SpeechAudio) -> None:
    sphinx = FakeSphinx(None, [seg("one", 0.25, 0.5), seg("three", 1.25, 1.5)])
    alignment = align_transcript(three_tones, "one two three", sphinx, Pronouncer(sphinx, None))
    assert sphinx.calls == [False, True] and alignment.method == "relaxed"
    one, two, three = alignment.words
    assert (one.aligned, two.aligned, three.aligned) == (True, False, True)
    assert (two.start, two.end) == (0.5, 1.25)  # the gap between its aligned neighbours
    assert alignment.notes == ("word 2 'two': skipped by the relaxed aligner",)
    assert [p.phone for p in alignment.phones if two.start <= p.start < two.end] == ["AH", "B"]


def test_no_path_at_all_spreads_the_words_over_the_voiced_regions(three_tones: SpeechAudio) -> None:
    sphinx = FakeSphinx(None, None)
    alignment = align_transcript(three_tones, "one two three", sphinx, Pronouncer(sphinx, None))
    assert alignment.method == "spread" and not any(w.aligned for w in alignment.words)
    spans = [(round(w.start, 2), round(w.end, 2)) for w in alignment.words]
    assert spans == [(0.25, 0.5), (0.75, 1.0), (1.25, 1.5)]  # one word per tone


def test_a_word_aligned_to_silence_is_not_counted_as_aligned(three_tones: SpeechAudio) -> None:
    sphinx = FakeSphinx([seg("one", 0.25, 0.5), seg("two", 0.5, 0.74), seg("three", 0.75, 1.5)],
                        None)  # fmt: skip
    alignment = align_transcript(three_tones, "one two three", sphinx, Pronouncer(sphinx, None))
    assert [w.aligned for w in alignment.words] == [True, False, True]
    assert alignment.notes == ("word 2 'two': aligned to silence",)


def test_an_empty_transcript_aligns_nothing(three_tones: SpeechAudio) -> None:
    sphinx = FakeSphinx(None, None)
    alignment = align_transcript(three_tones, " ,.; ", sphinx, Pronouncer(sphinx, None))
    assert alignment.words == () and alignment.method == "empty" and sphinx.calls == []
