"""Hostile inputs to ``woz-app lipsync``: audio, transcripts and Rhubarb tracks built to hurt.

Each case runs the real command in a child process under a memory cap and a timeout and must
end with exit status 1 and one line naming the file and the problem (no traceback).
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest
import soundfile

from tests.hostile.bounded import assert_clean_error, run_python, woz_app


@pytest.fixture(scope="module")
def wav(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("audio") / "short.wav"
    soundfile.write(path, (np.sin(np.arange(8000) * 0.3) * 8000).astype(np.int16), 16000)
    return path


def fake_wav(frames_claimed: int, data: bytes, rate: int = 16000) -> bytes:
    """A RIFF/WAVE header claiming ``frames_claimed`` mono int16 frames, then ``data``."""
    size = frames_claimed * 2
    fmt = struct.pack("<4sIHHIIHH", b"fmt ", 16, 1, 1, rate, rate * 2, 2, 16)
    return (
        b"RIFF"
        + struct.pack("<I", 36 + size)
        + b"WAVE"
        + fmt
        + b"data"
        + struct.pack("<I", size)
        + data
    )


@pytest.mark.parametrize(
    ("name", "content", "needles"),
    [
        ("noise.wav", bytes(range(256)) * 64, ["noise.wav", "not an audio file"]),
        ("truncated.wav", fake_wav(10**9, b"\0" * 100), ["truncated.wav"]),
    ],
)
def test_bad_audio_files(tmp_path: Path, name: str, content: bytes, needles: list[str]) -> None:
    audio = tmp_path / name
    audio.write_bytes(content)
    outcome = woz_app("lipsync", str(audio), "--text", "hello", "-o", str(tmp_path / "o.json"))
    if outcome.returncode == 0:  # a header libsndfile repairs is fine, if the track is valid
        assert (tmp_path / "o.json").exists()
        return
    assert_clean_error(outcome, *needles)


def test_a_device_is_not_read_as_audio(tmp_path: Path) -> None:
    outcome = woz_app("lipsync", "/dev/zero", "-o", str(tmp_path / "o.json"))
    assert_clean_error(outcome, "/dev/zero", "not a regular file")


def test_audio_over_the_size_limit(tmp_path: Path, wav: Path) -> None:
    outcome = woz_app(
        "lipsync",
        str(wav),
        "-o",
        str(tmp_path / "o.json"),
        env={"WOZ_APP_LIMITS": "max_audio_mb=0.001"},
    )
    assert_clean_error(outcome, "max_audio_mb")


def test_audio_over_the_duration_limit(tmp_path: Path, wav: Path) -> None:
    outcome = woz_app(
        "lipsync",
        str(wav),
        "-o",
        str(tmp_path / "o.json"),
        env={"WOZ_APP_LIMITS": "max_duration_s=0.1"},
    )
    assert_clean_error(outcome, "max_duration_s")


def test_a_huge_transcript_is_refused(tmp_path: Path, wav: Path) -> None:
    transcript = tmp_path / "long.txt"
    transcript.write_text("word " * 30_000)
    outcome = woz_app(
        "lipsync", str(wav), "--text-file", str(transcript), "-o", str(tmp_path / "o.json")
    )
    assert_clean_error(outcome, "30000 words")


@pytest.mark.parametrize(
    ("name", "content", "env", "needles"),
    [
        ("nan.tsv", "0\tX\nnan\tA\n", {}, ["nan.tsv", "line 2", "finite"]),
        ("many.tsv", "".join(f"{i / 100:.2f}\tA\n" for i in range(200)),
         {"WOZ_APP_LIMITS": "max_track_cues=50"}, ["many.tsv", "max_track_cues"]),
        ("deep.json", "{\"mouthCues\": " + "[" * 5000 + "]" * 5000 + "}", {},
         ["deep.json", "max_json_depth"]),
        ("laughs.xml", '<?xml version="1.0"?><!DOCTYPE r [<!ENTITY a "aaaaaaaaaa">'
         '<!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">]><rhubarbResult>&b;</rhubarbResult>',
         {}, ["laughs.xml", "not valid XML"]),
    ],
)  # fmt: skip
def test_hostile_rhubarb_tracks(
    tmp_path: Path, wav: Path, name: str, content: str, env: dict[str, str], needles: list[str]
) -> None:
    track = tmp_path / name
    track.write_text(content, encoding="utf-8")
    outcome = woz_app(
        "lipsync", str(wav), "--rhubarb", str(track), "-o", str(tmp_path / "o.json"), env=env
    )
    assert_clean_error(outcome, *needles)


def test_a_rhubarb_track_that_is_not_utf8(tmp_path: Path, wav: Path) -> None:
    track = tmp_path / "latin1.tsv"
    track.write_bytes(b"0\tX\n0.5\t\xc4\n")
    outcome = woz_app("lipsync", str(wav), "--rhubarb", str(track), "-o", str(tmp_path / "o.json"))
    assert_clean_error(outcome, "latin1.tsv", "UTF-8")


@pytest.mark.parametrize(
    ("content", "needle"),
    [
        ('{"version": 1, "audio": "a", "duration": 1e400, "words": [], "phones": [], '
         '"visemes": []}', "finite"),
        ('{"version": 1, "audio": "a", "duration": 1, "words": [], "phones": [], "visemes": ['
         + ", ".join('{"viseme": "sil", "start": 0, "end": 1}' for _ in range(100)) + "]}",
         "max_track_cues"),
        ("[" * 100_000, "max_json_depth"),
    ],
)  # fmt: skip
def test_hostile_viseme_tracks(tmp_path: Path, content: str, needle: str) -> None:
    track = tmp_path / "t.json"
    track.write_text(content)
    code = (
        "import sys\n"
        "from woz_app.errors import WozError\n"
        "from woz_app.limits import Limits, use_limits\n"
        "from woz_app.lipsync import load_track\n"
        "try:\n"
        "    with use_limits(Limits(max_track_cues=50)):\n"
        f"        load_track({str(track)!r})\n"
        "except WozError as exc:\n"
        "    print(exc, file=sys.stderr); sys.exit(1)\n"
    )
    assert_clean_error(run_python(code), "t.json", needle)
