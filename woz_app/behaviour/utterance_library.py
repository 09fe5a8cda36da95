"""Utterance libraries (DESIGN §5, Contract): ``utterances/<library>/utterances.toml``.

The file is an array of tables, one per utterance; paths are relative to the library folder::

    name = "Demo"                      # optional: the library's name (default: the folder's)

    [[utterance]]
    id = "greet_hello"                 # required, unique: letters, digits, _ . - (≤ 64)
    text = "Hello, nice to meet you."  # required: what is said (lip sync, word marks, TTS)
    audio = "audio/greet_hello.wav"    # default audio/<id>.wav; WAV, FLAC or Ogg, any rate
    visemes = "visemes/greet_hello.json"  # default visemes/<id>.json: a lip-sync track
    category = "Greeting"              # default "General": the desk groups buttons by it
    hotkey = "F1"                      # optional: F1–F24, a letter or digit, with Ctrl+/Alt+/Shift+
    gestures = [{ clip = "wave", at = "word:1" }, { clip = "nod_small", at = 1.2 }]
    expression = { name = "happy", weight = 0.6, attack = 0.3, release = 0.5 }

A gesture's ``at`` is seconds from the audio onset, ``"word:N"`` (the N-th word of ``text``,
from 1) or ``"word:text"`` (the first word of ``text`` that reads so, ignoring case and
punctuation); :func:`gesture_time` turns a word mark into seconds with the track's word
times.  An expression rises over ``attack`` seconds from the audio onset to ``weight`` (0–1),
holds, and falls over ``release`` seconds after the audio ends.

Loading (:func:`load_library`) never lets one bad utterance block the others: each
:class:`Utterance` carries the :class:`Problem` list that says why its button is disabled
(a missing or unreadable audio file, an unknown key, a hotkey already taken, an unknown clip
…).  Only a file-level failure raises: the TOML cannot be read, is not valid TOML, or exceeds
a limit of :mod:`woz_app.limits` (size, ``max_toml_depth``, ``max_utterances``).

The checks that need to decode audio or read a track are given by the caller
(``check_audio``, ``check_visemes``), so this module stays pure: by itself it checks that
each file exists inside the folder, is a regular file within ``max_audio_mb`` and starts like a
WAV, FLAC or Ogg file.  Nothing here reads a clock.

>>> parse_hotkey("ctrl+f1")
Hotkey(key='F1', modifiers=('Ctrl',))
>>> parse_gesture_time("word:2"), parse_gesture_time(1.5)
(WordMark(index=2, word=None), 1.5)
"""

from __future__ import annotations

import difflib
import math
import os
import re
import stat
import tomllib
from collections.abc import Callable, Collection, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

from woz_app.errors import InputLimitError, OutsideFolderError, WozError
from woz_app.limits import Limits, current_limits
from woz_app.safe_files import confine, parse_toml, read_text

__all__ = [
    "AUDIO_SUFFIXES",
    "LIBRARY_FILE",
    "MAX_GESTURES",
    "AudioCheck",
    "Expression",
    "Gesture",
    "Hotkey",
    "Library",
    "LibraryError",
    "Problem",
    "TimedWordLike",
    "Utterance",
    "VisemeCheck",
    "WordMark",
    "gesture_time",
    "load_library",
    "parse_gesture_time",
    "parse_hotkey",
    "text_words",
]

LIBRARY_FILE = "utterances.toml"
"""The file that makes a folder an utterance library."""

AUDIO_SUFFIXES: tuple[str, ...] = (".wav", ".flac", ".ogg", ".oga")
"""Audio file suffixes an utterance may name (WAV, FLAC, Ogg Vorbis/Opus)."""

MAX_GESTURES = 256
"""Gestures of one utterance."""

MAX_TEXT_CHARS = 10_000
"""Characters of one utterance's text."""

_MAX_ID = 64
_MAX_CATEGORY = 100
_MAX_CLIP_NAME = 200
_ID_RE = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.\-]*")
_WORD_RE = re.compile(r"[\w'’]+(?:-[\w'’]+)*")
_HEADER_RE = re.compile(r"^[ \t]*\[\[[ \t]*utterance[ \t]*\]\]", re.MULTILINE)

