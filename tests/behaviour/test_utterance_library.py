"""The utterance library loader: per-utterance problems, file-level errors, the demo library."""

from __future__ import annotations

import doctest
import math
import os
import tomllib
import wave
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from tests.behaviour.library_files import (
    ADA_CLIPS,
    ADA_EXPRESSIONS,
    write_library,
    write_track,
    write_wav,
)
from tests.paths import REPO_ROOT
from woz_app.behaviour import (
    Expression,
    Gesture,
    Hotkey,
    LibraryError,
    WordMark,
    gesture_time,
    load_library,
    parse_gesture_time,
    parse_hotkey,
    text_words,
    utterance_library,
)
from woz_app.errors import InputFileError, InputLimitError
from woz_app.limits import Limits, use_limits

DEMO = REPO_ROOT / "utterances" / "demo"

GOOD = """
[[utterance]]
id = "a"
text = "Hello, nice to meet you."
category = "Greeting"
hotkey = "F1"
gestures = [{ clip = "wave", at = "word:1" }, { clip = "nod_small", at = 1.2 }]
expression = { name = "happy", weight = 0.6, attack = 0.3, release = 0.5 }
"""


def _entry(body: str, uid: str = "a", text: str = "Hello, nice to meet you.") -> str:
    return f'[[utterance]]\nid = "{uid}"\ntext = "{text}"\n{body}\n'


def _load(folder: Path, **kwargs: object):
    return load_library(folder, clips=ADA_CLIPS, expressions=ADA_EXPRESSIONS, **kwargs)


def test_the_design_example_loads_as_written(tmp_path: Path) -> None:
    lib = _load(write_library(tmp_path / "lib", GOOD))
    (u,) = lib.utterances
    assert u.enabled and not lib.problems
    assert (u.id, u.text, u.category) == ("a", "Hello, nice to meet you.", "Greeting")
    assert u.audio == (tmp_path / "lib" / "audio" / "a.wav").resolve()
    assert u.visemes == (tmp_path / "lib" / "visemes" / "a.json").resolve()
    assert u.hotkey == Hotkey("F1")
    assert u.gestures == (Gesture("wave", WordMark(index=1)), Gesture("nod_small", 1.2))
    assert u.expression == Expression("happy", 0.6, 0.3, 0.5)
    assert u.line == 2
    assert lib.name == "lib" and lib.get("a") is u and lib.get("zz") is None
    assert lib.by_hotkey() == {Hotkey("F1"): u}


def test_defaults_for_optional_keys(tmp_path: Path) -> None:
    lib = _load(write_library(tmp_path / "lib", '[[utterance]]\nid = "b"\ntext = "Yes."\n'))
    (u,) = lib.utterances
    assert u.enabled, u.problems
    assert (u.audio_name, u.visemes_name, u.category) == (
        "audio/b.wav",
        "visemes/b.json",
        "General",
    )
    assert (u.hotkey, u.gestures, u.expression) == (None, (), None)
    assert _load(write_library(tmp_path / "e", _entry('expression = "sad"'))).utterances[
        0
    ].expression == Expression("sad")


