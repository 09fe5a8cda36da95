"""espeak-ng text-to-speech, through the C binding of :mod:`woz_app.lipsync.espeak`.

espeak-ng reports the sample position of every phoneme it speaks; the phonemes come in IPA
and are turned into ARPAbet with :func:`woz_app.lipsync.phonemes.ipa_to_arpabet` (a symbol
that gives two ARPAbet phones shares its interval evenly).  espeak-ng is the fallback where
festival is not installed: robotic, but fast (a 10-word sentence in a few tens of ms).
"""

from __future__ import annotations

import time

from woz_app.lipsync.errors import EspeakUnavailableError, LipsyncError
from woz_app.lipsync.espeak import Espeak as _Espeak
from woz_app.lipsync.phonemes import ipa_to_arpabet
from woz_app.lipsync.track import TrackPhone, TrackWord
from woz_app.speech.errors import SpeechError, SynthesizerUnavailableError
from woz_app.speech.speech import Speech
from woz_app.speech.text import clean_text

__all__ = ["DEFAULT_ESPEAK_VOICE", "EspeakSpeech"]

DEFAULT_ESPEAK_VOICE = "en-us+f3"
"""US English with a female variant (closest to festival's slt voice)."""


class EspeakSpeech:
    """Speak with espeak-ng; :meth:`synthesize` is thread-safe (espeak-ng's lock).

    Parameters
    ----------
    voice
        An espeak-ng voice, e.g. ``"en-us"`` or ``"en-us+f3"``.
    rate_wpm
        Speaking rate in words per minute (80–450).

    Raises
    ------
    SynthesizerUnavailableError
        libespeak-ng or the voice is missing.
    """

    def __init__(self, voice: str = DEFAULT_ESPEAK_VOICE, *, rate_wpm: int = 165) -> None:
        try:
            self._espeak = _Espeak(voice)
        except EspeakUnavailableError as exc:
            raise SynthesizerUnavailableError(str(exc)) from None
        self.voice = voice
        self.rate_wpm = rate_wpm

    @property
    def name(self) -> str:
        """``"espeak:<voice>"``."""
        return f"espeak:{self.voice}"

    def close(self) -> None:
        """Nothing to release (espeak-ng lives in this process)."""

    def synthesize(self, text: str) -> Speech:
        """Speak ``text``; return the samples and espeak-ng's word and phone timings.

        Raises
        ------
        SpeechError
            Empty or too long text, or espeak-ng failed.
        """
        spoken = clean_text(text)
        started = time.perf_counter()
        try:
            synthesis = self._espeak.synthesize(spoken, rate_wpm=self.rate_wpm)
        except LipsyncError as exc:
            raise SpeechError(str(exc)) from None
        elapsed = time.perf_counter() - started
        words: list[TrackWord] = []
        phones: list[TrackPhone] = []
        for word in synthesis.words():
            words.append(TrackWord(word.word, word.start, word.end))
            for phone in word.phones:
                names = ipa_to_arpabet(phone.phone)
                if not names or phone.end <= phone.start:
                    continue
                step = (phone.end - phone.start) / len(names)
                for k, name in enumerate(names):
                    phones.append(
                        TrackPhone(name, phone.start + k * step, phone.start + (k + 1) * step)
                    )
        return Speech(
            samples=synthesis.samples,
            sample_rate_hz=synthesis.sample_rate_hz,
            text=text,
            words=tuple(words),
            phones=tuple(phones),
            synthesizer=self.name,
            synth_s=elapsed,
        )