_TOP_KEYS = ("name", "description", "utterance")
_UTTERANCE_KEYS = (
    "id",
    "text",
    "audio",
    "visemes",
    "category",
    "hotkey",
    "gestures",
    "expression",
)
_GESTURE_KEYS = ("clip", "at")
_EXPRESSION_KEYS = ("name", "weight", "attack", "release")

_MODIFIERS = ("Ctrl", "Alt", "Shift", "Meta")
_MODIFIER_ALIASES = {
    "ctrl": "Ctrl",
    "control": "Ctrl",
    "alt": "Alt",
    "option": "Alt",
    "shift": "Shift",
    "meta": "Meta",
    "cmd": "Meta",
    "super": "Meta",
    "win": "Meta",
}
_NAMED_KEYS = {
    name.lower(): name
    for name in (
        "Space",
        "Tab",
        "Return",
        "Enter",
        "Backspace",
        "Insert",
        "Delete",
        "Home",
        "End",
        "PageUp",
        "PageDown",
        "Left",
        "Right",
        "Up",
        "Down",
    )
}
_RESERVED_KEYS = frozenset({"Escape", "Esc"})
"""Keys the desk keeps for itself (stop): never an utterance's hotkey."""

_MAGIC: tuple[tuple[bytes, int, str], ...] = (
    (b"RIFF", 0, "WAV"),
    (b"RF64", 0, "WAV"),
    (b"fLaC", 0, "FLAC"),
    (b"OggS", 0, "Ogg"),
)


class LibraryError(WozError, ValueError):
    """The library file itself is not valid TOML (the message names the file and line)."""


@dataclass(frozen=True, slots=True)
class Problem:
    """Why an utterance (or the library) cannot be used as written.

    Attributes
    ----------
    key
        The key the problem concerns (``"audio"``, ``"gestures[2].clip"``, ``"id"`` …).
    message
        One line, never quoting more than a short excerpt of the file.
    missing
        True when the problem is only that a file the utterance names does not exist yet
        (its ``audio`` or ``visemes``): ``woz-app utterances build`` can make it.
    """

    key: str
    message: str
    missing: bool = False

    def __str__(self) -> str:
        return f"{self.key}: {self.message}" if self.key else self.message


@dataclass(frozen=True, slots=True)
class WordMark:
    """A time given by a word of the utterance's text: ``word:N`` (from 1) or ``word:text``."""

    index: int | None = None
    word: str | None = None

    def __str__(self) -> str:
        return f"word:{self.index if self.index is not None else self.word}"


@dataclass(frozen=True, slots=True)
class Gesture:
    """A gesture clip started at ``at``: seconds from the audio onset, or a word mark."""

    clip: str
    at: float | WordMark


@dataclass(frozen=True, slots=True)
class Expression:
    """A facial expression held while the utterance plays.

    Attributes
    ----------
    name
        The expression (a morph or VRM expression of the character, e.g. ``"happy"``).
    weight
        Peak weight, 0–1.
    attack, release
        Rise time from the audio onset and fall time after the audio ends, seconds (≥ 0).
    """

    name: str
    weight: float = 1.0
    attack: float = 0.3
    release: float = 0.5


@dataclass(frozen=True, slots=True, order=True)
class Hotkey:
    """A key with modifiers in canonical order (``Ctrl``, ``Alt``, ``Shift``, ``Meta``)."""

    key: str
    modifiers: tuple[str, ...] = ()

    def __str__(self) -> str:
        return "+".join((*self.modifiers, self.key))


@dataclass(frozen=True, slots=True)
class Utterance:
    """One utterance of a library: what the desk's button plays.

    Attributes
    ----------
    id, text, category
        As written (``id`` is ``"#N"`` for the N-th table when it has no usable id).
    audio, visemes
        Absolute paths of the audio file and of the lip-sync track (they may not exist: see
        ``problems``).
    audio_name, visemes_name
        The same, as written (relative to the library folder).
    hotkey, gestures, expression
        Parsed; an invalid entry is left out and named in ``problems``.
    problems
        Why the button is disabled; empty when the utterance can play.
    line
        Line of its ``[[utterance]]`` header in the file, when known.
    index
        Position in the file, from 0.
    """

    id: str
    text: str
    audio: Path
    visemes: Path
    audio_name: str
    visemes_name: str
    category: str = "General"
    hotkey: Hotkey | None = None
    gestures: tuple[Gesture, ...] = ()
    expression: Expression | None = None
    problems: tuple[Problem, ...] = ()
    line: int | None = None
    index: int = 0

    @property
    def enabled(self) -> bool:
        """Whether the utterance can play (it has no problems)."""
        return not self.problems

    @property
    def words(self) -> tuple[str, ...]:
        """The words of ``text`` (see :func:`text_words`)."""
        return text_words(self.text)