# Each row: the body of utterance "a" (text "Hello, nice to meet you."), the problem's key and
# a piece of its message.
BAD_ENTRIES = [
    ('hotky = "F1"', "hotky", "unknown key (did you mean 'hotkey'?)"),
    ('audio = "audio/missing.wav"', "audio", "'audio/missing.wav': no such audio file"),
    ('audio = "audio/a.mp3"', "audio", "not a WAV, FLAC or Ogg file"),
    ('audio = "../outside.wav"', "audio", "outside the library folder"),
    ("audio = 3", "audio", "must be a file name"),
    ('visemes = "visemes/none.json"', "visemes", "no such viseme track"),
    ('category = ""', "category", "non-empty string"),
    ('hotkey = "F25"', "hotkey", "unknown key 'F25'"),
    ('hotkey = "Hyper+A"', "hotkey", "unknown modifier 'Hyper'"),
    ('hotkey = "Ctrl+Ctrl+A"', "hotkey", "given twice"),
    ('hotkey = "Escape"', "hotkey", "stop key"),
    ("hotkey = 1", "hotkey", "must be a key"),
    (
        'gestures = [{ clip = "wav", at = 0.0 }]',
        "gestures[1].clip",
        "unknown clip 'wav' (did you mean 'wave'?)",
    ),
    ('gestures = [{ clip = "wave" }]', "gestures[1].at", "required"),
    ('gestures = [{ clip = "wave", at = -1 }]', "gestures[1].at", "not a time from 0"),
    ('gestures = [{ clip = "wave", at = nan }]', "gestures[1].at", "not a time from 0"),
    ('gestures = [{ clip = "wave", at = inf }]', "gestures[1].at", "not a time from 0"),
    ('gestures = [{ clip = "wave", at = "word:0" }]', "gestures[1].at", "count from 1"),
    ('gestures = [{ clip = "wave", at = "word:9" }]', "gestures[1].at", "only 5 words"),
    (
        'gestures = [{ clip = "wave", at = "word:meat" }]',
        "gestures[1].at",
        "no such word in the text (did you mean 'meet'?)",
    ),
    ('gestures = [{ clip = "wave", at = "line:2" }]', "gestures[1].at", "not seconds"),
    ('gestures = [{ clip = "wave", at = true }]', "gestures[1].at", "not a boolean"),
    ('gestures = [{ clip = "wave", at = 0, speed = 2 }]', "gestures[1].speed", "unknown key"),
    ('gestures = { clip = "wave" }', "gestures", "must be an array"),
    ("gestures = [3]", "gestures[1]", "must be a table"),
    ('expression = { name = "hapy" }', "expression.name", "(did you mean 'happy'?)"),
    ('expression = { name = "happy", weight = 1.5 }', "expression.weight", "not from 0 to 1"),
    ('expression = { name = "happy", attack = -0.1 }', "expression.attack", "not from 0"),
    ('expression = { name = "happy", release = nan }', "expression.release", "not from 0"),
    ('expression = { name = "happy", weight = "high" }', "expression.weight", "a number"),
    ('expression = { name = "happy", wieght = 1 }', "expression.wieght", "did you mean 'weight'?"),
    ("expression = { weight = 1 }", "expression.name", "required"),
    ("expression = 2", "expression", "must be a table"),
]


@pytest.mark.parametrize(("body", "key", "message"), BAD_ENTRIES)
def test_a_bad_entry_disables_its_button_and_says_why(
    tmp_path: Path, body: str, key: str, message: str
) -> None:
    toml = _entry(body) + _entry("", uid="b", text="Fine.")
    lib = _load(write_library(tmp_path / "lib", toml))
    bad, good = lib.utterances
    assert not bad.enabled
    assert [p.key for p in bad.problems] == [key], bad.problems
    assert message in bad.problems[0].message
    assert good.enabled, good.problems  # never blocks the others
    (line,) = lib.problem_lines()
    assert line.startswith(f"{lib.path}:1: utterance 'a': {key}: ")
    assert "\n" not in line


@pytest.mark.parametrize(
    ("toml", "key", "message"),
    [
        ('[[utterance]]\ntext = "Hi."\n', "id", "required"),
        ('[[utterance]]\nid = "a b"\ntext = "Hi."\n', "id", "letters, digits"),
        ('[[utterance]]\nid = "a"\n', "text", "required"),
        ('[[utterance]]\nid = "a"\ntext = "   "\n', "text", "required"),
        ('[[utterance]]\nid = "a"\ntext = 5\n', "text", "required"),
    ],
)
def test_id_and_text_are_required(tmp_path: Path, toml: str, key: str, message: str) -> None:
    (u,) = _load(write_library(tmp_path / "lib", toml)).utterances
    assert key in [p.key for p in u.problems]
    assert any(message in p.message for p in u.problems if p.key == key)


