"""Viseme tracks (DESIGN §5, Contract): words, phones and viseme cues of one audio file.

The file is one JSON object::

    {"version": 1, "audio": "hello.wav", "duration": 1.66,
     "words":   [{"word": "Hello", "start": 0.0, "end": 0.29, "aligned": true}, ...],
     "phones":  [{"phone": "HH", "start": 0.0, "end": 0.06}, ...],
     "visemes": [{"viseme": "sil", "start": 0.0, "end": 0.01}, ...]}

Times are seconds from the start of the audio.  Viseme cues use the Oculus names
(:mod:`woz_app.lipsync.visemes`), cover ``[0, duration]`` without gaps (each cue ends where the
next starts) and show ``sil`` in pauses.  ``aligned`` (an extension) is false for a word whose
times were estimated rather than found in the audio; a track without it reads as aligned.
``source`` (an extension) says how the track was made.

Reading validates everything (:func:`track_from_json`): finite times inside the limits,
ordered, bounded counts, known visemes; errors name the file and the entry.

>>> track = LipsyncTrack("a.wav", 1.0, (), (), (VisemeCue(Viseme.SIL, 0.0, 1.0),))
>>> track_from_json(track_to_json(track), "a.json") == track
True
"""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from woz_app.errors import InputLimitError
from woz_app.limits import Limits, current_limits
from woz_app.lipsync.errors import LipsyncError, TrackFileError
from woz_app.lipsync.visemes import Viseme, parse_viseme
from woz_app.safe_files import parse_json, read_bytes

__all__ = [
    "TRACK_VERSION",
    "LipsyncTrack",
    "TrackPhone",
    "TrackWord",
    "VisemeCue",
    "check_cues",
    "load_track",
    "track_from_json",
    "track_to_json",
    "write_track_text",
]

TRACK_VERSION = 1
"""The ``version`` this module writes and reads."""

_DECIMALS = 4


@dataclass(frozen=True, slots=True)
class TrackWord:
    """A word: its text as written and its interval in seconds.

    ``aligned`` is false when the interval was estimated (the aligner could not place the word
    in the audio; see :mod:`woz_app.lipsync.align`).
    """

    word: str
    start: float
    end: float
    aligned: bool = True


@dataclass(frozen=True, slots=True)
class TrackPhone:
    """A phone (ARPAbet, ``SIL`` for silence) and its interval in seconds."""

    phone: str
    start: float
    end: float


@dataclass(frozen=True, slots=True)
class VisemeCue:
    """A viseme held from ``start`` to ``end`` seconds."""

    viseme: Viseme
    start: float
    end: float

    @property
    def duration(self) -> float:
        """``end - start`` in seconds."""
        return self.end - self.start


@dataclass(frozen=True, slots=True)
class LipsyncTrack:
    """Everything a viseme track file holds (see the module docstring).

    Attributes
    ----------
    audio
        The audio file the track belongs to, as given (usually relative to the track).
    duration
        Length of the audio in seconds.
    words, phones
        In time order; may be empty (a track imported from Rhubarb has neither).
    visemes
        Contiguous cues from 0 to ``duration``.
    source
        How the track was made: ``"alignment"``, ``"phone-recognition"``, ``"rhubarb"`` or
        ``""`` (unknown).
    """

    audio: str
    duration: float
    words: tuple[TrackWord, ...]
    phones: tuple[TrackPhone, ...]
    visemes: tuple[VisemeCue, ...]
    source: str = field(default="")

    def viseme_at(self, t: float) -> Viseme:
        """Return the viseme shown at ``t`` seconds (``sil`` outside ``[0, duration]``)."""
        lo, hi = 0, len(self.visemes)
        while lo < hi:
            mid = (lo + hi) // 2
            if self.visemes[mid].end <= t:
                lo = mid + 1
            else:
                hi = mid
        if lo < len(self.visemes) and self.visemes[lo].start <= t < self.visemes[lo].end:
            return self.visemes[lo].viseme
        return Viseme.SIL

    @property
    def estimated_words(self) -> tuple[TrackWord, ...]:
        """The words whose times were estimated, not aligned."""
        return tuple(w for w in self.words if not w.aligned)