@dataclass(frozen=True, slots=True)
class Library:
    """An utterance library as loaded.

    Attributes
    ----------
    folder
        The library folder (absolute).
    path
        Its ``utterances.toml``.
    name
        The ``name`` key, else the folder's name.
    utterances
        In file order, enabled or not.
    problems
        Problems of the file as a whole that did not stop it loading (an unknown top-level
        key, an ``utterance`` entry that is not a table).
    """

    folder: Path
    path: Path
    name: str
    utterances: tuple[Utterance, ...]
    problems: tuple[Problem, ...] = field(default=())

    def __len__(self) -> int:
        return len(self.utterances)

    def get(self, utterance_id: str) -> Utterance | None:
        """Return the first utterance with ``utterance_id``, or ``None``."""
        for utterance in self.utterances:
            if utterance.id == utterance_id:
                return utterance
        return None

    @property
    def enabled(self) -> tuple[Utterance, ...]:
        """The utterances that can play."""
        return tuple(u for u in self.utterances if u.enabled)

    @property
    def categories(self) -> tuple[str, ...]:
        """Categories in order of first appearance."""
        return tuple(dict.fromkeys(u.category for u in self.utterances))

    def by_hotkey(self) -> dict[Hotkey, Utterance]:
        """Map each hotkey to its (enabled) utterance."""
        return {u.hotkey: u for u in self.utterances if u.hotkey is not None and u.enabled}

    def problem_lines(self) -> list[str]:
        """Every problem, one line each: ``file[:line]: utterance 'id': key: message``."""
        lines = [f"{self.path}: {p}" for p in self.problems]
        for u in self.utterances:
            where = f"{self.path}:{u.line}" if u.line is not None else str(self.path)
            lines.extend(f"{where}: utterance '{u.id}': {p}" for p in u.problems)
        return lines


class TimedWordLike(Protocol):
    """A word with its start time in seconds (a lip-sync track's word)."""

    @property
    def word(self) -> str:
        """The word as the track spells it."""
        ...

    @property
    def start(self) -> float:
        """Its start in seconds from the audio onset."""
        ...


AudioCheck = Callable[[Path], float | None]
"""Decode-level check of an audio file: return its duration in seconds (or ``None`` when it
is not known); raise :class:`~woz_app.errors.WozError`, ``OSError`` or ``ValueError`` with a
one-line reason when the file cannot be played."""

VisemeCheck = Callable[[Path, float | None], None]
"""Check of a lip-sync track, given the audio's duration when known; raise as
:data:`AudioCheck` does when the track is unusable or does not fit the audio."""


# ------------------------------------------------------------------------------------- parsing


def text_words(text: str) -> tuple[str, ...]:
    """Return the words of ``text``: runs of letters, digits and apostrophes, hyphens inside.

    >>> text_words("Mm-hm. I see, really?")
    ('Mm-hm', 'I', 'see', 'really')
    """
    return tuple(_WORD_RE.findall(text))


def _normal(word: str) -> str:
    return "".join(ch for ch in word.casefold() if ch.isalnum())


def _suggest(name: str, known: Iterable[str]) -> str:
    close = difflib.get_close_matches(name, list(known), n=1)
    return f" (did you mean '{close[0]}'?)" if close else ""


def _short(value: str, limit: int = 40) -> str:
    return repr(value if len(value) <= limit else value[:limit] + "…")


def _kind(value: Any) -> str:
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, int | float):
        return "a number"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, list):
        return "an array"
    if isinstance(value, dict):
        return "a table"
    return f"a {type(value).__name__}"


