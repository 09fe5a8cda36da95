"""Forced alignment of a transcript to speech, with fallbacks that never lose a word.

pocketsphinx's plain ``set_align_text`` fails outright on much synthesized and some natural
speech ("final result does not match the grammar").  :func:`align_transcript` therefore goes
down a ladder and stops at the first rung that works::

    1. pronunciations  every word from CMUdict (all its variants); a word CMUdict lacks gets
                       espeak-ng's phonemes (names, numbers, made-up words), or without
                       espeak-ng is read letter by letter ("USB"); else it is estimated
    2. strict grammar  the words in order, optional silence and fillers between any two,
                       every variant allowed                        -> words "aligned"
    3. relaxed retry   much wider beams, and each word may be skipped at a small cost; the
                       words found are aligned, the skipped ones estimated between them
    4. spread          no path at all: the words are spread over the voiced regions in
                       proportion to their phone counts           -> all "estimated"

Word edges next to a pause are moved out of the silence onto the sound (the aligner blurs
them by a frame or two).  A word counts as aligned only if the decoder placed it *and* its
interval holds sound (at least 20 ms above the background); otherwise it is reported as
estimated.  An estimated word
is placed between its aligned neighbours, in proportion to its phone count, and gets its
dictionary phones spread evenly over its interval, so the mouth still moves.

Phones come from pocketsphinx's second (phone-level) pass over the aligned words.  All times
are seconds from the start of the audio; nothing here reads a clock.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from woz_app.lipsync.errors import EspeakUnavailableError, LipsyncError
from woz_app.lipsync.phonemes import ipa_to_arpabet
from woz_app.lipsync.speech_audio import FRAME_S, SpeechAudio, frame_levels_db, voiced_regions
from woz_app.lipsync.sphinx import Segment, Sphinx, Transition
from woz_app.lipsync.track import TrackPhone, TrackWord
from woz_app.lipsync.transcript import MAX_WORDS, dictionary_key, transcript_words

__all__ = ["Alignment", "Pronouncer", "align_transcript"]

_DIGITS = dict(
    zip(
        "0123456789",
        ("zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine"),
        strict=True,
    )
)
_MIN_SOUND_S = 0.02
_MIN_ESTIMATE_S = 0.05
_SOUND_MARGIN_DB = 6.0
_EDGE_MARGIN_DB = 12.0


@dataclass(frozen=True, slots=True)
class Alignment:
    """Words and phones of a transcript in the audio.

    Attributes
    ----------
    words
        One entry per transcript word, in order; ``aligned`` false where estimated.
    phones
        ARPAbet phones of the words in time order (silences are the gaps between them).
    method
        The rung that produced the words: ``"strict"``, ``"relaxed"`` or ``"spread"``
        (``"empty"`` for a transcript without words).
    notes
        One line per word that was not truly aligned, and why.
    """

    words: tuple[TrackWord, ...]
    phones: tuple[TrackPhone, ...]
    method: str
    notes: tuple[str, ...] = field(default=())


class Pronouncer:
    """Pronunciations for the aligner: CMUdict first, espeak-ng for everything else.

    Parameters
    ----------
    sphinx
        The decoders whose dictionary is looked up and extended.
    espeak
        A phonemizer with ``phonemes(text) -> list[str]`` (IPA), or ``None`` for none; words
        outside the dictionary are then unpronounceable (estimated, never aligned).
    """

    def __init__(self, sphinx: Sphinx, espeak: object | None) -> None:
        self.sphinx = sphinx
        self.espeak = espeak
        self._cache: dict[str, list[str] | None] = {}

    def phones(self, word: str) -> list[str] | None:
        """Return the first pronunciation of ``word`` (ARPAbet), adding it when needed.

        ``None`` when neither the dictionary nor espeak-ng can pronounce it.
        """
        key = dictionary_key(word)
        if key in self._cache:
            return self._cache[key]
        found = self.sphinx.pronunciations(key)
        phones: list[str] | None = found[0].split() if found else None
        if phones is None and self.espeak is not None:
            ipa = self.espeak.phonemes(word)  # type: ignore[attr-defined]
            phones = ipa_to_arpabet(" ".join(ipa)) or None
        if phones is None:
            phones = self._spelled(key)
        if phones is not None and not found:
            self.sphinx.add_word(key, phones)
        self._cache[key] = phones
        return phones

    def _spelled(self, key: str) -> list[str] | None:
        """Return the word read letter by letter ("USB", "qwxzt"), or None if it cannot be."""
        if not key.isascii() or len(key) > 12:
            return None
        phones: list[str] = []
        for char in key:
            if char == "'":
                continue
            name = _DIGITS.get(char, char)
            found = self.sphinx.pronunciations(name)
            if not found:
                return None
            phones.extend(found[0].split())
        return phones or None


def align_transcript(
    audio: SpeechAudio, text: str, sphinx: Sphinx, pronouncer: Pronouncer
) -> Alignment:
    """Align the words of ``text`` to ``audio`` (see the module docstring for the ladder).

    Raises
    ------
    LipsyncError
        The transcript has more than :data:`~woz_app.lipsync.transcript.MAX_WORDS` words.
    """
    words = transcript_words(text)
    if len(words) > MAX_WORDS:
        raise LipsyncError(f"the transcript has {len(words)} words (at most {MAX_WORDS})")
    if not words:
        return Alignment((), (), "empty")
    prons = [pronouncer.phones(w) for w in words]
    keys = [dictionary_key(w) for w in words]
    sayable = [i for i, p in enumerate(prons) if p]
    notes: list[str] = [
        f"word {i + 1} '{words[i]}': no pronunciation (not in the dictionary"
        + (", espeak-ng unavailable)" if pronouncer.espeak is None else ", espeak-ng gave none)")
        for i, p in enumerate(prons)
        if not p
    ]
    placed: dict[int, tuple[float, float]] = {}
    positions: dict[int, int] = {}
    segments: list[Segment] | None = None
    method = "spread"
    if sayable:
        segments = sphinx.decode(
            audio, _chain([keys[i] for i in sayable], skips=False), len(sayable)
        )
        matched = _match(segments, [keys[i] for i in sayable]) if segments else None
        if matched is not None and len(matched) == len(sayable):
            method = "strict"
        else:
            segments = sphinx.decode(
                audio, _chain([keys[i] for i in sayable], skips=True), len(sayable), relaxed=True
            )
            matched = _match(segments, [keys[i] for i in sayable]) if segments else None
            if matched:
                method = "relaxed"
        if method != "spread" and matched is not None and segments is not None:
            spoken = [seg for seg in segments if not seg.filler]
            order = {id(seg): j for j, seg in enumerate(spoken)}
            for k, seg in matched.items():
                placed[sayable[k]] = (seg.start, seg.end)
                positions[order[id(seg)]] = sayable[k]
            for k in range(len(sayable)):
                if k not in matched:
                    notes.append(
                        f"word {sayable[k] + 1} '{words[sayable[k]]}': skipped by the "
                        "relaxed aligner"
                    )
    phone_map: dict[int, list[TrackPhone]] = {}
    if method != "spread" and segments is not None:
        for index, (word, phones) in _phones_of_pass(sphinx, segments, positions).items():
            phone_map[index] = phones
            if phones:
                placed[index] = (word.start, word.end)
        _snap_to_sound(audio, placed, phone_map)
        _drop_silent(audio, words, placed, notes)
    else:
        notes.extend(
            f"word {i + 1} '{words[i]}': no alignment path; spread over the voiced regions"
            for i in sayable
        )
    times = _estimate(audio, words, prons, placed) if len(placed) < len(words) else placed
    out_words = tuple(
        TrackWord(w, times[i][0], times[i][1], aligned=i in placed) for i, w in enumerate(words)
    )
    out_phones: list[TrackPhone] = []
    for i, word in enumerate(out_words):
        if i in placed and phone_map.get(i):
            out_phones.extend(phone_map[i])
        elif prons[i]:
            out_phones.extend(_even_phones(prons[i] or [], word.start, word.end))
    out_phones.sort(key=lambda p: p.start)
    return Alignment(out_words, tuple(out_phones), method, tuple(notes))


def _chain(keys: Sequence[str], *, skips: bool) -> list[Transition]:
    rows: list[Transition] = [(i, i + 1, key) for i, key in enumerate(keys)]
    if skips:
        rows.extend((i, i + 1, None) for i in range(len(keys)))
    return rows


def _match(segments: Sequence[Segment] | None, keys: Sequence[str]) -> dict[int, Segment] | None:
    """Map the decoded words onto transcript positions (longest common subsequence)."""
    if not segments:
        return None
    found = [s for s in segments if not s.filler]
    if not found:
        return None
    n, m = len(keys), len(found)
    table = np.zeros((n + 1, m + 1), dtype=np.int32)
    for i in range(n - 1, -1, -1):
        for j in range(m - 1, -1, -1):
            if keys[i] == found[j].name:
                table[i, j] = table[i + 1, j + 1] + 1
            else:
                table[i, j] = max(table[i + 1, j], table[i, j + 1])
    out: dict[int, Segment] = {}
    i = j = 0
    while i < n and j < m:
        if keys[i] == found[j].name:
            out[i] = found[j]
            i += 1
            j += 1
        elif table[i + 1, j] >= table[i, j + 1]:
            i += 1
        else:
            j += 1
    return out


def _phones_of_pass(
    sphinx: Sphinx, segments: Sequence[Segment], positions: dict[int, int]
) -> dict[int, tuple[TrackWord, list[TrackPhone]]]:
    """Return the second pass's words and phones, keyed by transcript position.

    ``positions`` maps the index of a decoded (non-filler) segment to its transcript position;
    the second pass returns the same words in the same order.
    """
    result = sphinx.phone_alignment()
    if not result:
        return {}
    spoken = [(w, p) for w, p in result if not w.filler]
    if len(spoken) != len([s for s in segments if not s.filler]):
        return {}
    out: dict[int, tuple[TrackWord, list[TrackPhone]]] = {}
    for j, (word, phones) in enumerate(spoken):
        index = positions.get(j)
        if index is None:
            continue
        out[index] = (
            TrackWord(word.name, word.start, word.end),
            [TrackPhone(p.name, p.start, p.end) for p in phones if not p.filler],
        )
    return out


def _snap_to_sound(
    audio: SpeechAudio,
    placed: dict[int, tuple[float, float]],
    phone_map: dict[int, list[TrackPhone]],
) -> None:
    """Move word edges that border a pause out of the silence, onto the sound.

    The aligner's silence/speech boundaries are blurred by its delta features (one or two
    frames), and a weak first consonant (DH, F, HH) can swallow a short pause.  An edge moves
    when the stretch of silence inside the word there is long (≥ 100 ms), or when the word
    borders a decoded pause (≥ 30 ms to the neighbour) and the stretch is ≥ 20 ms.  A silent
    stretch inside a word next to another word (a stop's closure) stays: it is part of the word.
    """
    levels = frame_levels_db(audio, window_s=FRAME_S)
    if len(levels) == 0:
        return
    quiet = float(np.percentile(levels, 5))
    top = float(np.percentile(levels, 99))
    # "sound" for a word next to a decoded pause; "not silent" for the long-stretch rule, which
    # must not fire on weak consonants of continuous speech (only on near-floor silence).
    sound = levels > min(quiet + _EDGE_MARGIN_DB, top - 30.0)
    not_silent = levels > min(quiet + 6.0, top - 35.0)
    order = sorted(placed)
    for n, i in enumerate(order):
        start, end = placed[i]
        prev_end = placed[order[n - 1]][1] if n > 0 else 0.0
        next_start = placed[order[n + 1]][0] if n + 1 < len(order) else audio.duration_s
        a = round(start / FRAME_S)
        b = min(round(end / FRAME_S), len(levels))
        if b - a < 3 or not sound[a:b].any():
            continue
        head = _run(sound[a:b])
        head_silent = _run(not_silent[a:b])
        tail = _run(sound[a:b][::-1])
        tail_silent = _run(not_silent[a:b][::-1])
        new_start, new_end = start, end
        if head_silent >= 10:
            new_start = (a + head_silent) * FRAME_S
        elif start - prev_end >= 0.03 and head >= 2:
            new_start = (a + head) * FRAME_S
        if tail_silent >= 10:
            new_end = (b - tail_silent) * FRAME_S
        elif next_start - end >= 0.03 and tail >= 2:
            new_end = (b - tail) * FRAME_S
        if (new_start, new_end) == (start, end) or new_end - new_start < 0.03:
            continue
        placed[i] = (new_start, new_end)
        phones = phone_map.get(i)
        if phones:
            clamped = [
                TrackPhone(
                    p.phone,
                    min(max(p.start, new_start), new_end),
                    max(min(p.end, new_end), new_start),
                )
                for p in phones
            ]
            kept = [p for p in clamped if p.end > p.start]
            phone_map[i] = kept or [TrackPhone(phones[0].phone, new_start, new_end)]


def _run(flags: np.ndarray) -> int:
    """Return the number of leading frames that are not set (the length of the quiet head)."""
    hits = np.flatnonzero(flags)
    return int(hits[0]) if len(hits) else len(flags)


def _drop_silent(
    audio: SpeechAudio,
    words: Sequence[str],
    placed: dict[int, tuple[float, float]],
    notes: list[str],
) -> None:
    """Un-align words whose interval holds less than 20 ms of sound."""
    levels = frame_levels_db(audio)
    if len(levels) == 0:
        for i in list(placed):
            del placed[i]
            notes.append(f"word {i + 1} '{words[i]}': the audio is empty")
        return
    quiet = float(np.percentile(levels, 5))
    threshold = quiet + _SOUND_MARGIN_DB
    for i, (start, end) in sorted(placed.items()):
        a = int(start / FRAME_S)
        b = max(int(np.ceil(end / FRAME_S)), a + 1)
        loud = int(np.count_nonzero(levels[a:b] > threshold))
        if loud * FRAME_S < _MIN_SOUND_S:
            del placed[i]
            notes.append(f"word {i + 1} '{words[i]}': aligned to silence")


def _weight(pron: list[str] | None, word: str) -> float:
    return float(len(pron)) if pron else max(1.0, len(word) / 2.0)


def _estimate(
    audio: SpeechAudio,
    words: Sequence[str],
    prons: Sequence[list[str] | None],
    placed: dict[int, tuple[float, float]],
) -> dict[int, tuple[float, float]]:
    """Return times for every word: the placed ones as they are, the others estimated."""
    times = dict(placed)
    if not placed:
        return _spread(audio, words, prons)
    i = 0
    n = len(words)
    while i < n:
        if i in placed:
            i += 1
            continue
        j = i
        while j < n and j not in placed:
            j += 1
        lo = placed[i - 1][1] if i > 0 else _first_sound(audio, placed[j][0] if j < n else None)
        hi = placed[j][0] if j < n else _last_sound(audio, lo)
        hi = max(hi, lo)
        need = _MIN_ESTIMATE_S * (j - i)
        if hi - lo < need:
            # No room between the neighbours (they took the word's sound): borrow up to a third
            # of each neighbour, so the estimated words get time of their own.
            lack = need - (hi - lo)
            if i > 0:
                a, b = times[i - 1]
                take = min(lack / 2 if j < n else lack, (b - a) / 3)
                times[i - 1] = (a, b - take)
                lo -= take
            if j < n:
                a, b = times[j]
                take = min(lack / 2 if i > 0 else lack, (b - a) / 3)
                times[j] = (a + take, b)
                hi += take
        weights = [_weight(prons[k], words[k]) for k in range(i, j)]
        total = sum(weights)
        t = lo
        for k, w in zip(range(i, j), weights, strict=True):
            step = (hi - lo) * w / total
            times[k] = (t, t + step)
            t += step
        i = j
    return times


def _first_sound(audio: SpeechAudio, before: float | None) -> float:
    regions = voiced_regions(audio)
    start = regions[0][0] if regions else 0.0
    return min(start, before) if before is not None else start


def _last_sound(audio: SpeechAudio, after: float) -> float:
    regions = voiced_regions(audio)
    end = regions[-1][1] if regions else audio.duration_s
    return max(end, min(after + 0.3, audio.duration_s))


def _spread(
    audio: SpeechAudio, words: Sequence[str], prons: Sequence[list[str] | None]
) -> dict[int, tuple[float, float]]:
    """Spread the words over the voiced regions (or the whole audio) by phone count."""
    regions = voiced_regions(audio) or [(0.0, audio.duration_s)]
    weights = [_weight(p, w) for p, w in zip(prons, words, strict=True)]
    total_w = sum(weights)
    total_t = sum(b - a for a, b in regions)
    # Give each region the words whose weight midpoints fall in its share of the time.
    bounds = np.cumsum([b - a for a, b in regions]) / total_t if total_t > 0 else [1.0]
    groups: list[list[int]] = [[] for _ in regions]
    acc = 0.0
    for k, w in enumerate(weights):
        mid = (acc + w / 2) / total_w
        acc += w
        r = int(np.searchsorted(bounds, mid, side="left"))
        groups[min(r, len(regions) - 1)].append(k)
    times: dict[int, tuple[float, float]] = {}
    for (a, b), group in zip(regions, groups, strict=True):
        if not group:
            continue
        total = sum(weights[k] for k in group)
        t = a
        for k in group:
            step = (b - a) * weights[k] / total
            times[k] = (t, t + step)
            t += step
    return times


def _even_phones(phones: Sequence[str], start: float, end: float) -> list[TrackPhone]:
    if not phones:
        return []
    step = (end - start) / len(phones)
    return [TrackPhone(p, start + k * step, start + (k + 1) * step) for k, p in enumerate(phones)]


def default_pronouncer(sphinx: Sphinx) -> Pronouncer:
    """Return a :class:`Pronouncer` with espeak-ng when its library loads, without otherwise."""
    from woz_app.lipsync.espeak import Espeak

    try:
        espeak: object | None = Espeak()
    except EspeakUnavailableError:
        espeak = None
    return Pronouncer(sphinx, espeak)
