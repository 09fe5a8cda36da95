"""``woz-app lipsync AUDIO [--text "…"] -o track.json`` (DESIGN §5 Contract)."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np
import pytest
import soundfile

from tests.lipsync.test_rhubarb import HELLO_THERE_JSON
from woz_app.cli import main
from woz_app.lipsync import VISEME_NAMES, load_track
from woz_app.lipsync.espeak import Espeak

TEXT = "Please bring me the black cup."


@pytest.fixture(scope="module")
def wav(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("library")
    speech = Espeak().synthesize(TEXT)
    path = folder / "audio" / "cup.wav"
    path.parent.mkdir()
    soundfile.write(path, speech.samples, speech.sample_rate_hz)
    return path


def check_contract(data: dict, audio: str) -> None:
    assert data["version"] == 1 and data["audio"] == audio
    assert {"words", "phones", "visemes", "duration"} <= set(data)
    for word in data["words"]:
        assert {"word", "start", "end"} <= set(word)
    for phone in data["phones"]:
        assert set(phone) == {"phone", "start", "end"}
    cues = data["visemes"]
    assert cues[0]["start"] == 0.0 and cues[-1]["end"] == data["duration"]
    for a, b in itertools.pairwise(cues):
        assert a["end"] == b["start"]
    assert {c["viseme"] for c in cues} <= set(VISEME_NAMES)


def test_with_a_transcript(wav: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = wav.parent.parent / "visemes" / "cup.json"
    out.parent.mkdir()
    assert main(["lipsync", str(wav), "--text", TEXT, "-o", str(out)]) == 0
    data = json.loads(out.read_text())
    check_contract(data, "../audio/cup.wav")
    assert [w["word"] for w in data["words"]] == TEXT.rstrip(".").split()
    assert all(w["aligned"] for w in data["words"])
    assert "PP" in {c["viseme"] for c in data["visemes"]}
    assert load_track(out).source == "alignment"
    printed = capsys.readouterr()
    assert "6 words (0 estimated)" in printed.out and printed.err == ""


def test_with_a_transcript_file_and_stdout(
    wav: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    transcript = tmp_path / "cup.txt"
    transcript.write_text(TEXT + "\n", encoding="utf-8")
    assert main(["lipsync", str(wav), "--text-file", str(transcript), "-o", "-"]) == 0
    data = json.loads(capsys.readouterr().out)
    check_contract(data, str(wav))
    assert len(data["words"]) == 6


def test_without_a_transcript(wav: Path, tmp_path: Path) -> None:
    out = tmp_path / "cup.json"
    assert main(["lipsync", str(wav), "-o", str(out), "--fps", "60"]) == 0
    data = json.loads(out.read_text())
    check_contract(data, data["audio"])
    assert (out.parent / data["audio"]).resolve() == wav.resolve()
    assert data["words"] == [] and len(data["phones"]) > 5
    assert data["source"] == "phone-recognition"
    assert min(c["end"] - c["start"] for c in data["visemes"]) >= 1 / 60 - 1e-4


def test_estimated_words_are_warned_about(
    wav: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "wrong.json"
    assert main(["lipsync", str(wav), "--text", "Nothing like what is said", "-o", str(out)]) == 0
    err = capsys.readouterr().err.splitlines()
    data = json.loads(out.read_text())
    estimated = [w for w in data["words"] if not w["aligned"]]
    assert estimated and len(err) == len(estimated)
    assert all(line.startswith("woz-app lipsync: warning: word ") for line in err)


def test_rhubarb_conversion(wav: Path, tmp_path: Path) -> None:
    rhubarb = tmp_path / "hello.json"
    rhubarb.write_text(HELLO_THERE_JSON, encoding="utf-8")
    out = tmp_path / "hello-visemes.json"
    assert main(["lipsync", str(wav), "--rhubarb", str(rhubarb), "-o", str(out)]) == 0
    data = json.loads(out.read_text())
    check_contract(data, data["audio"])
    assert [c["viseme"] for c in data["visemes"]] == ["sil", "E", "oh", "ou", "SS", "E", "SS",
                                                      "sil"]  # fmt: skip
    assert data["source"] == "rhubarb" and data["duration"] == 0.77


@pytest.mark.parametrize(
    ("make", "args", "needle"),
    [
        (None, [], "no such audio file"),
        ("text", [], "not an audio file"),
        ("wav", ["--fps", "0"], "--fps must be 1–1000"),
        ("wav", ["--fps", "nan"], "--fps must be 1–1000"),
        ("wav", ["--rhubarb", "/nonexistent.tsv"], "no such Rhubarb track"),
        ("wav", ["--text-file", "/nonexistent.txt"], "no such transcript"),
    ],
)
def test_bad_input_exits_1_with_one_line(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    make: str | None,
    args: list[str],
    needle: str,
) -> None:
    audio = tmp_path / "in.wav"
    if make == "text":
        audio.write_text("this is not sound")
    elif make == "wav":
        soundfile.write(audio, np.zeros(1600, np.int16), 16000)
    out = tmp_path / "out.json"
    assert main(["lipsync", str(audio), "-o", str(out), *args]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("woz-app lipsync: ") and needle in err[0]
    assert not out.exists()
