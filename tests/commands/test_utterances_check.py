"""``woz-app check LIBRARY``: every problem of an utterance library, one clear line each."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
import soundfile

from tests.behaviour.library_files import write_library, write_track, write_wav
from tests.paths import REPO_ROOT
from woz_app.cli import main
from woz_app.commands.check_library import (
    CHARACTER_VARIABLE,
    audio_duration,
    bundled_character_folder,
    check_track,
)

DEMO = REPO_ROOT / "utterances" / "demo"


def _entry(uid: str, body: str = "", text: str = "Hello, nice to meet you.") -> str:
    return f'[[utterance]]\nid = "{uid}"\ntext = "{text}"\n{body}\n'


def _check(path: Path, capsys: pytest.CaptureFixture[str]) -> tuple[int, list[str], list[str]]:
    status = main(["check", str(path)])
    captured = capsys.readouterr()
    return status, captured.out.splitlines(), captured.err.splitlines()


def test_demo_library_checks_clean(capsys: pytest.CaptureFixture[str]) -> None:
    status, out, err = _check(DEMO, capsys)
    assert (status, err) == (0, [])
    assert out[0].startswith(f"OK {DEMO}: ") and "in 6 categories" in out[0]
    assert "checked against" in out[0] and "characters/ada" in out[0]


def test_a_good_library(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    lib = write_library(tmp_path / "lib", _entry("a", 'gestures = [{ clip = "wave", at = 0 }]'))
    assert _check(lib, capsys)[0] == 0


# A bad library: each row makes one problem, and the check names it on one line.
BAD_LIBRARIES = [
    (
        "missing audio",
        _entry("a", 'audio = "audio/gone.wav"'),
        ":1: utterance 'a': audio: 'audio/gone.wav': no such audio file",
    ),
    (
        "unknown clip",
        _entry("a", 'gestures = [{ clip = "wavy", at = 0 }]'),
        "utterance 'a': gestures[1].clip: unknown clip 'wavy' (did you mean 'wave'?)",
    ),
    (
        "unknown expression",
        _entry("a", 'expression = { name = "joyful" }'),
        "utterance 'a': expression.name: unknown expression 'joyful'",
    ),
    (
        "hotkey clash",
        _entry("a", 'hotkey = "F1"') + _entry("b", 'hotkey = "f1"', "Hi."),
        ":5: utterance 'b': hotkey: F1 is already the hotkey of 'a'",
    ),
    (
        "unknown key",
        _entry("a", "gesture = []"),
        "utterance 'a': gesture: unknown key (did you mean 'gestures'?)",
    ),
]


@pytest.mark.parametrize(
    ("name", "toml", "message"), BAD_LIBRARIES, ids=[b[0] for b in BAD_LIBRARIES]
)
def test_bad_libraries_give_clear_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], name: str, toml: str, message: str
) -> None:
    lib = write_library(tmp_path / "lib", toml)
    status, _, err = _check(lib, capsys)
    assert status == 1
    assert len(err) == 1, err
    assert err[0].startswith(str(lib / "utterances.toml"))
    assert message in err[0]


def test_bad_toml_is_one_line_naming_file_and_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    lib = write_library(tmp_path / "lib", '[[utterance]]\nid = "a"\ntext = "unterminated\n')
    status, _, err = _check(lib, capsys)
    assert status == 1
    assert err == [
        f"{lib / 'utterances.toml'}: invalid TOML: Illegal character '\\n' (at line 3, column 21)"
    ]


def test_every_problem_is_reported(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    toml = (
        "extra = 1\n"  # before the first [[utterance]]: after it, it would belong to that one
        + _entry("a", 'audio = "audio/gone.wav"\nhotkey = "F1"')
        + _entry("b", 'hotkey = "F1"\ngestures = [{ clip = "wavy", at = "word:99" }]', "Hi.")
        + _entry("c", 'expression = { name = "happy", weight = 2 }', "Ho.")
    )
    status, _, err = _check(write_library(tmp_path / "lib", toml), capsys)
    assert status == 1
    keys = [
        re.match(r".*?\.toml(?::\d+)?: (?:utterance '\w+': )?([^:]+):", line)[1] for line in err
    ]
    assert keys == [
        "extra",
        "audio",
        "hotkey",
        "gestures[1].clip",
        "gestures[1].at",
        "expression.weight",
    ], err


@pytest.mark.parametrize(
    ("fmt", "suffix", "rate"),
    [
        ("WAV", ".wav", 8000),
        ("WAV", ".wav", 44100),
        ("FLAC", ".flac", 48000),
        ("OGG", ".ogg", 16000),
        ("OGG", ".ogg", 22050),
    ],
)
def test_wav_flac_ogg_at_any_rate(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], fmt: str, suffix: str, rate: int
) -> None:
    lib = write_library(tmp_path / "lib", _entry("x", f'audio = "audio/x{suffix}"'), files=False)
    samples = (np.sin(np.arange(rate) * 0.05) * 0.3).astype(np.float32)  # 1 s
    (lib / "audio").mkdir()
    soundfile.write(lib / "audio" / f"x{suffix}", samples, rate, format=fmt)
    write_track(lib / "visemes" / "x.json", 1.0)
    assert audio_duration(lib / "audio" / f"x{suffix}") == pytest.approx(1.0, abs=0.01)
    assert _check(lib, capsys)[0] == 0


@pytest.mark.parametrize(
    ("damage", "message"),
    [
        (lambda p: p.write_bytes(p.read_bytes()[:30]), "cannot be played"),
        (lambda p: p.write_bytes(p.read_bytes()[:60]), "the audio 0.00 s"),
        (lambda p: p.write_bytes(b"RIFF\x24\x00\x00\x00WAVEfmt " + bytes(40)), "cannot be played"),
        (lambda p: p.write_bytes(p.read_bytes()[: len(p.read_bytes()) // 3]), "the track lasts"),
    ],
)
def test_damaged_audio_is_found(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], damage, message: str
) -> None:
    lib = write_library(tmp_path / "lib", _entry("a") + _entry("b", text="Fine."))
    damage(lib / "audio" / "a.wav")
    status, _, err = _check(lib, capsys)
    assert status == 1 and len(err) == 1 and message in err[0], err
    assert "utterance 'a'" in err[0]


@pytest.mark.parametrize(
    ("track", "message"),
    [
        ({"version": 2}, "'version' must be 1"),
        (
            {
                "version": 1,
                "audio": "",
                "duration": 0.5,
                "words": [],
                "phones": [],
                "visemes": [{"viseme": "XX", "start": 0, "end": 0.5}],
            },
            "visemes[0]",
        ),
        (
            {
                "version": 1,
                "audio": "",
                "duration": 2.0,
                "words": [],
                "phones": [],
                "visemes": [{"viseme": "sil", "start": 0, "end": 2.0}],
            },
            "the track lasts 2.00 s",
        ),
    ],
)
def test_bad_tracks_are_found(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], track: dict, message: str
) -> None:
    lib = write_library(tmp_path / "lib", _entry("a"))
    (lib / "visemes" / "a.json").write_text(json.dumps(track))
    status, _, err = _check(lib, capsys)
    assert status == 1 and len(err) == 1 and "visemes:" in err[0] and message in err[0], err


def test_check_track_tolerance(tmp_path: Path) -> None:
    track = write_track(tmp_path / "t.json", 1.0)
    check_track(track, 1.04)
    check_track(track, None)
    with pytest.raises(ValueError, match="utterances build"):
        check_track(track, 1.2)


def test_audio_duration_refuses_silence_free_files(tmp_path: Path) -> None:
    empty = tmp_path / "e.wav"
    soundfile.write(empty, np.zeros(0, np.float32), 16000)
    with pytest.raises(OSError, match="no samples"):
        audio_duration(empty)
    assert audio_duration(write_wav(tmp_path / "s.wav", 0.25, 11025, channels=2)) == (
        pytest.approx(0.25, abs=1e-3)
    )


def test_the_character_can_be_named(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    assert bundled_character_folder() == REPO_ROOT / "characters" / "ada"
    other = tmp_path / "bob"
    shutil.copytree(REPO_ROOT / "characters" / "ada", other)
    text = (other / "character.toml").read_text().replace('wave = "clips/wave.clip.json"\n', "")
    (other / "character.toml").write_text(text)
    monkeypatch.setenv(CHARACTER_VARIABLE, str(other))
    lib = write_library(tmp_path / "lib", _entry("a", 'gestures = [{ clip = "wave", at = 0 }]'))
    status, out, err = _check(lib, capsys)
    assert status == 1 and "unknown clip 'wave'" in err[0]
    monkeypatch.setenv(CHARACTER_VARIABLE, str(tmp_path / "nobody"))
    status, out, err = _check(lib, capsys)
    assert status == 0 and "clips and expressions not checked" in out[-1]