def parse_hotkey(text: str) -> Hotkey:
    """Parse ``"F1"``, ``"ctrl+shift+a"``, ``"Alt+3"`` … into a canonical :class:`Hotkey`.

    Keys: ``F1``–``F24``, one letter (upper-cased) or digit, or a named key (``Space``,
    ``PageUp``, ``Left`` …).  Modifiers (any order, any case): ``Ctrl``/``Control``, ``Alt``,
    ``Shift``, ``Meta``/``Cmd``.  A letter, digit or named key without ``Ctrl``, ``Alt`` or
    ``Meta`` is allowed (the desk gives utterance hotkeys to its buttons, not to text fields).

    Raises
    ------
    ValueError
        Empty, an unknown key or modifier, a repeated modifier, or ``Escape`` (the desk's stop).
    """
    parts = [p.strip() for p in text.split("+")]
    if len(text) > 60 or not parts or any(not p for p in parts):
        raise ValueError(f"{_short(text)} is not a key such as F1, Ctrl+2 or Shift+A")
    *mods, key = parts
    modifiers: set[str] = set()
    for mod in mods:
        canonical = _MODIFIER_ALIASES.get(mod.lower())
        if canonical is None:
            raise ValueError(f"unknown modifier {_short(mod)} (use Ctrl, Alt, Shift or Meta)")
        if canonical in modifiers:
            raise ValueError(f"modifier {canonical} given twice")
        modifiers.add(canonical)
    name = _key_name(key)
    if name in _RESERVED_KEYS:
        raise ValueError("Escape is the desk's stop key; choose another")
    return Hotkey(name, tuple(m for m in _MODIFIERS if m in modifiers))


def _key_name(key: str) -> str:
    if len(key) == 1 and key.isascii() and key.isalnum():
        return key.upper()
    lowered = key.lower()
    if re.fullmatch(r"f([1-9]|1[0-9]|2[0-4])", lowered):
        return "F" + lowered[1:]
    if lowered in ("esc", "escape"):
        return "Escape"
    if lowered in _NAMED_KEYS:
        return _NAMED_KEYS[lowered]
    raise ValueError(
        f"unknown key {_short(key)} (F1–F24, a letter, a digit or one of "
        f"{', '.join(sorted(_NAMED_KEYS.values()))})"
        + _suggest(key, [*(f"F{i}" for i in range(1, 25)), *_NAMED_KEYS.values()])
    )


def parse_gesture_time(value: Any, *, max_s: float | None = None) -> float | WordMark:
    """Parse a gesture's ``at``: seconds (a finite number ≥ 0) or ``"word:N"``/``"word:text"``.

    Raises
    ------
    ValueError
        Another type, a negative, non-finite or too large number (``max_s``, default the
        ``max_duration_s`` limit), ``word:0``, or a string not of the form ``word:…``.
    """
    limit = max_s if max_s is not None else current_limits().max_duration_s
    if isinstance(value, bool) or not isinstance(value, int | float | str):
        raise ValueError(f"must be seconds or 'word:N' / 'word:text', not {_kind(value)}")
    if isinstance(value, str):
        head, sep, rest = value.partition(":")
        rest = rest.strip()
        if head.strip().lower() != "word" or not sep or not rest:
            raise ValueError(f"{_short(value)} is not seconds, 'word:N' or 'word:text'")
        if rest.isdigit():
            index = int(rest[:9])
            if index < 1:
                raise ValueError("word marks count from 1 (word:1 is the first word)")
            return WordMark(index=index)
        if not _normal(rest):
            raise ValueError(f"{_short(value)} names no word")
        return WordMark(word=rest)
    seconds = float(value)
    if not math.isfinite(seconds) or seconds < 0 or seconds > limit:
        raise ValueError(f"{seconds:g} s is not a time from 0 to {limit:g} s")
    return seconds


def _word_index(mark: WordMark, words: Sequence[str]) -> int | None:
    """Return the 0-based index in ``words`` that ``mark`` names, or ``None``."""
    if mark.index is not None:
        return mark.index - 1 if mark.index <= len(words) else None
    wanted = _normal(mark.word or "")
    for i, word in enumerate(words):
        if _normal(word) == wanted:
            return i
    return None