def _r(value: float) -> float:
    return round(float(value), _DECIMALS)


def track_to_json(track: LipsyncTrack) -> dict[str, Any]:
    """Return the JSON object of ``track`` (times rounded to 0.1 ms; cues stay contiguous)."""
    data: dict[str, Any] = {
        "version": TRACK_VERSION,
        "audio": track.audio,
        "duration": _r(track.duration),
        "words": [
            {"word": w.word, "start": _r(w.start), "end": _r(w.end), "aligned": w.aligned}
            for w in track.words
        ],
        "phones": [
            {"phone": p.phone, "start": _r(p.start), "end": _r(p.end)} for p in track.phones
        ],
        "visemes": [
            {"viseme": c.viseme.value, "start": _r(c.start), "end": _r(c.end)}
            for c in track.visemes
        ],
    }
    if track.source:
        data["source"] = track.source
    return data


def write_track_text(track: LipsyncTrack) -> str:
    """Return the track as JSON text (one entry per line in the lists, for readable diffs)."""
    data = track_to_json(track)
    head = {k: v for k, v in data.items() if not isinstance(v, list)}
    lines = ["{"]
    items = list(head.items()) + [(k, v) for k, v in data.items() if isinstance(v, list)]
    for i, (key, value) in enumerate(items):
        comma = "," if i + 1 < len(items) else ""
        if isinstance(value, list):
            if not value:
                lines.append(f"  {json.dumps(key)}: []{comma}")
                continue
            lines.append(f"  {json.dumps(key)}: [")
            for j, entry in enumerate(value):
                sep = "," if j + 1 < len(value) else ""
                lines.append(f"    {json.dumps(entry, ensure_ascii=False)}{sep}")
            lines.append(f"  ]{comma}")
        else:
            lines.append(f"  {json.dumps(key)}: {json.dumps(value, ensure_ascii=False)}{comma}")
    lines.append("}")
    return "\n".join(lines) + "\n"


def load_track(path: Path | str, *, limits: Limits | None = None) -> LipsyncTrack:
    """Read and validate a viseme track file.

    Raises
    ------
    InputFileError
        Missing or unreadable, not a regular file, not UTF-8.
    InputLimitError
        Larger than ``max_text_mb``, nested too deep, or more entries than
        ``max_track_cues``.
    TrackFileError
        Not valid JSON or not a valid track (the message names the entry).
    """
    data = read_bytes(path, "max_text_mb", what="viseme track", limits=limits)
    try:
        value = parse_json(data, path, what="viseme track", limits=limits)
    except InputLimitError:
        raise
    except ValueError as exc:
        raise TrackFileError(f"{path}: not valid JSON ({exc})") from None
    return track_from_json(value, path, limits=limits)


