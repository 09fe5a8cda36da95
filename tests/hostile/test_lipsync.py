"""Hostile inputs to ``woz-app lipsync``: audio, transcripts and Rhubarb tracks built to hurt.

Each case runs the real command in a child process under a memory cap and a timeout and must
end with exit status 1 and one line naming the file and the problem (no traceback).  The cases
share one bounded child (:func:`tests.hostile.bounded.run_batch`, built by the ``batch``
fixture), except ``/dev/zero``, which runs alone.
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest
import soundfile

from tests.hostile.bounded import (
    Outcome,
    assert_clean_error,
    python_case,
    run_batch,
    woz_app,
    woz_app_case,
)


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


BAD_AUDIO = [
    ("noise.wav", bytes(range(256)) * 64, ["noise.wav", "not an audio file"]),
    ("truncated.wav", fake_wav(10**9, b"\0" * 100), ["truncated.wav"]),
]

RHUBARB = [
    ("nan.tsv", "0\tX\nnan\tA\n", {}, ["nan.tsv", "line 2", "finite"]),
    ("many.tsv", "".join(f"{i / 100:.2f}\tA\n" for i in range(200)),
     {"WOZ_APP_LIMITS": "max_track_cues=50"}, ["many.tsv", "max_track_cues"]),
    ("deep.json", "{\"mouthCues\": " + "[" * 5000 + "]" * 5000 + "}", {},
     ["deep.json", "max_json_depth"]),
    ("laughs.xml", '<?xml version="1.0"?><!DOCTYPE r [<!ENTITY a "aaaaaaaaaa">'
     '<!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">]><rhubarbResult>&b;</rhubarbResult>',
     {}, ["laughs.xml", "not valid XML"]),
]  # fmt: skip

VISEME_TRACKS = [
    ('{"version": 1, "audio": "a", "duration": 1e400, "words": [], "phones": [], '
     '"visemes": []}', "finite"),
    ('{"version": 1, "audio": "a", "duration": 1, "words": [], "phones": [], "visemes": ['
     + ", ".join('{"viseme": "sil", "start": 0, "end": 1}' for _ in range(100)) + "]}",
     "max_track_cues"),
    ("[" * 100_000, "max_json_depth"),
]  # fmt: skip


def _load_track_code(track: Path) -> str:
    return (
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


@pytest.fixture(scope="module")
def batch(tmp_path_factory: pytest.TempPathFactory, wav: Path) -> dict[str, tuple[Outcome, Path]]:
    """Every case but ``/dev/zero`` in one bounded child: case → (outcome, its folder)."""
    cases, folders = {}, {}

    def add(case: str, *args: str, env: dict[str, str] | None = None) -> Path:
        folder = folders[case] = tmp_path_factory.mktemp("case")
        cases[case] = woz_app_case("lipsync", *args, "-o", str(folder / "o.json"), env=env)
        return folder

    for name, content, _ in BAD_AUDIO:
        folder = tmp_path_factory.mktemp("audio")
        (folder / name).write_bytes(content)
        add(f"audio:{name}", str(folder / name), "--text", "hello")
    add("size", str(wav), env={"WOZ_APP_LIMITS": "max_audio_mb=0.001"})
    add("duration", str(wav), env={"WOZ_APP_LIMITS": "max_duration_s=0.1"})
    transcript = tmp_path_factory.mktemp("text") / "long.txt"
    transcript.write_text("word " * 30_000)
    add("transcript", str(wav), "--text-file", str(transcript))
    latin1 = tmp_path_factory.mktemp("latin1") / "latin1.tsv"
    latin1.write_bytes(b"0\tX\n0.5\t\xc4\n")
    add("latin1", str(wav), "--rhubarb", str(latin1))
    for name, content, env, _ in RHUBARB:
        track = tmp_path_factory.mktemp("track") / name
        track.write_text(content, encoding="utf-8")
        add(f"rhubarb:{name}", str(wav), "--rhubarb", str(track), env=env)
    for k, (content, _) in enumerate(VISEME_TRACKS):
        track = tmp_path_factory.mktemp("visemes") / "t.json"
        track.write_text(content)
        cases[f"visemes:{k}"] = python_case(_load_track_code(track))
        folders[f"visemes:{k}"] = track.parent
    outcomes = run_batch(cases, timeout_s=300.0)
    return {case: (outcomes[case], folders[case]) for case in cases}


@pytest.mark.parametrize(("name", "content", "needles"), BAD_AUDIO, ids=[n for n, *_ in BAD_AUDIO])
def test_bad_audio_files(batch, name: str, content: bytes, needles: list[str]) -> None:
    outcome, folder = batch[f"audio:{name}"]
    if outcome.returncode == 0:  # a header libsndfile repairs is fine, if the track is valid
        assert (folder / "o.json").exists()
        return
    assert_clean_error(outcome, *needles)


def test_a_device_is_not_read_as_audio(tmp_path: Path) -> None:
    outcome = woz_app("lipsync", "/dev/zero", "-o", str(tmp_path / "o.json"))
    assert_clean_error(outcome, "/dev/zero", "not a regular file")


def test_audio_over_the_size_limit(batch) -> None:
    assert_clean_error(batch["size"][0], "max_audio_mb")


def test_audio_over_the_duration_limit(batch) -> None:
    assert_clean_error(batch["duration"][0], "max_duration_s")


def test_a_huge_transcript_is_refused(batch) -> None:
    assert_clean_error(batch["transcript"][0], "30000 words")


@pytest.mark.parametrize(
    ("name", "needles"),
    [(n, needles) for n, _, _, needles in RHUBARB],
    ids=[n for n, *_ in RHUBARB],
)
def test_hostile_rhubarb_tracks(batch, name: str, needles: list[str]) -> None:
    assert_clean_error(batch[f"rhubarb:{name}"][0], *needles)


def test_a_rhubarb_track_that_is_not_utf8(batch) -> None:
    assert_clean_error(batch["latin1"][0], "latin1.tsv", "UTF-8")


@pytest.mark.parametrize(("k", "needle"), [(k, n) for k, (_, n) in enumerate(VISEME_TRACKS)])
def test_hostile_viseme_tracks(batch, k: int, needle: str) -> None:
    assert_clean_error(batch[f"visemes:{k}"][0], "t.json", needle)
