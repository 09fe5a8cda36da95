"""espeak-ng through its C library: phonemes of any text, and speech with exact phone timings.

Two uses in lip sync (formats.md §4.3):

* :meth:`Espeak.phonemes` gives the IPA phonemes of text that the pronunciation dictionary
  lacks (names, made-up words, numbers), which :mod:`woz_app.lipsync.phonemes` turns into
  ARPAbet for the aligner;
* :meth:`Espeak.synthesize` speaks text and returns the samples together with espeak's own
  word and phoneme events, whose sample positions are exact: the ground truth the alignment
  tests measure against, and the viseme source for utterances that espeak itself speaks.

The binding uses :mod:`ctypes` on ``libespeak-ng.so.1`` (Debian package ``libespeak-ng1``).  It
does no audio-device I/O (``AUDIO_OUTPUT_SYNCHRONOUS``: samples come back through a callback)
and reads no clock.  espeak-ng keeps one synthesizer per process, so every call takes the
library's lock; instances are cheap views on that one synthesizer.  When the library is
missing, constructing :class:`Espeak` raises :class:`EspeakUnavailableError` and everything
else in :mod:`woz_app.lipsync` still works (words without a dictionary entry are then
estimated rather than aligned).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import functools
import threading
from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum
from typing import Any

import numpy as np
import numpy.typing as npt

from woz_app.lipsync.errors import EspeakUnavailableError, LipsyncError

__all__ = [
    "DEFAULT_LIBRARY",
    "Espeak",
    "EventKind",
    "SpeechEvent",
    "Synthesis",
    "TimedPhone",
    "TimedWord",
]

DEFAULT_LIBRARY = "libespeak-ng.so.1"
"""The shared library loaded when no path is given (found through the dynamic loader)."""

_AUDIO_OUTPUT_SYNCHRONOUS = 2
_INITIALIZE_PHONEME_EVENTS = 0x0001
_INITIALIZE_PHONEME_IPA = 0x0002
_INITIALIZE_DONT_EXIT = 0x8000
_CHARS_UTF8 = 1
_POS_CHARACTER = 1
_PARAM_RATE = 1
_PARAM_WORDGAP = 7
_PHONEMES_IPA = 0x02
_MAX_TEXT_CHARS = 100_000


class EventKind(Enum):
    """The kinds of espeak-ng events kept in a :class:`Synthesis` (``espeak_EVENT_TYPE``)."""

    WORD = 1
    SENTENCE = 2
    END = 5
    PHONEME = 7


@dataclass(frozen=True, slots=True)
class SpeechEvent:
    """One espeak-ng event of a synthesis.

    Attributes
    ----------
    kind
        Word start, sentence start, clause end or phoneme start.
    time_s
        Position in the synthesized audio, seconds (exact: from the event's sample index).
    text_position
        1-based character position of the word in the text (``WORD``; others carry the
        position of the word they belong to).
    length
        Length of the word in characters (``WORD`` only; 0 otherwise).
    name
        The phoneme in IPA (``PHONEME``); the empty string is a pause.  Empty for other kinds.
    """

    kind: EventKind
    time_s: float
    text_position: int
    length: int
    name: str


@dataclass(frozen=True, slots=True)
class TimedPhone:
    """A phoneme of synthesized speech: IPA name and its interval in seconds."""

    phone: str
    start: float
    end: float


@dataclass(frozen=True, slots=True)
class TimedWord:
    """A word of synthesized speech with its acoustic interval and phonemes.

    ``start`` is where the word's sound begins: the word event when the word follows speech
    directly (a stop's closure is silent but belongs to the word), the first phoneme when it
    follows a pause (a closure after silence cannot be heard).  ``end`` is where the next word
    or a pause begins.
    """

    word: str
    start: float
    end: float
    phones: tuple[TimedPhone, ...]


@dataclass(frozen=True, slots=True)
class Synthesis:
    """Speech synthesized by espeak-ng with its events.

    Attributes
    ----------
    samples
        Mono int16 samples, shape ``(n,)``.
    sample_rate_hz
        espeak-ng's output rate (22050 Hz for its own voices).
    text
        The text that was spoken.
    events
        Word, sentence, end and phoneme events in time order.
    """

    samples: npt.NDArray[np.int16]
    sample_rate_hz: int
    text: str
    events: tuple[SpeechEvent, ...]

    @property
    def duration_s(self) -> float:
        """Length of the audio in seconds."""
        return len(self.samples) / self.sample_rate_hz

    def words(self) -> tuple[TimedWord, ...]:
        """Return the words with their acoustic intervals (see :class:`TimedWord`)."""
        return _words_of(self.text, self.events, self.duration_s)

    def pauses(self, min_s: float = 0.0) -> tuple[tuple[float, float], ...]:
        """Return the silent intervals between words (and after the last) of at least ``min_s``.

        A pause runs from the end of one word to the start of the next (or to the end of the
        audio after the last word).
        """
        words = self.words()
        out: list[tuple[float, float]] = []
        for i, word in enumerate(words):
            nxt = words[i + 1].start if i + 1 < len(words) else self.duration_s
            if nxt - word.end >= min_s and nxt > word.end:
                out.append((word.end, nxt))
        return tuple(out)


class _Event(ctypes.Structure):
    class _Id(ctypes.Union):
        _fields_ = (
            ("number", ctypes.c_int),
            ("name", ctypes.c_char_p),
            ("string", ctypes.c_char * 8),
        )

    _fields_ = (
        ("type", ctypes.c_int),
        ("unique_identifier", ctypes.c_uint),
        ("text_position", ctypes.c_int),
        ("length", ctypes.c_int),
        ("audio_position", ctypes.c_int),
        ("sample", ctypes.c_int),
        ("user_data", ctypes.c_void_p),
        ("id", _Id),
    )


_CALLBACK = ctypes.CFUNCTYPE(
    ctypes.c_int, ctypes.POINTER(ctypes.c_short), ctypes.c_int, ctypes.POINTER(_Event)
)


class _Collector:
    """Receives the synthesis callback's blocks (samples and events) for one call."""

    def __init__(self) -> None:
        self.blocks: list[npt.NDArray[np.int16]] = []
        self.raw_events: list[tuple[int, int, int, int, str]] = []

    def __call__(self, wav: Any, count: int, events: Any) -> int:
        if wav and count > 0:
            self.blocks.append(np.ctypeslib.as_array(wav, (count,)).astype(np.int16))
        i = 0
        while events[i].type != 0:
            event = events[i]
            name = ""
            if event.type == EventKind.PHONEME.value:
                name = bytes(event.id.string).split(b"\0")[0].decode("utf-8", "replace")
            self.raw_events.append(
                (
                    int(event.type),
                    int(event.text_position),
                    int(event.length),
                    int(event.sample),
                    name,
                )
            )
            i += 1
        return 0


class _Library:
    """The loaded library, its lock and the C callback (one per process and path)."""

    def __init__(self, path: str) -> None:
        try:
            self.lib = ctypes.CDLL(path)
        except OSError as exc:
            raise EspeakUnavailableError(
                f"espeak-ng: cannot load {path} ({exc}); install the Debian package "
                "libespeak-ng1 (apt-get install espeak-ng)"
            ) from None
        lib = self.lib
        lib.espeak_Initialize.restype = ctypes.c_int
        lib.espeak_Initialize.argtypes = (ctypes.c_int, ctypes.c_int, ctypes.c_char_p, ctypes.c_int)
        lib.espeak_SetSynthCallback.argtypes = (_CALLBACK,)
        lib.espeak_SetVoiceByName.argtypes = (ctypes.c_char_p,)
        lib.espeak_SetVoiceByName.restype = ctypes.c_int
        lib.espeak_SetParameter.argtypes = (ctypes.c_int, ctypes.c_int, ctypes.c_int)
        lib.espeak_SetParameter.restype = ctypes.c_int
        lib.espeak_Synth.argtypes = (
            ctypes.c_char_p,
            ctypes.c_size_t,
            ctypes.c_uint,
            ctypes.c_int,
            ctypes.c_uint,
            ctypes.c_uint,
            ctypes.c_void_p,
            ctypes.c_void_p,
        )
        lib.espeak_Synth.restype = ctypes.c_int
        lib.espeak_Synchronize.restype = ctypes.c_int
        lib.espeak_TextToPhonemes.argtypes = (
            ctypes.POINTER(ctypes.c_void_p),
            ctypes.c_int,
            ctypes.c_int,
        )
        lib.espeak_TextToPhonemes.restype = ctypes.c_char_p
        options = _INITIALIZE_PHONEME_EVENTS | _INITIALIZE_PHONEME_IPA | _INITIALIZE_DONT_EXIT
        rate = int(lib.espeak_Initialize(_AUDIO_OUTPUT_SYNCHRONOUS, 0, None, options))
        if rate <= 0:
            raise EspeakUnavailableError(
                f"espeak-ng: {path} loaded but found no voice data (install espeak-ng-data)"
            )
        self.sample_rate_hz = rate
        self.lock = threading.Lock()
        self.collector: _Collector | None = None
        self.callback = _CALLBACK(self._on_block)
        lib.espeak_SetSynthCallback(self.callback)

    def _on_block(self, wav: Any, count: int, events: Any) -> int:
        return self.collector(wav, count, events) if self.collector is not None else 0


@functools.cache
def _library(path: str) -> _Library:
    # espeak-ng has one synthesizer per process: initialise it once per library path.
    return _Library(path)


class Espeak:
    """A view on the process's espeak-ng synthesizer with one voice.

    Parameters
    ----------
    voice
        espeak-ng voice name, e.g. ``"en-us"``, ``"en-us+f3"`` or ``"en"``.
    library
        Path or soname of ``libespeak-ng`` (default :data:`DEFAULT_LIBRARY`).

    Raises
    ------
    EspeakUnavailableError
        The library or its voice data is missing, or the voice is unknown.
    """

    def __init__(self, voice: str = "en-us", library: str | None = None) -> None:
        self.voice = voice
        self._lib = _library(library or DEFAULT_LIBRARY)
        with self._lib.lock:
            self._select_voice()

    @property
    def sample_rate_hz(self) -> int:
        """The rate of the samples :meth:`synthesize` returns (Hz)."""
        return self._lib.sample_rate_hz

    def _select_voice(self) -> None:
        if self._lib.lib.espeak_SetVoiceByName(self.voice.encode("utf-8")) != 0:
            raise EspeakUnavailableError(f"espeak-ng: unknown voice '{self.voice}'")

    def phonemes(self, text: str) -> list[str]:
        """Return the IPA phonemes of ``text``, one list entry per word espeak-ng reads.

        Each entry holds the word's phonemes separated by ``_`` with stress marks, e.g.
        ``phonemes("Zorblax")`` → ``["z_ˈoːɹ_b_l_æ_k_s"]``.  Numbers are read out
        (``"42"`` → ``["f_ˈoːɹ_ɾ_i t_ˈuː"]`` is split into two entries).  Empty text gives ``[]``.

        Raises
        ------
        LipsyncError
            ``text`` is longer than 100 000 characters or contains a NUL character.
        """
        _check_text(text)
        mode = _PHONEMES_IPA | (ord("_") << 8)
        out: list[str] = []
        with self._lib.lock:
            self._select_voice()
            buffer = ctypes.create_string_buffer(text.encode("utf-8"))
            pointer = ctypes.c_void_p(ctypes.addressof(buffer))
            while pointer.value:
                result = self._lib.lib.espeak_TextToPhonemes(
                    ctypes.byref(pointer), _CHARS_UTF8, mode
                )
                if result:
                    out.extend(bytes(result).decode("utf-8", "replace").split())
        return out

    def synthesize(self, text: str, *, rate_wpm: int = 175, word_gap_ms: int = 0) -> Synthesis:
        """Speak ``text``; return the samples and espeak-ng's word and phoneme events.

        Parameters
        ----------
        rate_wpm
            Speaking rate in words per minute, 80–450 (espeak-ng's default is 175).
        word_gap_ms
            Extra pause between words in milliseconds (rounded to 10 ms), 0 for none.

        Raises
        ------
        LipsyncError
            Bad text (see :meth:`phonemes`) or a parameter out of range; synthesis failed.
        """
        _check_text(text)
        if not 80 <= rate_wpm <= 450:
            raise LipsyncError(f"espeak-ng: rate_wpm must be 80–450, not {rate_wpm}")
        if not 0 <= word_gap_ms <= 10_000:
            raise LipsyncError(f"espeak-ng: word_gap_ms must be 0–10000, not {word_gap_ms}")
        data = text.encode("utf-8")
        collector = _Collector()
        lib = self._lib.lib
        with self._lib.lock:
            self._select_voice()
            lib.espeak_SetParameter(_PARAM_RATE, int(rate_wpm), 0)
            lib.espeak_SetParameter(_PARAM_WORDGAP, round(word_gap_ms / 10), 0)
            self._lib.collector = collector
            try:
                status = lib.espeak_Synth(
                    data, len(data) + 1, 0, _POS_CHARACTER, 0, _CHARS_UTF8, None, None
                )
                lib.espeak_Synchronize()
            finally:
                self._lib.collector = None
                lib.espeak_SetParameter(_PARAM_WORDGAP, 0, 0)
        if status != 0:
            raise LipsyncError(f"espeak-ng: synthesis failed (status {status})")
        rate = self.sample_rate_hz
        samples = np.concatenate(collector.blocks) if collector.blocks else np.zeros(0, np.int16)
        kinds = {kind.value: kind for kind in EventKind}
        events = tuple(
            SpeechEvent(kinds[kind], sample / rate, position, length, name)
            for kind, position, length, sample, name in collector.raw_events
            if kind in kinds
        )
        return Synthesis(samples, rate, text, events)


def _check_text(text: str) -> None:
    if len(text) > _MAX_TEXT_CHARS:
        raise LipsyncError(f"espeak-ng: text of {len(text)} characters (at most {_MAX_TEXT_CHARS})")
    if "\0" in text:
        raise LipsyncError("espeak-ng: text contains a NUL character")


def _words_of(text: str, events: Sequence[SpeechEvent], duration_s: float) -> tuple[TimedWord, ...]:
    """Group phoneme events into words; see :class:`TimedWord` for the interval rules."""
    drafts: list[dict[str, Any]] = []
    current: dict[str, Any] | None = None
    after_pause = True
    for event in events:
        if event.kind is EventKind.WORD:
            # text_position counts characters from 1 in the text as espeak-ng decoded it.
            start = max(event.text_position - 1, 0)
            spelled = text[start : start + event.length]
            current = {
                "word": spelled,
                "start": event.time_s,
                "end": None,
                "phones": [],
                "after_pause": after_pause,
            }
            drafts.append(current)
        elif event.kind is EventKind.PHONEME:
            if event.name == "":
                after_pause = True
                if current is not None and current["phones"] and current["end"] is None:
                    current["end"] = event.time_s
                    current = None
                continue
            if current is None or current["end"] is not None:
                continue
            if not current["phones"] and current["after_pause"]:
                current["start"] = event.time_s
            current["phones"].append([event.name, event.time_s])
            after_pause = False
    words: list[TimedWord] = []
    kept = [d for d in drafts if d["phones"]]
    for i, draft in enumerate(kept):
        end = draft["end"]
        if end is None:
            end = kept[i + 1]["start"] if i + 1 < len(kept) else duration_s
        starts = [t for _, t in draft["phones"]]
        phones = tuple(
            TimedPhone(name, t, starts[k + 1] if k + 1 < len(starts) else end)
            for k, (name, t) in enumerate(draft["phones"])
        )
        words.append(TimedWord(draft["word"], draft["start"], end, phones))
    return tuple(words)
