"""Hostile utterance libraries: ``woz-app check`` stays bounded and answers in one clear line."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from tests.behaviour.library_files import write_library
from tests.hostile.bounded import assert_clean_error, woz_app

# No character: the cases are about the library, and the check starts faster without one.
ENV = {"WOZ_APP_CHARACTER": "/nonexistent-character"}


def _check(lib: Path, **env: str):
    return woz_app("check", str(lib), env={**ENV, **env}, timeout_s=60.0)


def _one(uid: str = "a", body: str = "") -> str:
    return f'[[utterance]]\nid = "{uid}"\ntext = "Hello."\n{body}\n'


def test_deeply_nested_toml(tmp_path: Path) -> None:
    lib = write_library(tmp_path / "lib", "a = " + "[" * 200_000 + "]" * 200_000, files=False)
    assert_clean_error(_check(lib), "utterances.toml", "max_toml_depth", "WOZ_APP_LIMITS")


def test_library_file_larger_than_the_limit(tmp_path: Path) -> None:
    lib = write_library(tmp_path / "lib", _one() + "# " + "x" * 40_000 + "\n", files=False)
    line = assert_clean_error(_check(lib, WOZ_APP_LIMITS="max_text_mb=0.01"), "max_text_mb")
    assert str(lib / "utterances.toml") in line


def test_too_many_utterances(tmp_path: Path) -> None:
    toml = "".join(f'[[utterance]]\nid = "u{i}"\ntext = "x"\n' for i in range(10_001))
    lib = write_library(tmp_path / "lib", toml, files=False)
    assert_clean_error(_check(lib), "10001 utterances", "max_utterances=10000")


def test_library_file_is_a_fifo(tmp_path: Path) -> None:
    lib = tmp_path / "lib"
    lib.mkdir()
    os.mkfifo(lib / "utterances.toml")
    outcome = woz_app("utterances", "build", str(lib), env=ENV, timeout_s=60.0)
    assert_clean_error(outcome, "woz-app utterances: ", "not a regular file")


def test_binary_library_file(tmp_path: Path) -> None:
    lib = tmp_path / "lib"
    lib.mkdir()
    (lib / "utterances.toml").write_bytes(b"id = \x80\x81\x82" + bytes(range(256)))
    line = assert_clean_error(_check(lib), "not UTF-8 text", "offset 5")
    assert "\\x" not in line


@pytest.mark.parametrize(
    ("make", "needles"),
    [
        (lambda p: p.symlink_to("/dev/zero"), ("audio:", "not a regular file")),
        (lambda p: p.symlink_to("/etc/passwd"), ("audio:", "outside the library folder")),
        (lambda p: os.truncate(_touch(p), 600 * 2**20), ("max_audio_mb=512",)),
    ],
    ids=["dev-zero", "outside", "huge-sparse"],
)
def test_hostile_audio_files(tmp_path: Path, make, needles: tuple[str, ...]) -> None:
    lib = write_library(tmp_path / "lib", _one())
    (lib / "audio" / "a.wav").unlink()
    make(lib / "audio" / "a.wav")
    # /dev/zero is outside the folder too: allow that, so the next defence is the one tested
    env = {} if "outside" in needles[-1] else {"WOZ_APP_LIMITS": "allow_outside_files=1"}
    line = assert_clean_error(_check(lib, **env), "utterance 'a'", *needles)
    assert len(line) < 600


def test_track_is_a_device(tmp_path: Path) -> None:
    lib = write_library(tmp_path / "lib", _one())
    (lib / "visemes" / "a.json").unlink()
    (lib / "visemes" / "a.json").symlink_to("/dev/zero")
    outcome = _check(lib, WOZ_APP_LIMITS="allow_outside_files=1")
    assert_clean_error(outcome, "visemes:", "not a regular file")


def test_huge_strings_give_short_messages(tmp_path: Path) -> None:
    big = "x" * 1_000_000
    toml = f'[[utterance]]\nid = "{big}"\ntext = "Hi."\nhotkey = "{big}"\n'
    lib = write_library(tmp_path / "lib", toml, files=False)
    outcome = _check(lib)
    assert outcome.returncode == 1 and "Traceback" not in outcome.stderr
    lines = outcome.stderr_lines
    assert 1 <= len(lines) <= 4
    assert all(len(line) < 600 for line in lines), [len(x) for x in lines]


def _touch(path: Path) -> Path:
    path.write_bytes(b"RIFF\x00\x00\x00\x00WAVE")
    return path