def track_from_json(value: Any, path: Path | str, *, limits: Limits | None = None) -> LipsyncTrack:
    """Validate a parsed track object (see :func:`load_track`) and return it."""
    lim = limits if limits is not None else current_limits()
    if not isinstance(value, Mapping):
        raise TrackFileError(f"{path}: a viseme track is a JSON object, not {_kind(value)}")
    version = value.get("version")
    if version != TRACK_VERSION or isinstance(version, bool):
        raise TrackFileError(f"{path}: 'version' must be {TRACK_VERSION}")
    audio = value.get("audio")
    if not isinstance(audio, str):
        raise TrackFileError(f"{path}: 'audio' must be a string")
    duration = _time(value.get("duration"), path, "duration", lim)
    for key in ("words", "phones", "visemes"):
        entries = value.get(key)
        if not isinstance(entries, list):
            raise TrackFileError(f"{path}: '{key}' must be a list")
        if len(entries) > lim.max_track_cues:
            raise InputLimitError(
                f"{path}: '{key}' has {len(entries)} entries, more than the limit "
                f"max_track_cues={lim.max_track_cues}; {Limits.how_to_raise('max_track_cues')}"
            )
    words = tuple(
        TrackWord(
            _text(e, "word", path, f"words[{i}]"),
            *_interval(e, path, f"words[{i}]", duration, lim),
            aligned=_flag(e, path, f"words[{i}]"),
        )
        for i, e in enumerate(value["words"])
    )
    phones = tuple(
        TrackPhone(
            _text(e, "phone", path, f"phones[{i}]"),
            *_interval(e, path, f"phones[{i}]", duration, lim),
        )
        for i, e in enumerate(value["phones"])
    )
    cues: list[VisemeCue] = []
    for i, entry in enumerate(value["visemes"]):
        where = f"visemes[{i}]"
        name = _text(entry, "viseme", path, where)
        try:
            viseme = parse_viseme(name)
        except LipsyncError as exc:
            raise TrackFileError(f"{path}: {where}: {exc}") from None
        start, end = _interval(entry, path, where, duration, lim)
        if cues and abs(start - cues[-1].end) > 1e-3:
            raise TrackFileError(
                f"{path}: {where} starts at {start} but the cue before ends at {cues[-1].end}; "
                "viseme cues must be contiguous"
            )
        cues.append(VisemeCue(viseme, start, end))
    for key, items in (("words", words), ("phones", phones)):
        for i in range(1, len(items)):
            if items[i].start < items[i - 1].start:
                raise TrackFileError(f"{path}: {key}[{i}] starts before {key}[{i - 1}]")
    source = value.get("source", "")
    if not isinstance(source, str):
        raise TrackFileError(f"{path}: 'source' must be a string")
    return LipsyncTrack(audio, duration, words, phones, tuple(cues), source[:64])


def _kind(value: Any) -> str:
    return {dict: "an object", list: "a list", str: "a string", bool: "a boolean"}.get(
        type(value), "a number" if isinstance(value, int | float) else "null"
    )


def _entry(entry: Any, path: Path | str, where: str) -> Mapping[str, Any]:
    if not isinstance(entry, Mapping):
        raise TrackFileError(f"{path}: {where} must be an object, not {_kind(entry)}")
    return entry


def _text(entry: Any, key: str, path: Path | str, where: str) -> str:
    value = _entry(entry, path, where).get(key)
    if not isinstance(value, str) or not value or len(value) > 200:
        raise TrackFileError(f"{path}: {where}: '{key}' must be a string of 1–200 characters")
    return value


def _flag(entry: Any, path: Path | str, where: str) -> bool:
    value = _entry(entry, path, where).get("aligned", True)
    if not isinstance(value, bool):
        raise TrackFileError(f"{path}: {where}: 'aligned' must be true or false")
    return value


def _time(value: Any, path: Path | str, where: str, lim: Limits) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise TrackFileError(f"{path}: {where} must be a number of seconds")
    number = float(value)
    if not math.isfinite(number) or number < 0:
        raise TrackFileError(f"{path}: {where} must be a finite time ≥ 0, not {number}")
    if number > lim.max_duration_s:
        raise InputLimitError(
            f"{path}: {where} is {number} s, more than the limit "
            f"max_duration_s={lim.max_duration_s}; {Limits.how_to_raise('max_duration_s')}"
        )
    return number


def _interval(
    entry: Any, path: Path | str, where: str, duration: float, lim: Limits
) -> tuple[float, float]:
    data = _entry(entry, path, where)
    start = _time(data.get("start"), path, f"{where}.start", lim)
    end = _time(data.get("end"), path, f"{where}.end", lim)
    if end < start:
        raise TrackFileError(f"{path}: {where} ends ({end}) before it starts ({start})")
    if end > duration + 1e-3:
        raise TrackFileError(f"{path}: {where} ends at {end}, after the audio ({duration} s)")
    return start, end


def check_cues(cues: Sequence[VisemeCue], duration: float) -> None:
    """Raise :class:`LipsyncError` unless ``cues`` cover ``[0, duration]`` contiguously."""
    if not cues:
        raise LipsyncError("a viseme track needs at least one cue")
    if cues[0].start != 0.0 or abs(cues[-1].end - duration) > 1e-9:
        raise LipsyncError("viseme cues must run from 0 to the duration")
    for a, b in itertools.pairwise(cues):
        if a.end != b.start or b.end < b.start:
            raise LipsyncError("viseme cues must be contiguous and ordered")
