"""Hostile utterance libraries: ``woz-app check`` stays bounded and answers in one clear line.

The cases share one bounded child (:func:`tests.hostile.bounded.run_batch`, built by the
``batch`` fixture), except the FIFO, which runs alone.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from tests.behaviour.library_files import write_library
from tests.hostile.bounded import Outcome, assert_clean_error, run_batch, woz_app, woz_app_case

# No character: the cases are about the library, and the check starts faster without one.
ENV = {"WOZ_APP_CHARACTER": "/nonexistent-character"}


def _one(uid: str = "a", body: str = "") -> str:
    return f'[[utterance]]\nid = "{uid}"\ntext = "Hello."\n{body}\n'


def _touch(path: Path) -> Path:
    path.write_bytes(b"RIFF\x00\x00\x00\x00WAVE")
    return path


HOSTILE_AUDIO = {
    "dev-zero": (lambda p: p.symlink_to("/dev/zero"), ("audio:", "not a regular file")),
    "outside": (lambda p: p.symlink_to("/etc/passwd"), ("audio:", "outside the library folder")),
    "huge-sparse": (lambda p: os.truncate(_touch(p), 600 * 2**20), ("max_audio_mb=512",)),
}


@pytest.fixture(scope="module")
def batch(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[Outcome, Path]]:
    """Each ``woz-app check`` case in one bounded child: case → (outcome, library folder)."""
    cases, libs = {}, {}

    def check(case: str, lib: Path, **env: str) -> None:
        cases[case] = woz_app_case("check", str(lib), env={**ENV, **env})
        libs[case] = lib

    def folder(case: str) -> Path:
        return tmp_path_factory.mktemp(case.replace(":", "-")) / "lib"

    check(
        "deep", write_library(folder("deep"), "a = " + "[" * 200_000 + "]" * 200_000, files=False)
    )
    lib = write_library(folder("large"), _one() + "# " + "x" * 40_000 + "\n", files=False)
    check("large", lib, WOZ_APP_LIMITS="max_text_mb=0.01")
    toml = "".join(f'[[utterance]]\nid = "u{i}"\ntext = "x"\n' for i in range(10_001))
    check("many", write_library(folder("many"), toml, files=False))
    lib = folder("binary")
    lib.mkdir()
    (lib / "utterances.toml").write_bytes(b"id = \x80\x81\x82" + bytes(range(256)))
    check("binary", lib)
    for name, (make, needles) in HOSTILE_AUDIO.items():
        lib = write_library(folder(f"audio:{name}"), _one())
        (lib / "audio" / "a.wav").unlink()
        make(lib / "audio" / "a.wav")
        # /dev/zero is outside the folder too: allow that, so the next defence is the one tested
        env = {} if "outside" in needles[-1] else {"WOZ_APP_LIMITS": "allow_outside_files=1"}
        check(f"audio:{name}", lib, **env)
    lib = write_library(folder("track"), _one())
    (lib / "visemes" / "a.json").unlink()
    (lib / "visemes" / "a.json").symlink_to("/dev/zero")
    check("track", lib, WOZ_APP_LIMITS="allow_outside_files=1")
    big = "x" * 1_000_000
    toml = f'[[utterance]]\nid = "{big}"\ntext = "Hi."\nhotkey = "{big}"\n'
    check("huge-strings", write_library(folder("huge"), toml, files=False))
    outcomes = run_batch(cases, timeout_s=240.0)
    return {case: (outcomes[case], libs[case]) for case in cases}


def test_deeply_nested_toml(batch) -> None:
    assert_clean_error(batch["deep"][0], "utterances.toml", "max_toml_depth", "WOZ_APP_LIMITS")


def test_library_file_larger_than_the_limit(batch) -> None:
    outcome, lib = batch["large"]
    line = assert_clean_error(outcome, "max_text_mb")
    assert str(lib / "utterances.toml") in line


def test_too_many_utterances(batch) -> None:
    assert_clean_error(batch["many"][0], "10001 utterances", "max_utterances=10000")


def test_library_file_is_a_fifo(tmp_path: Path) -> None:
    lib = tmp_path / "lib"
    lib.mkdir()
    os.mkfifo(lib / "utterances.toml")
    outcome = woz_app("utterances", "build", str(lib), env=ENV, timeout_s=60.0)
    assert_clean_error(outcome, "woz-app utterances: ", "not a regular file")


def test_binary_library_file(batch) -> None:
    line = assert_clean_error(batch["binary"][0], "not UTF-8 text", "offset 5")
    assert "\\x" not in line


@pytest.mark.parametrize("name", list(HOSTILE_AUDIO))
def test_hostile_audio_files(batch, name: str) -> None:
    line = assert_clean_error(batch[f"audio:{name}"][0], "utterance 'a'", *HOSTILE_AUDIO[name][1])
    assert len(line) < 600


def test_track_is_a_device(batch) -> None:
    assert_clean_error(batch["track"][0], "visemes:", "not a regular file")


def test_huge_strings_give_short_messages(batch) -> None:
    outcome = batch["huge-strings"][0]
    assert outcome.returncode == 1 and "Traceback" not in outcome.stderr
    lines = outcome.stderr_lines
    assert 1 <= len(lines) <= 4
    assert all(len(line) < 600 for line in lines), [len(x) for x in lines]
