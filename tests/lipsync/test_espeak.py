"""espeak-ng through ctypes: phonemes, and synthesis with exact word and phone events."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from woz_app.lipsync import EspeakUnavailableError, LipsyncError, ipa_to_arpabet
from woz_app.lipsync.espeak import Espeak, EventKind
from woz_app.lipsync.transcript import transcript_words


@pytest.fixture(scope="module")
def espeak() -> Espeak:
    return Espeak()


def test_synthesis_returns_audio_and_ordered_events(espeak: Espeak) -> None:
    speech = espeak.synthesize("Hello world, this is a test.")
    assert speech.samples.dtype == np.int16 and speech.sample_rate_hz == 22050
    assert 1.0 < speech.duration_s < 3.0
    times = [e.time_s for e in speech.events]
    assert times == sorted(times) and times[-1] <= speech.duration_s + 1e-9
    kinds = {e.kind for e in speech.events}
    assert {EventKind.WORD, EventKind.PHONEME} <= kinds


def test_words_carry_their_text_intervals_and_phones(espeak: Espeak) -> None:
    text = "Hello world, this is a test."
    speech = espeak.synthesize(text)
    words = speech.words()
    assert [w.word for w in words] == transcript_words(text)
    for word in words:
        assert word.start < word.end
        assert word.phones and word.phones[0].start >= word.start - 1e-9
        assert [p.start for p in word.phones] == sorted(p.start for p in word.phones)
        assert word.phones[-1].end == pytest.approx(word.end)
    for a, b in itertools.pairwise(words):
        assert a.end <= b.start + 1e-9
    assert [p.phone for p in words[0].phones] == ["h", "ə", "l", "oʊ"]
    # the comma makes a pause between "world" and "this"
    assert [(round(a, 2), round(b, 2)) for a, b in speech.pauses(0.1)] == [
        (round(words[1].end, 2), round(words[2].start, 2))
    ]


def test_a_word_gap_puts_a_pause_between_all_words(espeak: Espeak) -> None:
    speech = espeak.synthesize("one two three four", word_gap_ms=300)
    assert len(speech.pauses(0.25)) >= 3


def test_phonemes_of_words_outside_any_dictionary(espeak: Espeak) -> None:
    (zorblax,) = espeak.phonemes("Zorblax")
    assert ipa_to_arpabet(zorblax) == ["Z", "AO", "R", "B", "L", "AE", "K", "S"]
    assert len(espeak.phonemes("42")) == 2  # "forty two"
    assert espeak.phonemes("") == []


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"rate_wpm": 10}, "rate_wpm"),
        ({"rate_wpm": 1000}, "rate_wpm"),
        ({"word_gap_ms": -5}, "word_gap_ms"),
    ],
)
def test_bad_parameters(espeak: Espeak, kwargs: dict[str, int], needle: str) -> None:
    with pytest.raises(LipsyncError, match=needle):
        espeak.synthesize("hello", **kwargs)


@pytest.mark.parametrize("text", ["a\0b", "x" * 100_001])
def test_bad_text(espeak: Espeak, text: str) -> None:
    with pytest.raises(LipsyncError):
        espeak.phonemes(text)


def test_a_missing_library_is_a_clear_error() -> None:
    with pytest.raises(EspeakUnavailableError, match="cannot load /nonexistent/libespeak"):
        Espeak(library="/nonexistent/libespeak-ng.so.1")


def test_an_unknown_voice_is_a_clear_error() -> None:
    with pytest.raises(EspeakUnavailableError, match="unknown voice"):
        Espeak(voice="no-such-voice")
