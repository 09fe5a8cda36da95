"""``woz-app check``: exit codes and messages."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.motion.xml_samples import CATALOGUE, DESIGN_EXAMPLE
from woz_app.cli import main
from woz_app.motion import parse_behaviour


@pytest.fixture
def good(tmp_path: Path) -> Path:
    path = tmp_path / "good.xml"
    path.write_text(CATALOGUE)
    return path


@pytest.fixture
def bad(tmp_path: Path) -> Path:
    path = tmp_path / "bad.xml"
    path.write_text(
        DESIGN_EXAMPLE.replace(
            '<Zero duration="uniform(2, 6)"/>', '<Zero duration="uniform(2 6)"/>'
        )
    )
    return path


def test_ok(good: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", str(good)]) == 0
    out = capsys.readouterr().out
    lines = out.strip().splitlines()
    count = len(parse_behaviour(CATALOGUE).definitions)
    assert lines[0] == f"OK {good}: {count} definitions, inputs: gaze_yaw, pitch"
    assert lines[1].startswith(f"note {good}: defined but not used by main: added, blended")


def test_error_names_file_line_element_attribute(
    bad: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["check", str(bad)]) == 1
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.startswith(f"{bad}:10 <Zero> attribute 'duration':")
    assert "uniform(a, b)" in captured.err


def test_many_paths_worst_status(good: Path, bad: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", str(good), str(bad)]) == 1
    captured = capsys.readouterr()
    assert captured.out.startswith("OK ")
    assert str(bad) in captured.err


def test_directories(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    char = tmp_path / "alice"
    char.mkdir()
    (char / "character.toml").write_text("")
    assert main(["check", str(char)]) == 1  # character.toml is checked: it needs a model
    assert "character.toml: model: required" in capsys.readouterr().err
    (char / "character.toml").unlink()  # a folder with only a behaviour.xml
    (char / "behaviour.xml").write_text(DESIGN_EXAMPLE)
    assert main(["check", str(char)]) == 0
    assert "OK " in capsys.readouterr().out
    (char / "behaviour.xml").write_text("<Behaviour/>")
    assert main(["check", str(char)]) == 1
    lib = tmp_path / "lib"
    lib.mkdir()
    (lib / "utterances.toml").write_text("")
    assert main(["check", str(lib)]) == 1  # a library without utterances
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["check", str(empty)]) == 1
    assert main(["check", str(tmp_path / "missing.xml")]) == 1
    (tmp_path / "notes.txt").write_text("x")
    assert main(["check", str(tmp_path / "notes.txt")]) == 2


def test_subprocess_exit_status(bad: Path) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "woz_app.cli", "check", str(bad)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 1
    assert ":10 <Zero>" in proc.stderr


def test_behaviour_with_real_bvh_clip(
    tmp_path: Path, testdata: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    shutil.copy(testdata / "bvh" / "cmu_12_01_walk.bvh", tmp_path)
    path = tmp_path / "walk.xml"
    path.write_text(
        '<Behaviour version="1">\n  <Loop name="main"><Keyframes src="cmu_12_01_walk.bvh"/>'
        "</Loop>\n</Behaviour>\n"
    )
    assert main(["check", str(path)]) == 0
    assert capsys.readouterr().out.startswith(f"OK {path}: 1 definition, inputs: none")
    path.write_text(path.read_text().replace(".bvh", ".bvhx"))
    assert main(["check", str(path)]) == 1
    assert "no clip loader" in capsys.readouterr().err


def test_bundled_character_behaviour(capsys: pytest.CaptureFixture[str]) -> None:
    folder = Path(__file__).resolve().parents[2] / "characters" / "ada"
    if not (folder / "behaviour.xml").is_file():
        pytest.fail("bundled character not built")
    assert main(["check", str(folder)]) == 0
    assert f"OK {folder / 'behaviour.xml'}:" in capsys.readouterr().out


def test_clip_files_are_checked(
    tmp_path: Path, testdata: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bvh = testdata / "bvh" / "bvh_test2.bvh"
    assert main(["check", str(bvh)]) == 0
    assert capsys.readouterr().out == f"OK {bvh}: clip 'bvh_test2', {60 * 0.008333:g} s\n"
    bad = tmp_path / "bad.bvh"
    bad.write_text(bvh.read_text().replace("Frames: 61", "Frames: 62"))
    assert main(["check", str(bad)]) == 1
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.startswith(f"{bad}:")
    assert "truncated" in captured.err and len(captured.err.strip().splitlines()) == 1


def test_a_malformed_limits_variable_is_one_line(
    good: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("WOZ_APP_LIMITS", "max_xml_depht=3")
    assert main(["check", str(good)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("woz-app check: WOZ_APP_LIMITS: unknown limit")


def test_the_limits_variable_applies(
    good: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("WOZ_APP_LIMITS", "max_xml_elements=5")
    assert main(["check", str(good)]) == 1
    assert "max_xml_elements=5" in capsys.readouterr().err
