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
    bvh = (testdata / "bvh" / "cmu_12_01_walk.bvh").resolve()
    glb = (testdata / "gltf" / "RiggedFigure.glb").resolve()
    vrma = (testdata / "vrm" / "vrma" / "nop.vrma").resolve()
    (folder / "behaviour.xml").write_text(
        '<Behaviour version="1">\n'
        f'  <Keyframes name="walk" src="{bvh}"/>\n'
        f'  <Keyframes name="figure" src="{glb}#animation_0"/>\n'
        f'  <Keyframes name="nop" src="{vrma}"/>\n'
        '  <Add name="main"><Loop><Use name="walk"/></Loop><Use name="figure"/>'
        '<Use name="nop"/></Add>\n'
        "</Behaviour>\n"
    )
    assert main(["check", str(folder)]) == 0
    out = capsys.readouterr().out
    assert f"OK {folder / 'behaviour.xml'}: 4 definitions" in out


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
