"""Speech synthesis: festival and espeak-ng with their phone timings, and what is made of them."""

from __future__ import annotations

import shutil
import wave
from pathlib import Path

import numpy as np
import pytest

from woz_app.behaviour import gesture_time, parse_gesture_time
from woz_app.lipsync import PHONE_VISEMES, track_from_json, track_to_json
from woz_app.lipsync.track import TrackPhone, TrackWord
from woz_app.speech import (
    Speech,
    SpeechError,
    SynthesizerUnavailableError,
    open_synthesizer,
    read_wav,
    write_wav,
)
from woz_app.speech.espeak import EspeakSpeech
from woz_app.speech.festival import Festival, _timings
from woz_app.speech.latency import TEN_WORD_SENTENCES, measure_latency
from woz_app.speech.text import MAX_TEXT_CHARS, clean_text

needs_festival = pytest.mark.skipif(
    shutil.which("festival") is None, reason="festival is not installed (scripts/dev setup)"
)

SENTENCE = "Hello there, how has your day been so far today?"


@pytest.fixture(scope="module")
def festival():
    if shutil.which("festival") is None:
        pytest.skip("festival is not installed (scripts/dev setup)")
    synth = Festival()
    yield synth
    synth.close()


def _check_speech(speech: Speech, words: int) -> None:
    assert speech.samples.dtype == np.int16 and speech.samples.ndim == 1
    assert np.abs(speech.samples.astype(int)).max() > 1000  # it is not silence
    assert len(speech.words) == words
    starts = [p.start for p in speech.phones]
    assert starts == sorted(starts)
    for phone in speech.phones:
        assert phone.phone in PHONE_VISEMES, phone  # ARPAbet, no stress digits
        assert 0.0 <= phone.start < phone.end <= speech.duration_s + 1e-6
    track = speech.track("x.wav")
    back = track_from_json(track_to_json(track), "x.json")
    assert [(c.viseme, round(c.start, 4)) for c in back.visemes] == [
        (c.viseme, round(c.start, 4)) for c in track.visemes
    ]
    assert track.visemes[0].start == 0.0
    assert track.visemes[-1].end == pytest.approx(speech.duration_s, abs=1e-3)
    assert {c.viseme.value for c in track.visemes} >= {"sil", "aa"}


@needs_festival
def test_festival_speaks_with_its_own_phone_timings(festival: Festival) -> None:
    speech = festival.synthesize(SENTENCE)
    _check_speech(speech, words=10)
    assert speech.sample_rate_hz == 32000  # the slt HTS voice's own rate
    assert [w.word for w in speech.words][:3] == ["Hello", "there", "how"]
    assert [p.phone for p in speech.phones][:5] == ["HH", "AH", "L", "OW", "DH"]
    assert speech.synthesizer == "festival:cmu_us_slt_arctic_hts"
    # a word mark lands on the word festival spoke
    at = gesture_time(parse_gesture_time("word:day"), SENTENCE, speech.words, speech.duration_s)
    assert at == pytest.approx(speech.words[5].start)


@needs_festival
def test_festival_says_backchannels_instead_of_spelling_them(festival: Festival) -> None:
    speech = festival.synthesize("Mm-hm.")
    assert [p.phone for p in speech.phones] == ["AH", "M", "HH", "AH", "M"]
    assert len(speech.words) == 2  # not "M M H M"


@needs_festival
@pytest.mark.parametrize(
    "text",
    [
        'She said "(quit)" and left.',
        'Backslash \\" ) (exit) ("',
        "two\nlines\there",
        "Ünïcödé café",
    ],
)
def test_festival_quotes_any_text_safely(festival: Festival, text: str) -> None:
    speech = festival.synthesize(text)
    assert speech.duration_s > 0.2
    assert festival.synthesize("Still here.").words[-1].word == "here"


@needs_festival
def test_festival_restarts_after_its_process_died(festival: Festival) -> None:
    assert festival._process is not None
    festival._process.kill()
    festival._process.wait()
    assert len(festival.synthesize("Back again.").words) == 2


@needs_festival
def test_festival_resamples_and_trims(tmp_path: Path) -> None:
    with Festival(sample_rate_hz=22050) as synth:
        speech = synth.synthesize("Thank you.")
    assert speech.sample_rate_hz == 22050
    first = speech.phones[0].start
    assert first > 0.1  # festival starts with a pause
    trimmed = speech.trimmed(lead_s=0.02, tail_s=0.05)
    assert trimmed.phones[0].start == pytest.approx(0.02, abs=1 / 22050)
    assert trimmed.duration_s == pytest.approx(speech.phones[-1].end - first + 0.07, abs=2 / 22050)
    assert [p.phone for p in trimmed.phones] == [p.phone for p in speech.phones]
    _check_speech(trimmed, words=2)


def test_festival_missing_program_or_voice() -> None:
    with pytest.raises(SynthesizerUnavailableError, match="apt-get install festival"):
        Festival(executable="no-such-festival-program")
    with pytest.raises(SynthesizerUnavailableError, match="not a voice name"):
        Festival(voice="x) (quit")


@needs_festival
def test_festival_unknown_voice() -> None:
    with pytest.raises(SynthesizerUnavailableError, match="voice 'no_such_voice' is not avail"):
        Festival(voice="no_such_voice")