def test_missing_audio_is_marked_buildable(tmp_path: Path) -> None:
    lib = _load(write_library(tmp_path / "lib", _entry('audio = "audio/new.wav"')))
    (problem,) = lib.utterances[0].problems
    assert problem.missing and "utterances build" in problem.message


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda p: p.mkdir(parents=True), "not a regular file"),
        (lambda p: p.write_bytes(b"ID3\x03\x00 not really audio"), "unknown header"),
        (lambda p: p.write_bytes(b"RIFF\x00\x00\x00\x00AVI LIST"), "unknown header"),
        (lambda p: p.write_bytes(b""), "is empty"),
    ],
)
def test_unusable_audio_files(tmp_path: Path, make, message: str) -> None:
    folder = write_library(tmp_path / "lib", _entry(""))
    target = folder / "audio" / "a.wav"
    target.unlink()
    make(target)
    (problem,) = _load(folder).utterances[0].problems
    assert problem.key == "audio" and message in problem.message and not problem.missing


@pytest.mark.skipif(os.geteuid() == 0, reason="root can write into read-only folders")
def test_unreadable_audio_file(tmp_path: Path) -> None:
    folder = write_library(tmp_path / "lib", _entry(""))
    (folder / "audio" / "a.wav").chmod(0)
    (problem,) = _load(folder).utterances[0].problems
    assert "cannot read" in problem.message


def test_audio_symlink_out_of_the_folder_is_refused(tmp_path: Path) -> None:
    folder = write_library(tmp_path / "lib", _entry(""))
    outside = write_wav(tmp_path / "elsewhere.wav")
    (folder / "audio" / "a.wav").unlink()
    (folder / "audio" / "a.wav").symlink_to(outside)
    (problem,) = _load(folder).utterances[0].problems
    assert "outside the library folder" in problem.message
    with use_limits(Limits(allow_outside_files=True)):
        assert _load(folder).utterances[0].enabled


@pytest.mark.parametrize(
    ("suffix", "head"),
    [
        (".wav", b"RIFF\x10\x00\x00\x00WAVEfmt "),
        (".flac", b"fLaC\x00\x00\x00\x22"),
        (".ogg", b"OggS\x00\x02\x00\x00"),
        (".oga", b"OggS\x00\x02\x00\x00"),
    ],
)
def test_wav_flac_and_ogg_headers_are_accepted(tmp_path: Path, suffix: str, head: bytes) -> None:
    folder = write_library(tmp_path / "lib", _entry(f'audio = "audio/x{suffix}"'))
    (folder / "audio" / f"x{suffix}").write_bytes(head + bytes(100))
    assert _load(folder).utterances[0].enabled


def test_hotkey_clash_disables_the_later_utterance(tmp_path: Path) -> None:
    toml = (
        _entry('hotkey = "Ctrl+F1"')
        + _entry('hotkey = "ctrl+f1"', uid="b", text="Hi.")
        + _entry('hotkey = "Shift+Ctrl+F1"', uid="c", text="Ho.")
    )
    a, b, c = _load(write_library(tmp_path / "lib", toml)).utterances
    assert a.enabled and c.enabled
    (problem,) = b.problems
    assert (problem.key, problem.message) == ("hotkey", "Ctrl+F1 is already the hotkey of 'a'")
    assert c.hotkey == Hotkey("F1", ("Ctrl", "Shift"))


def test_duplicate_id_names_the_first(tmp_path: Path) -> None:
    a, b = _load(write_library(tmp_path / "lib", _entry("") + _entry(""))).utterances
    assert a.enabled
    assert "already the id of the utterance at line 1" in b.problems[0].message


def test_clips_and_expressions_are_not_checked_without_a_character(tmp_path: Path) -> None:
    toml = _entry('gestures = [{ clip = "anything", at = 0 }]\nexpression = { name = "x" }')
    assert load_library(write_library(tmp_path / "lib", toml)).utterances[0].enabled


def test_the_callers_audio_and_track_checks_become_problems(tmp_path: Path) -> None:
    folder = write_library(tmp_path / "lib", _entry("") + _entry("", uid="b", text="Yes."))
    seen: list[tuple[str, float | None]] = []

    def audio(path: Path) -> float:
        if path.name == "a.wav":
            raise ValueError("damaged after 10 frames")
        return 0.5

    def track(path: Path, duration: float | None) -> None:
        seen.append((path.name, duration))

    a, b = _load(folder, check_audio=audio, check_visemes=track).utterances
    assert [str(p) for p in a.problems] == [
        "audio: 'audio/a.wav': cannot be played: damaged after 10 frames"
    ]
    assert b.enabled
    assert seen == [("a.json", None), ("b.json", 0.5)]


