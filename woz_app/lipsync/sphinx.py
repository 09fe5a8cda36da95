"""pocketsphinx as a forced aligner (finite-state grammars) and as a phone recognizer.

The thin layer over ``pocketsphinx.Decoder`` (pocketsphinx 5; its en-us acoustic model,
CMUdict and phone language model ship in the wheel).  :mod:`woz_app.lipsync.align` builds the
grammars and decides what to do when decoding fails; this module only runs the decoder and
converts its frames (10 ms) to seconds.

* :meth:`Sphinx.decode` runs a grammar given as transitions between numbered states (word or
  empty), with pronunciation variants and silences/fillers allowed at every state
  (pocketsphinx's ``fsgusealtpron`` and ``fsgusefiller``), and returns the word segments or
  ``None`` when no path reaches the final state ("final result does not match the grammar").
* :meth:`Sphinx.phone_alignment` runs the second pass on the last successful decode and
  returns every word's phones.
* :meth:`Sphinx.recognize_phones` decodes phones without a transcript (allphone search with
  the phone trigram model).

Two decoders exist per :class:`Sphinx`: the normal one and, created on first use, a relaxed one
with much wider beams (``relaxed=True``).  Decoding reads no clock; it is deterministic.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from woz_app.lipsync.errors import AlignerUnavailableError, LipsyncError
from woz_app.lipsync.speech_audio import FRAME_S, SpeechAudio

__all__ = ["Segment", "Sphinx", "Transition"]

_STRICT_BEAMS = {"beam": 1e-48, "wbeam": 7e-29, "pbeam": 1e-48}
_RELAXED_BEAMS = {"beam": 1e-90, "wbeam": 1e-70, "pbeam": 1e-90, "maxhmmpf": 100_000}
_FILLER_NAMES = frozenset(
    {"<s>", "</s>", "<sil>", "[NOISE]", "[SPEECH]", "SIL", "NSN", "SPN", "+NSN+", "+SPN+"}
)


@dataclass(frozen=True, slots=True)
class Segment:
    """A word (or phone) the decoder found, with its interval in seconds.

    ``name`` is the dictionary entry without a variant suffix (``"the"`` for ``"the(2)"``);
    ``variant`` is the entry as decoded.  ``filler`` is true for silence and noise models.
    """

    name: str
    variant: str
    start: float
    end: float
    filler: bool


Transition = tuple[int, int, str | None]
"""``(from_state, to_state, word)``; ``word`` ``None`` is an empty (skip) transition."""


def _base(name: str) -> str:
    return name.split("(", 1)[0] if name.endswith(")") and "(" in name else name


def _segment(name: str, start_frame: int, end_frame: int) -> Segment:
    return Segment(
        _base(name),
        name,
        start_frame * FRAME_S,
        (end_frame + 1) * FRAME_S,
        name in _FILLER_NAMES or name.startswith(("[", "+", "<")),
    )


class Sphinx:
    """pocketsphinx decoders for one job: alignment grammars and phone recognition.

    Parameters
    ----------
    silence_probability
        Probability of an optional silence at each grammar state (0–1).
    skip_probability
        Probability of skipping a word in relaxed grammars built by the caller (kept here so
        the aligner's settings live together; 0–1).

    Raises
    ------
    AlignerUnavailableError
        pocketsphinx is not installed or its model cannot be loaded.
    """

    def __init__(self, *, silence_probability: float = 0.1, skip_probability: float = 1e-4):
        try:
            import pocketsphinx
        except ImportError as exc:  # pragma: no cover - a declared dependency
            raise AlignerUnavailableError(
                f"pocketsphinx cannot be imported ({exc}); reinstall woz-app (scripts/dev setup)"
            ) from None
        self._ps: Any = pocketsphinx
        self.silence_probability = silence_probability
        self.skip_probability = skip_probability
        self._decoders: dict[str, Any] = {}
        self._added: dict[str, str] = {}
        self._last: tuple[Any, bytes] | None = None
        self._grammars = 0

    def _decoder(self, kind: str) -> Any:
        found = self._decoders.get(kind)
        if found is not None:
            return found
        ps = self._ps
        options: dict[str, Any] = {"loglevel": "FATAL", "dither": False}
        if kind == "phones":
            options.update(
                allphone=ps.get_model_path("en-us/en-us-phone.lm.bin"),
                lm=None,
                backtrace=False,
                beam=1e-60,
                pbeam=1e-60,
                lw=2.0,
                pip=0.5,
            )
        else:
            options.update(_RELAXED_BEAMS if kind == "relaxed" else _STRICT_BEAMS)
        try:
            decoder = ps.Decoder(**options)
        except (RuntimeError, ValueError, OSError) as exc:
            raise AlignerUnavailableError(f"pocketsphinx: cannot load its model ({exc})") from None
        if kind != "phones":
            for word, phones in self._added.items():
                decoder.add_word(word, phones, True)
        self._decoders[kind] = decoder
        return decoder

    # ------------------------------------------------------------------ dictionary
    def pronunciations(self, word: str) -> list[str]:
        """Return the dictionary's pronunciations of ``word`` (ARPAbet strings), [] if none."""
        decoder = self._decoder("strict")
        found: list[str] = []
        name = word
        k = 1
        while True:
            phones = decoder.lookup_word(name)
            if phones is None:
                break
            found.append(str(phones))
            k += 1
            name = f"{word}({k})"
        return found

    def add_word(self, word: str, phones: Sequence[str]) -> None:
        """Add ``word`` with the ARPAbet ``phones`` to the dictionary of every decoder.

        Raises
        ------
        LipsyncError
            No phones, or pocketsphinx refused them.
        """
        if not phones:
            raise LipsyncError(f"no phones for '{word}'")
        text = " ".join(phones)
        for kind, decoder in self._decoders.items():
            if kind == "phones":
                continue
            try:
                decoder.add_word(word, text, True)
            except RuntimeError as exc:
                raise LipsyncError(f"pocketsphinx refused '{word}' as {text} ({exc})") from None
        self._added[word] = text

    # ------------------------------------------------------------------ decoding
    @staticmethod
    def _process(decoder: Any, data: bytes) -> None:
        """Decode one whole utterance from a freshly reset front end.

        pocketsphinx's front end keeps state from one utterance to the next (its noise
        statistics among others), which made a decode depend on what was decoded before: the
        same audio aligned on a fresh decoder and failed on a used one.  Resetting the front
        end (cheap; the models stay loaded) makes every decode a function of its input only.
        """
        decoder.reinit_feat()
        decoder.start_utt()
        decoder.process_raw(data, full_utt=True)
        decoder.end_utt()

    def decode(
        self,
        audio: SpeechAudio,
        transitions: Sequence[Transition],
        final_state: int,
        *,
        relaxed: bool = False,
    ) -> list[Segment] | None:
        """Decode ``audio`` with the grammar; return its segments, or ``None`` on failure.

        The grammar starts at state 0 and must end in ``final_state``; an optional silence
        (and pocketsphinx's fillers) is allowed at every state.  Word transitions of one state
        pair share the probability evenly; empty transitions get ``skip_probability``.
        Segments are in time order and include fillers (``filler`` true).
        """
        decoder = self._decoder("relaxed" if relaxed else "strict")
        counts: dict[tuple[int, int], int] = {}
        for src, dst, word in transitions:
            if word is not None:
                counts[(src, dst)] = counts.get((src, dst), 0) + 1
        rows: list[tuple[Any, ...]] = []
        for src, dst, word in transitions:
            if word is None:
                rows.append((src, dst, self.skip_probability))
            else:
                rows.append((src, dst, 1.0 / counts[(src, dst)], word))
        self._grammars += 1
        name = f"g{self._grammars}"
        try:
            fsg = decoder.create_fsg(name, 0, final_state, rows)
            fsg.add_silence("<sil>", -1, self.silence_probability)
            decoder.add_fsg(name, fsg)
            decoder.activate_search(name)
        except (RuntimeError, ValueError, KeyError) as exc:
            raise LipsyncError(f"pocketsphinx rejected the alignment grammar ({exc})") from None
        data = audio.pcm.tobytes()
        try:
            self._process(decoder, data)
        except RuntimeError:
            return None
        hyp = decoder.hyp()
        if hyp is None:
            return None
        segments = [
            _segment(str(s.word), int(s.start_frame), int(s.end_frame)) for s in decoder.seg()
        ]
        self._last = (decoder, data)
        return segments

    def phone_alignment(self) -> list[tuple[Segment, list[Segment]]] | None:
        """Return each word of the last successful :meth:`decode` with its phones.

        ``None`` when there was no successful decode or the second pass failed.
        """
        if self._last is None:
            return None
        decoder, data = self._last
        try:
            decoder.set_alignment()
            self._process(decoder, data)
            alignment = decoder.get_alignment()
        except RuntimeError:
            return None
        if alignment is None:
            return None
        out: list[tuple[Segment, list[Segment]]] = []
        for word in alignment:
            start, duration = int(word.start), int(word.duration)
            phones = [
                _segment(str(p.name), int(p.start), int(p.start) + int(p.duration) - 1)
                for p in word
            ]
            out.append((_segment(str(word.name), start, start + duration - 1), phones))
        decoder.activate_search()
        return out

    def recognize_phones(self, audio: SpeechAudio) -> list[Segment]:
        """Return the phones recognized in ``audio`` without a transcript (fillers included)."""
        decoder = self._decoder("phones")
        try:
            self._process(decoder, audio.pcm.tobytes())
        except RuntimeError as exc:
            raise LipsyncError(f"pocketsphinx phone recognition failed ({exc})") from None
        if decoder.hyp() is None:
            return []
        return [_segment(str(s.word), int(s.start_frame), int(s.end_frame)) for s in decoder.seg()]