def test_festival_output_parsing() -> None:
    lines = [
        "seg pau 0.165",
        "seg hh 0.255",
        "seg ax 0.285",
        "seg pau 0.4",
        "seg dx 0.45",
        "word Hello 0.165 0.285",
        "word x 0.5 0.4",
        "seg",
        "seg ow nan?",
    ]
    phones, words = _timings(lines)
    assert phones == (
        TrackPhone("HH", 0.165, 0.255),
        TrackPhone("AH", 0.255, 0.285),
        TrackPhone("D", 0.4, 0.45),
    )
    assert words == (TrackWord("Hello", 0.165, 0.285),)


def test_espeak_speaks_with_its_own_phone_timings() -> None:
    synth = EspeakSpeech()
    speech = synth.synthesize(SENTENCE)
    _check_speech(speech, words=10)
    assert speech.sample_rate_hz == 22050
    assert speech.synthesizer == "espeak:en-us+f3"
    assert [p.phone for p in speech.phones][:2] == ["HH", "AH"]


def test_open_synthesizer() -> None:
    assert open_synthesizer("espeak").name.startswith("espeak:")
    with pytest.raises(ValueError, match="unknown synthesizer"):
        open_synthesizer("sam")
    first = open_synthesizer()
    try:
        expected = "festival:" if shutil.which("festival") else "espeak:"
        assert first.name.startswith(expected)
    finally:
        first.close()


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("Hello.", "Hello."),
        ('Say "hi"\nnow\\', "Say hi now"),
        ("It\u2019s  \t fine", "It's fine"),
        ("\x00\x07ok", "ok"),
    ],
)
def test_clean_text(text: str, expected: str) -> None:
    assert clean_text(text) == expected


@pytest.mark.parametrize("text", ["", "   ", "?!", '"\\"', "x" * (MAX_TEXT_CHARS + 1)])
def test_clean_text_refuses(text: str) -> None:
    with pytest.raises(SpeechError):
        clean_text(text)


def test_synthesizers_refuse_empty_text() -> None:
    with pytest.raises(SpeechError, match="nothing to say"):
        EspeakSpeech().synthesize("...")


def test_wav_round_trip_and_stereo(tmp_path: Path) -> None:
    samples = (np.arange(-500, 500) * 30).astype(np.int16)
    write_wav(tmp_path / "a.wav", samples, 16000)
    back, rate = read_wav(tmp_path / "a.wav")
    assert rate == 16000 and np.array_equal(back, samples)
    with wave.open(str(tmp_path / "s.wav"), "wb") as out:
        out.setnchannels(2)
        out.setsampwidth(2)
        out.setframerate(8000)
        out.writeframes(np.array([[100, 300], [-100, -300]], "<i2").tobytes())
    mono, rate = read_wav(tmp_path / "s.wav")
    assert rate == 8000 and mono.tolist() == [200, -200]
    (tmp_path / "bad.wav").write_bytes(b"RIFF....WAVEjunk")
    with pytest.raises(ValueError, match="not a PCM WAV"):
        read_wav(tmp_path / "bad.wav")


def _speech(duration: float = 1.0, rate: int = 16000) -> Speech:
    n = int(duration * rate)
    samples = (np.sin(np.arange(n) * 0.05) * 5000).astype(np.int16)
    return Speech(
        samples,
        rate,
        "ma",
        (TrackWord("ma", 0.4, 0.6),),
        (TrackPhone("M", 0.4, 0.5), TrackPhone("AA", 0.5, 0.6)),
        "test",
        0.0,
    )


def test_resampled_keeps_times_and_length() -> None:
    speech = _speech()
    out = speech.resampled(22050)
    assert out.sample_rate_hz == 22050 and len(out.samples) == 22050
    assert out.phones == speech.phones
    assert speech.resampled(16000) is speech
    with pytest.raises(ValueError):
        speech.resampled(100)


def test_trimmed_shifts_every_time() -> None:
    out = _speech().trimmed(lead_s=0.1, tail_s=0.1)
    assert out.duration_s == pytest.approx(0.4, abs=1e-3)
    assert out.phones[0] == TrackPhone("M", pytest.approx(0.1), pytest.approx(0.2))
    assert out.words[0].start == pytest.approx(0.1)
    empty = Speech(np.zeros(10, np.int16), 16000, "", (), (), "test", 0.0)
    assert empty.trimmed() is empty


class _FakeSynth:
    name = "fake"

    def __init__(self) -> None:
        self.calls = 0

    def synthesize(self, text: str) -> Speech:
        self.calls += 1
        speech = _speech()
        return Speech(speech.samples, 16000, text, (), (), "fake", 0.001 * self.calls)

    def close(self) -> None:
        pass


def test_measure_latency_statistics() -> None:
    synth = _FakeSynth()
    stats = measure_latency(synth, ["a b", "c d"], rounds=3)
    assert synth.calls == 7  # one warm-up
    assert stats.count == 6 and stats.synthesizer == "fake"
    assert stats.p50_ms == pytest.approx(4.5) and stats.max_ms == pytest.approx(7.0)
    assert all(len(s.split()) == 10 for s in TEN_WORD_SENTENCES)
    with pytest.raises(ValueError):
        measure_latency(synth, [])


def test_module_examples() -> None:
    import doctest

    from woz_app.speech import text

    result = doctest.testmod(text)
    assert result.attempted >= 1 and result.failed == 0