def test_library_level_problems(tmp_path: Path) -> None:
    lib = _load(write_library(tmp_path / "lib", 'nmae = "x"\nutterance = [1]\n'))
    assert [p.key for p in lib.problems] == ["nmae", "utterance[1]"]
    assert "did you mean 'name'?" in lib.problems[0].message
    assert lib.utterances == ()
    empty = _load(write_library(tmp_path / "empty", 'name = "Empty"\n'))
    assert empty.name == "Empty" and "no utterances" in str(empty.problems[0])
    assert "array of tables" in str(
        _load(write_library(tmp_path / "s", "utterance = 3")).problems[0]
    )


@pytest.mark.parametrize(
    ("content", "error", "message"),
    [
        ('[[utterance]]\nid = "a\n', LibraryError, "invalid TOML"),
        ("[[utterance]]\nid = 1\nid = 2\n", LibraryError, "line 3"),
        (b"\xff\xfe\x00", InputFileError, "not UTF-16-LE text"),
        (b"id = \xc3\x28", InputFileError, "invalid byte at offset"),
        ("a = " + "[" * 40 + "]" * 40, InputLimitError, "max_toml_depth"),
    ],
)
def test_file_level_failures_raise(tmp_path: Path, content, error, message: str) -> None:
    folder = tmp_path / "lib"
    folder.mkdir()
    target = folder / "utterances.toml"
    if isinstance(content, bytes):
        target.write_bytes(content)
    else:
        target.write_text(content)
    with pytest.raises(error, match=message) as info:
        load_library(folder)
    assert str(target) in str(info.value) and "\n" not in str(info.value)


def test_missing_library_file(tmp_path: Path) -> None:
    with pytest.raises(InputFileError, match="no such utterance library"):
        load_library(tmp_path)


def test_too_many_utterances(tmp_path: Path) -> None:
    folder = write_library(tmp_path / "lib", _entry("", "a") + _entry("", "b") + _entry("", "c"))
    with use_limits(Limits(max_utterances=2)), pytest.raises(InputLimitError) as info:
        load_library(folder)
    assert "max_utterances=2" in str(info.value) and "WOZ_APP_LIMITS" in str(info.value)


def test_the_toml_file_itself_may_be_given(tmp_path: Path) -> None:
    folder = write_library(tmp_path / "lib", GOOD)
    assert _load(folder / "utterances.toml").folder == folder.resolve()


# ----------------------------------------------------------------- hotkeys and gesture times


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("F1", "F1"),
        ("f12", "F12"),
        ("F24", "F24"),
        ("a", "A"),
        ("7", "7"),
        ("ctrl+shift+a", "Ctrl+Shift+A"),
        ("Shift+Ctrl+a", "Ctrl+Shift+A"),
        ("control + 1", "Ctrl+1"),
        ("cmd+alt+space", "Alt+Meta+Space"),
        ("pageup", "PageUp"),
    ],
)
def test_parse_hotkey(text: str, expected: str) -> None:
    assert str(parse_hotkey(text)) == expected


@pytest.mark.parametrize("text", ["", "+", "Ctrl+", "F0", "F25", "ab", "Ctrl+Esc", "é"])
def test_parse_hotkey_rejects(text: str) -> None:
    with pytest.raises(ValueError):
        parse_hotkey(text)


@pytest.mark.parametrize(
    ("value", "expected"),
    [
        (0, 0.0),
        (1.25, 1.25),
        ("word:3", WordMark(index=3)),
        ("word: meet", WordMark(word="meet")),
        ("WORD:Hello", WordMark(word="Hello")),
    ],
)
def test_parse_gesture_time(value: object, expected: object) -> None:
    assert parse_gesture_time(value) == expected


@pytest.mark.parametrize(
    "value", [-0.1, math.nan, math.inf, 1e9, "word:", "word:0", "word:!!", "1.5", None, [1]]
)
def test_parse_gesture_time_rejects(value: object) -> None:
    with pytest.raises(ValueError):
        parse_gesture_time(value)


