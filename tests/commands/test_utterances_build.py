"""``woz-app utterances build LIBRARY [--tts festival|espeak]``: missing tracks and audio."""

from __future__ import annotations

import io
import shutil
import wave
from pathlib import Path

import pytest

from tests.behaviour.library_files import write_library, write_wav
from woz_app.behaviour import load_library
from woz_app.cli import main
from woz_app.commands.check_library import load_checked_library
from woz_app.commands.utterances import ProgressBar, build_library
from woz_app.lipsync import load_track

TWO = """
[[utterance]]
id = "hello"
text = "Hello, nice to meet you."
gestures = [{ clip = "wave", at = "word:nice" }]

[[utterance]]
id = "yes"
text = "Yes, I see."
"""


def _library(tmp_path: Path, toml: str = TWO) -> Path:
    return write_library(tmp_path / "lib", toml, files=False)


def test_tts_makes_audio_and_tracks_from_the_synthesizers_timings(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    lib = _library(tmp_path)
    assert main(["utterances", "build", str(lib), "--tts", "espeak", "--rate", "16000"]) == 0
    out = capsys.readouterr().out
    assert "made audio/hello.wav, visemes/hello.json (espeak:en-us+f3" in out
    assert "2 made, 0 failed" in out
    with wave.open(str(lib / "audio" / "hello.wav")) as w:
        assert (w.getnchannels(), w.getframerate()) == (1, 16000)
        duration = w.getnframes() / w.getframerate()
    track = load_track(lib / "visemes" / "hello.json")
    assert track.audio == "../audio/hello.wav"
    assert track.source == "tts:espeak:en-us+f3"
    assert track.duration == pytest.approx(duration, abs=1e-3)
    assert [w.word for w in track.words] == ["Hello", "nice", "to", "meet", "you"]
    assert track.words[0].start == pytest.approx(0.02, abs=0.01)  # leading pause trimmed
    library = load_checked_library(lib)
    assert [u.enabled for u in library.utterances] == [True, True], library.problem_lines()


def test_without_tts_missing_audio_fails_with_the_way_out(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    lib = _library(tmp_path)
    assert main(["utterances", "build", str(lib)]) == 1
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 2
    assert err[0].startswith("woz-app utterances: ") and "hello.wav: no such audio file" in err[0]
    assert "--tts festival|espeak" in err[0]


def test_existing_audio_gets_an_aligned_track(tmp_path: Path) -> None:
    lib = _library(tmp_path)
    build_library(lib, tts="espeak")
    (lib / "visemes" / "hello.json").unlink()
    before = (lib / "audio" / "hello.wav").read_bytes()
    lines: list[str] = []
    report = build_library(lib, say=lines.append)
    assert report.failed == []
    assert len(lines) == 1 and lines[0].startswith("visemes/hello.json (")
    assert (lib / "audio" / "hello.wav").read_bytes() == before  # never touched
    track = load_track(lib / "visemes" / "hello.json")
    assert track.source == "alignment" and len(track.words) == 5
    assert build_library(lib).made == []  # nothing left to make


def test_force_remakes_tracks_and_with_tts_audio(tmp_path: Path) -> None:
    lib = _library(tmp_path)
    build_library(lib, tts="espeak")
    assert len(build_library(lib, force=True).made) == 2  # tracks, by alignment
    assert load_track(lib / "visemes" / "yes.json").source == "alignment"
    assert len(build_library(lib, tts="espeak", force=True).made) == 2
    assert load_track(lib / "visemes" / "yes.json").source.startswith("tts:")


def test_broken_entries_are_skipped_and_others_built(tmp_path: Path) -> None:
    toml = (
        TWO
        + '\n[[utterance]]\nid = "bad"\n'
        + '\n[[utterance]]\nid = "x"\ntext = "Hi."\naudio = "../x.wav"\n'
    )
    lib = _library(tmp_path, toml)
    report = build_library(lib, tts="espeak")
    assert len(report.made) == 2 and report.failed == []
    assert [n.split(":")[0] for n in report.notes] == ["utterance 'bad'", "utterance 'x'"]
    assert not (tmp_path / "x.wav").exists()


def test_a_library_that_cannot_be_read(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["utterances", "build", str(tmp_path)]) == 1
    err = capsys.readouterr().err.splitlines()
    assert err == [f"woz-app utterances: {tmp_path / 'utterances.toml'}: no such utterance library"]
    lib = _library(tmp_path, "[[utterance]\n")
    assert main(["utterances", "build", str(lib)]) == 1
    assert "invalid TOML" in capsys.readouterr().err
    assert main(["utterances", "build", str(lib), "--rate", "100"]) == 1
    assert "--rate must be 8000–96000 Hz" in capsys.readouterr().err


def test_unknown_synthesizer_is_refused_by_the_parser(tmp_path: Path) -> None:
    with pytest.raises(SystemExit) as info:
        main(["utterances", "build", str(tmp_path), "--tts", "sam"])
    assert info.value.code == 2


@pytest.mark.skipif(shutil.which("festival") is None, reason="festival is not installed")
def test_festival_build(tmp_path: Path) -> None:
    lib = _library(tmp_path, '[[utterance]]\nid = "hello"\ntext = "Mm-hm, I see."\n')
    report = build_library(lib, tts="festival")
    assert report.failed == [] and "festival:cmu_us_slt_arctic_hts" in report.made[0]
    track = load_track(lib / "visemes" / "hello.json")
    assert [p.phone for p in track.phones][:5] == ["AH", "M", "HH", "AH", "M"]
    assert load_checked_library(lib).utterances[0].enabled


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_bar_draws_on_a_terminal_only() -> None:
    tty = _Terminal()
    bar = ProgressBar(4, tty, width=8)
    bar.step("a")
    bar.step("b")
    bar.finish()
    assert tty.getvalue() == "\r\033[K[##------] 1/4 a\r\033[K[####----] 2/4 b\n"
    plain = io.StringIO()
    quiet = ProgressBar(4, plain)
    quiet.step("a")
    quiet.finish()
    assert plain.getvalue() == "" and not quiet.enabled
    assert ProgressBar(0, plain).line() == "[" + "#" * 30 + "] 0/0 "


def test_build_advances_the_bar_once_per_utterance(tmp_path: Path) -> None:
    lib = _library(tmp_path)
    write_wav(lib / "audio" / "hello.wav")
    write_wav(lib / "audio" / "yes.wav")
    tty = _Terminal()
    build_library(lib, progress=ProgressBar(0, tty))
    assert tty.getvalue().count("/2 ") == 4  # shown, then stepped, for each
    assert "[" + "#" * 30 + "] 2/2 yes" in tty.getvalue()
    assert len(load_library(lib).enabled) == 2
