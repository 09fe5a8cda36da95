"""``woz-app check DIR`` on a character whose behaviour plays BVH, glTF and VRMA clips."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from woz_app.cli import main

ADA = Path(__file__).resolve().parents[2] / "characters" / "ada"


def test_a_character_behaviour_with_bvh_gltf_and_vrma_clips_checks(
    tmp_path: Path, testdata: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    if not (ADA / "character.toml").is_file():
        pytest.fail("bundled character not built")
    folder = tmp_path / "ada"
    shutil.copytree(ADA, folder)
    clips = folder / "clips"
    shutil.copy(testdata / "bvh" / "cmu_12_01_walk.bvh", clips)
    shutil.copy(testdata / "gltf" / "RiggedFigure.glb", clips)
    shutil.copy(testdata / "vrm" / "vrma" / "nop.vrma", clips)
    (folder / "behaviour.xml").write_text(
        '<Behaviour version="1">\n'
        '  <Keyframes name="walk" src="clips/cmu_12_01_walk.bvh"/>\n'
        '  <Keyframes name="figure" src="clips/RiggedFigure.glb#animation_0"/>\n'
        '  <Keyframes name="nop" src="./clips/nop.vrma"/>\n'
        '  <Add name="main"><Loop><Use name="walk"/></Loop><Use name="figure"/>'
        '<Use name="nop"/></Add>\n'
        "</Behaviour>\n"
    )
    assert main(["check", str(folder)]) == 0
    out = capsys.readouterr().out
    assert f"OK {folder / 'behaviour.xml'}: 4 definitions" in out


@pytest.mark.parametrize("kind", ["absolute", "parent", "symlink"])
def test_a_clip_outside_the_character_folder_is_refused_by_default(
    tmp_path: Path,
    testdata: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    kind: str,
) -> None:
    if not (ADA / "character.toml").is_file():
        pytest.fail("bundled character not built")
    folder = tmp_path / "ada"
    shutil.copytree(ADA, folder)
    outside = tmp_path / "walk.bvh"
    shutil.copy(testdata / "bvh" / "cmu_12_01_walk.bvh", outside)
    src = {"absolute": str(outside), "parent": "../walk.bvh", "symlink": "clips/link.bvh"}[kind]
    (folder / "clips" / "link.bvh").symlink_to(outside)
    (folder / "behaviour.xml").write_text(
        f'<Behaviour version="1">\n  <Keyframes name="main" src="{src}"/>\n</Behaviour>\n'
    )
    monkeypatch.delenv("WOZ_APP_LIMITS", raising=False)
    assert main(["check", str(folder)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert err[0].startswith(f"{folder / 'behaviour.xml'}:2 <Keyframes> attribute 'src': ")
    assert "outside the behaviour's folder" in err[0]
    assert "allow_outside_files=1" in err[0]
    monkeypatch.setenv("WOZ_APP_LIMITS", "allow_outside_files=1")
    assert main(["check", str(folder)]) == 0
    assert f"OK {folder / 'behaviour.xml'}: 1 definition" in capsys.readouterr().out


def test_a_missing_clip_file_in_a_character_behaviour_fails(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    if not (ADA / "character.toml").is_file():
        pytest.fail("bundled character not built")
    folder = tmp_path / "ada"
    shutil.copytree(ADA, folder)
    (folder / "behaviour.xml").write_text(
        '<Behaviour version="1"><Keyframes name="main" src="clips/missing.bvh"/></Behaviour>\n'
    )
    assert main(["check", str(folder)]) == 1
    assert "missing.bvh" in capsys.readouterr().err