class _Word:
    def __init__(self, word: str, start: float) -> None:
        self.word, self.start = word, start


TRACK = [_Word("Mm", 0.1), _Word("hm", 0.3), _Word("I", 0.6), _Word("see", 0.8)]


@pytest.mark.parametrize(
    ("at", "expected"),
    [
        (WordMark(index=1), 0.1),  # "Mm-hm" is the track's "Mm", "hm"
        (WordMark(index=2), 0.6),
        (WordMark(word="see"), 0.8),
        (WordMark(word="SEE!"), 0.8),
        (0.5, 0.5),
        (5.0, 1.0),  # clipped to the duration
        (WordMark(index=9), 0.0),  # no such word (the loader refuses it anyway)
    ],
)
def test_gesture_time_matches_text_words_to_track_words(at, expected: float) -> None:
    assert gesture_time(Gesture("nod_small", at), "Mm-hm. I see.", TRACK, 1.0) == pytest.approx(
        expected
    )


def test_gesture_time_estimates_words_the_track_lacks() -> None:
    # festival reads "24" as "twenty four": the words after it still match
    track = [_Word("I'm", 0.0), _Word("twenty", 0.2), _Word("four", 0.5), _Word("today", 0.9)]
    assert gesture_time(WordMark(index=3), "I'm 24 today", track, 1.2) == pytest.approx(0.9)
    assert gesture_time(WordMark(index=2), "I'm 24 today", track, 1.2) == pytest.approx(0.4)
    assert gesture_time(WordMark(index=2), "one two", [], 2.0) == pytest.approx(1.0)


@given(
    words=st.lists(
        st.sampled_from(["a", "b", "see", "Mm-hm", "it's", "x1"]), min_size=1, max_size=8
    ),
    starts=st.lists(st.floats(-5, 50, allow_nan=False), max_size=10),
    index=st.integers(1, 12),
    duration=st.floats(0, 30, allow_nan=False),
)
def test_gesture_time_is_always_inside_the_audio(words, starts, index, duration) -> None:
    track = [_Word(w, s) for w, s in zip(words * 2, sorted(starts), strict=False)]
    t = gesture_time(WordMark(index=index), " ".join(words), track, duration)
    assert 0.0 <= t <= duration


def test_text_words() -> None:
    assert text_words("It's 5 o'clock — mm-hm, really?!") == (
        "It's",
        "5",
        "o'clock",
        "mm-hm",
        "really",
    )


def test_module_examples() -> None:
    result = doctest.testmod(utterance_library)
    assert result.attempted >= 3 and result.failed == 0


# ----------------------------------------------------------------- the demo library


def _ada_clips() -> set[str]:
    settings = tomllib.loads((REPO_ROOT / "characters" / "ada" / "character.toml").read_text())
    return set(settings["clips"])


def test_demo_library_is_complete() -> None:
    morphs = {"happy", "sad", "angry", "surprised", "relaxed", "browsUp", "browsConcern"}
    lib = load_library(DEMO, clips=_ada_clips(), expressions=morphs)
    assert lib.problem_lines() == []
    assert len(lib.utterances) >= 24
    assert {"Greeting", "Your day", "Small talk", "Empathy", "Backchannel", "Closing"} <= set(
        lib.categories
    )
    texts = {u.text for u in lib.utterances}
    assert {"Mm-hm.", "I see.", "Really?"} <= texts
    assert all(u.hotkey is not None for u in lib.utterances)
    assert sum(1 for u in lib.utterances if u.gestures) >= 24
    assert sum(1 for u in lib.utterances if u.expression) >= 20


def test_demo_audio_is_small_mono_wav() -> None:
    lib = load_library(DEMO)
    total = 0
    for u in lib.utterances:
        with wave.open(str(u.audio)) as w:
            assert w.getnchannels() == 1 and w.getsampwidth() == 2
            assert 16000 <= w.getframerate() <= 22050
        total += u.audio.stat().st_size + u.visemes.stat().st_size
    assert total < 4 * 2**20


def test_write_track_helper_is_valid(tmp_path: Path) -> None:
    from woz_app.lipsync import load_track

    assert load_track(write_track(tmp_path / "t.json", 0.7)).duration == pytest.approx(0.7)