def gesture_time(
    gesture: Gesture | float | WordMark,
    text: str,
    track_words: Sequence[TimedWordLike],
    duration: float,
) -> float:
    """Return when a gesture starts, in seconds from the audio onset.

    Parameters
    ----------
    gesture
        A gesture or its ``at``.
    text
        The utterance's text: word marks count its words (:func:`text_words`).
    track_words
        The lip-sync track's words with their start times (in order).
    duration
        The audio's length in seconds; the result is clipped to ``[0, duration]``.

    Notes
    -----
    A word mark is matched to the track's words in order (ignoring case and punctuation; a
    hyphenated text word may be several track words).  When the track has no such word (a
    synthesizer read "24" as two words, a track without words), the time is estimated: the
    track word at the same position when the counts agree, else the word's share of the
    duration.
    """
    at = gesture.at if isinstance(gesture, Gesture) else gesture
    if not isinstance(at, WordMark):
        return min(max(float(at), 0.0), max(duration, 0.0))
    words = text_words(text)
    index = _word_index(at, words)
    if index is None:
        return 0.0
    matched = _match_words(words, [w.word for w in track_words])
    if index in matched:
        start = float(track_words[matched[index]].start)
    elif len(track_words) == len(words):
        start = float(track_words[index].start)
    else:
        start = duration * index / max(len(words), 1)
    return min(max(start, 0.0), max(duration, 0.0))


def _match_words(words: Sequence[str], track: Sequence[str]) -> dict[int, int]:
    """Map text word indices to track word indices, matched in order."""
    text_norm = [_normal(w) for w in words]
    track_norm = [_normal(w) for w in track]
    out: dict[int, int] = {}
    j = 0
    for i, want in enumerate(text_norm):
        for k in range(j, len(track_norm)):
            joined = ""
            for m in range(k, len(track_norm)):  # "mm-hm" may be the track's "mm", "hm"
                joined += track_norm[m]
                if joined == want:
                    out[i] = k
                    j = m + 1
                    break
                if not want.startswith(joined):
                    break
            if i in out:
                break
    return out


# ------------------------------------------------------------------------------------- loading


def _parse_toml(text: str, path: Path, limits: Limits) -> dict[str, Any]:
    try:
        return parse_toml(text, path, what="utterance library", limits=limits)
    except tomllib.TOMLDecodeError as exc:
        raise LibraryError(f"{path}: invalid TOML: {exc}") from None


def _header_lines(text: str) -> list[int]:
    return [text.count("\n", 0, m.start()) + 1 for m in _HEADER_RE.finditer(text)]


def load_library(
    folder: Path | str,
    *,
    clips: Collection[str] | None = None,
    expressions: Collection[str] | None = None,
    check_audio: AudioCheck | None = None,
    check_visemes: VisemeCheck | None = None,
    limits: Limits | None = None,
) -> Library:
    """Load and validate the utterance library in ``folder`` (or its ``utterances.toml``).

    Parameters
    ----------
    folder
        The library folder, or the path of its ``utterances.toml``.
    clips, expressions
        The character's clip and expression names; a gesture or expression naming another is
        a problem (with a "did you mean" suggestion).  ``None``: not checked.
    check_audio, check_visemes
        Extra checks of each existing audio file and track (see :data:`AudioCheck`); an error
        they raise becomes a problem of that utterance.
    limits
        The limits in force (default :func:`~woz_app.limits.current_limits`).

    Returns
    -------
    Library
        Every utterance, each with its problems (none: the button is enabled).

    Raises
    ------
    InputFileError
        ``utterances.toml`` is missing, not a regular file, or not UTF-8 text.
    LibraryError
        It is not valid TOML.
    InputLimitError
        It is larger than ``max_text_mb``, nests deeper than ``max_toml_depth`` or holds more
        than ``max_utterances`` utterances.
    """
    lim = limits if limits is not None else current_limits()
    given = Path(folder)
    path = given if given.name == LIBRARY_FILE and not given.is_dir() else given / LIBRARY_FILE
    base = path.parent.resolve()
    text = read_text(path, "max_text_mb", what="utterance library", limits=lim)
    data = _parse_toml(text, path, lim)
    problems: list[Problem] = []
    for key in data:
        if key not in _TOP_KEYS:
            problems.append(
                Problem(
                    key[:80],
                    "unknown key (known: name, description, [[utterance]])"
                    + _suggest(key, _TOP_KEYS),
                )
            )
    name = data.get("name", base.name)
    if not isinstance(name, str) or not name.strip():
        problems.append(Problem("name", f"must be a non-empty string, not {_kind(name)}"))
        name = base.name
    entries = data.get("utterance", [])
    if not isinstance(entries, list):
        problems.append(Problem("utterance", "must be an array of tables ([[utterance]])"))
        entries = []
    if len(entries) > lim.max_utterances:
        raise InputLimitError(
            f"{path}: the library has {len(entries)} utterances, more than the limit "
            f"max_utterances={lim.max_utterances}; " + Limits.how_to_raise("max_utterances")
        )
    if not entries:
        problems.append(Problem("utterance", "the library has no utterances"))
    lines = _header_lines(text)
    use_lines = len(lines) == len(entries)
    checker = _Checker(base, path, lim, clips, expressions, check_audio, check_visemes)
    utterances: list[Utterance] = []
    for index, entry in enumerate(entries):
        line = lines[index] if use_lines else None
        if not isinstance(entry, dict):
            problems.append(
                Problem(f"utterance[{index + 1}]", f"must be a table, not {_kind(entry)}")
            )
            continue
        utterances.append(checker.utterance(entry, index, line))
    return Library(base, path, name.strip(), tuple(utterances), tuple(problems))


class _Checker:
    """Validates utterance tables one at a time; remembers ids and hotkeys for clashes."""

    def __init__(
        self,
        base: Path,
        path: Path,
        limits: Limits,
        clips: Collection[str] | None,
        expressions: Collection[str] | None,
        check_audio: AudioCheck | None,
        check_visemes: VisemeCheck | None,
    ) -> None:
        self.base = base
        self.path = path
        self.limits = limits
        self.clips = None if clips is None else frozenset(clips)
        self.expressions = None if expressions is None else frozenset(expressions)
        self.check_audio = check_audio
        self.check_visemes = check_visemes
        self.ids: dict[str, str] = {}
        self.hotkeys: dict[Hotkey, str] = {}

    def _where(self, index: int, line: int | None) -> str:
        return f"line {line}" if line is not None else f"utterance {index + 1}"

    def utterance(self, entry: Mapping[str, Any], index: int, line: int | None) -> Utterance:
        problems: list[Problem] = []

        def bad(key: str, message: str, *, missing: bool = False) -> None:
            problems.append(Problem(key, message, missing))

        for key in entry:
            if key not in _UTTERANCE_KEYS:
                bad(key[:80], "unknown key" + _suggest(key, _UTTERANCE_KEYS))
        uid = self._id(entry, index, line, bad)
        text = entry.get("text")
        if not isinstance(text, str) or not text.strip():
            bad("text", "required: what the utterance says (a non-empty string)")
            text = text if isinstance(text, str) else ""
        elif len(text) > MAX_TEXT_CHARS:
            bad("text", f"has {len(text)} characters (at most {MAX_TEXT_CHARS})")
        category = entry.get("category", "General")
        if not isinstance(category, str) or not category.strip():
            bad("category", f"must be a non-empty string, not {_kind(category)}")
            category = "General"
        elif len(category) > _MAX_CATEGORY:
            bad("category", f"has more than {_MAX_CATEGORY} characters")
        safe_id = uid if _ID_RE.fullmatch(uid) else f"utterance_{index + 1}"
        audio_name, audio = self._file(entry, "audio", f"audio/{safe_id}.wav", bad)
        visemes_name, visemes = self._file(entry, "visemes", f"visemes/{safe_id}.json", bad)
        duration: float | None = None
        if audio is not None:
            duration = self._check_audio(audio_name, audio, bad)
        if visemes is not None:
            self._check_visemes(visemes_name, visemes, duration, bad)
        hotkey = self._hotkey(entry, uid, bad)
        gestures = self._gestures(entry, text, bad)
        expression = self._expression(entry, bad)
        return Utterance(
            id=uid,
            text=text,
            audio=audio if audio is not None else self.base / f"audio/{safe_id}.wav",
            visemes=visemes if visemes is not None else self.base / f"visemes/{safe_id}.json",
            audio_name=audio_name,
            visemes_name=visemes_name,
            category=category.strip()[:_MAX_CATEGORY],
            hotkey=hotkey,
            gestures=gestures,
            expression=expression,
            problems=tuple(problems),
            line=line,
            index=index,
        )

    def _id(
        self,
        entry: Mapping[str, Any],
        index: int,
        line: int | None,
        bad: Callable[..., None],
    ) -> str:
        uid = entry.get("id")
        if not isinstance(uid, str) or not uid:
            bad("id", "required: a unique name such as 'greet_hello'")
            return f"#{index + 1}"
        if len(uid) > _MAX_ID or not _ID_RE.fullmatch(uid):
            bad(
                "id",
                f"{_short(uid)} must be 1–{_MAX_ID} letters, digits, '_', '.' or '-' "
                "starting with a letter or digit",
            )
            return uid[:_MAX_ID]
        if uid in self.ids:
            bad("id", f"'{uid}' is already the id of the utterance at {self.ids[uid]}")
        else:
            self.ids[uid] = self._where(index, line)
        return uid

    def _file(
        self, entry: Mapping[str, Any], key: str, default: str, bad: Callable[..., None]
    ) -> tuple[str, Path | None]:
        name = entry.get(key, default)
        if not isinstance(name, str) or not name.strip():
            bad(key, f"must be a file name relative to the library folder, not {_kind(name)}")
            return default, None
        if "\0" in name or len(name) > 1000:
            bad(key, "is not a usable file name")
            return default, None
        if key == "audio" and Path(name).suffix.lower() not in AUDIO_SUFFIXES:
            bad(key, f"{_short(name)} is not a WAV, FLAC or Ogg file ({', '.join(AUDIO_SUFFIXES)})")
            return name, None
        target = self.base / name
        try:
            confine(target, self.base, limits=self.limits)
        except OutsideFolderError:
            bad(
                key,
                f"{_short(name)} is outside the library folder; "
                + Limits.how_to_raise("allow_outside_files"),
            )
            return name, None
        return name, target

    def _stat(self, name: str, target: Path, key: str, bad: Callable[..., None]) -> bool:
        what = "audio file" if key == "audio" else "viseme track"
        try:
            info = os.stat(target)
        except FileNotFoundError:
            hint = (
                (
                    "record it, or make it from the text with "
                    "'woz-app utterances build LIBRARY --tts festival'"
                )
                if key == "audio"
                else ("make it with 'woz-app utterances build LIBRARY'")
            )
            bad(key, f"{_short(name)}: no such {what}; {hint}", missing=True)
            return False
        except OSError as exc:
            bad(key, f"{_short(name)}: cannot read the {what} ({exc.strerror})")
            return False
        if not stat.S_ISREG(info.st_mode):
            bad(key, f"{_short(name)}: not a regular file")
            return False
        limit = "max_audio_mb" if key == "audio" else "max_text_mb"
        if info.st_size > self.limits.bytes_limit(limit):
            bad(
                key,
                f"{_short(name)}: the {what} has {info.st_size / 2**20:.1f} MiB, more "
                f"than the limit {limit}={getattr(self.limits, limit)}; "
                + Limits.how_to_raise(limit),
            )
            return False
        if info.st_size == 0:
            bad(key, f"{_short(name)}: the {what} is empty")
            return False
        return True

    def _check_audio(self, name: str, target: Path, bad: Callable[..., None]) -> float | None:
        if not self._stat(name, target, "audio", bad):
            return None
        try:
            with open(target, "rb") as handle:
                head = handle.read(12)
        except OSError as exc:
            bad("audio", f"{_short(name)}: cannot read the audio file ({exc.strerror})")
            return None
        kinds = [kind for magic, at, kind in _MAGIC if head[at : at + len(magic)] == magic]
        if not kinds or (kinds[0] == "WAV" and head[8:12] != b"WAVE"):
            bad("audio", f"{_short(name)}: not a WAV, FLAC or Ogg file (unknown header)")
            return None
        if self.check_audio is None:
            return None
        try:
            return self.check_audio(target)
        except (WozError, OSError, ValueError, RuntimeError) as exc:
            bad("audio", f"{_short(name)}: cannot be played: {_one_line(exc)}")
            return None

    def _check_visemes(
        self, name: str, target: Path, duration: float | None, bad: Callable[..., None]
    ) -> None:
        if not self._stat(name, target, "visemes", bad) or self.check_visemes is None:
            return
        try:
            self.check_visemes(target, duration)
        except (WozError, OSError, ValueError, RuntimeError) as exc:
            bad("visemes", f"{_short(name)}: {_one_line(exc)}")

    def _hotkey(
        self, entry: Mapping[str, Any], uid: str, bad: Callable[..., None]
    ) -> Hotkey | None:
        if "hotkey" not in entry:
            return None
        value = entry["hotkey"]
        if not isinstance(value, str):
            bad("hotkey", f'must be a key such as "F1", not {_kind(value)}')
            return None
        try:
            hotkey = parse_hotkey(value)
        except ValueError as exc:
            bad("hotkey", str(exc))
            return None
        if hotkey in self.hotkeys:
            bad("hotkey", f"{hotkey} is already the hotkey of '{self.hotkeys[hotkey]}'")
            return None
        self.hotkeys[hotkey] = uid
        return hotkey

    def _gestures(
        self, entry: Mapping[str, Any], text: str, bad: Callable[..., None]
    ) -> tuple[Gesture, ...]:
        value = entry.get("gestures", [])
        if not isinstance(value, list):
            bad("gestures", f"must be an array of {{ clip, at }} tables, not {_kind(value)}")
            return ()
        if len(value) > MAX_GESTURES:
            bad("gestures", f"has {len(value)} gestures (at most {MAX_GESTURES})")
            return ()
        words = text_words(text)
        out: list[Gesture] = []
        for i, item in enumerate(value):
            key = f"gestures[{i + 1}]"
            if not isinstance(item, dict):
                bad(key, f'must be a table {{ clip = "nod_small", at = 0.5 }}, not {_kind(item)}')
                continue
            ok = True
            for k in item:
                if k not in _GESTURE_KEYS:
                    bad(f"{key}.{k[:80]}", "unknown key" + _suggest(k, _GESTURE_KEYS))
                    ok = False
            clip = item.get("clip")
            if not isinstance(clip, str) or not clip or len(clip) > _MAX_CLIP_NAME:
                bad(f"{key}.clip", "required: the name of one of the character's clips")
                continue
            if self.clips is not None and clip not in self.clips:
                bad(f"{key}.clip", f"unknown clip {_short(clip)}" + _suggest(clip, self.clips))
                ok = False
            if "at" not in item:
                bad(f"{key}.at", "required: seconds, 'word:N' or 'word:text'")
                continue
            try:
                at = parse_gesture_time(item["at"], max_s=self.limits.max_duration_s)
            except ValueError as exc:
                bad(f"{key}.at", str(exc))
                continue
            if isinstance(at, WordMark) and _word_index(at, words) is None:
                if at.index is not None:
                    bad(f"{key}.at", f"{at}: the text has only {len(words)} words")
                else:
                    bad(
                        f"{key}.at",
                        f"{at}: no such word in the text" + _suggest(at.word or "", words),
                    )
                continue
            if ok:
                out.append(Gesture(clip, at))
        return tuple(out)

    def _expression(self, entry: Mapping[str, Any], bad: Callable[..., None]) -> Expression | None:
        if "expression" not in entry:
            return None
        value = entry["expression"]
        if isinstance(value, str):
            value = {"name": value}
        if not isinstance(value, dict):
            bad(
                "expression",
                f"must be a table {{ name, weight, attack, release }}, not {_kind(value)}",
            )
            return None
        ok = True
        for k in value:
            if k not in _EXPRESSION_KEYS:
                bad(f"expression.{k[:80]}", "unknown key" + _suggest(k, _EXPRESSION_KEYS))
                ok = False
        name = value.get("name")
        if not isinstance(name, str) or not name or len(name) > _MAX_CLIP_NAME:
            bad("expression.name", "required: the name of one of the character's expressions")
            return None
        if self.expressions is not None and name not in self.expressions:
            bad(
                "expression.name",
                f"unknown expression {_short(name)}" + _suggest(name, self.expressions),
            )
            ok = False
        numbers: dict[str, float] = {}
        defaults = Expression(name)
        for key, high in (
            ("weight", 1.0),
            ("attack", self.limits.max_duration_s),
            ("release", self.limits.max_duration_s),
        ):
            raw = value.get(key, getattr(defaults, key))
            if isinstance(raw, bool) or not isinstance(raw, int | float):
                bad(f"expression.{key}", f"must be a number, not {_kind(raw)}")
                ok = False
                continue
            number = float(raw)
            if not math.isfinite(number) or not 0.0 <= number <= high:
                unit = "" if key == "weight" else " s"
                bad(f"expression.{key}", f"{number:g} is not from 0 to {high:g}{unit}")
                ok = False
                continue
            numbers[key] = number
        if not ok:
            return None
        return Expression(name, numbers["weight"], numbers["attack"], numbers["release"])


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0][:300] if text else type(exc).__name__
