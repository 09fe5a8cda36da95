"""Clear refusals (issue 12): a missing character, a motion given as a character, and
``woz-app check`` on a character folder (its ``character.toml`` keys, the behaviour its
``behaviour`` key names, and the joints and morphs that behaviour names).

Every case runs through :func:`woz_app.cli.main` and checks what a user sees: exit status 1,
one stderr line per problem naming the file (and line and element), no traceback.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from woz_app.cli import main

REPO = Path(__file__).resolve().parents[2]
ADA = REPO / "characters" / "ada"
MOTION_HINT = "play it on a character with [clips] in character.toml"


def _refused(capsys: pytest.CaptureFixture[str], args: list[str]) -> str:
    """Run ``woz-app ARGS``; assert exit 1 with one stderr line and no traceback; return it."""
    assert main(args) == 1
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


@pytest.mark.parametrize("args", [["--character"], ["desk", "--character"]])
def test_a_missing_character_is_refused_before_the_desk_starts(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, args: list[str]
) -> None:
    missing = tmp_path / "nonexistent.glb"
    line = _refused(capsys, [*args, str(missing)])
    assert line == f"woz-app desk: {missing}: no such character file or folder"


def test_the_desk_loader_says_how_to_get_the_bundled_character(tmp_path: Path) -> None:
    pytest.importorskip("pyrender")
    from woz_app.app import load_desk_character

    messages: list[str] = []
    character, _ = load_desk_character(tmp_path / "nope.glb", messages.append)
    assert character is None and len(messages) == 1
    assert "cannot be loaded" in messages[0] and "stand-in" in messages[0]
    assert "start woz-app without --character for the bundled character Ada" in messages[0]


MOTIONS = [
    ("walk.bvh", "a BVH file", 'walk = "walk.bvh"'),
    ("wave.clip.json", "a woz clip file", 'wave = "wave.clip.json"'),
    ("nop.vrma", "a VRMA file", 'nop = "nop.vrma"'),
]


@pytest.mark.parametrize(("name", "kind", "example"), MOTIONS)
@pytest.mark.parametrize("command", ["desk", "render"])
def test_a_motion_given_as_the_character_is_refused(
    capsys: pytest.CaptureFixture[str],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    command: str,
    name: str,
    kind: str,
    example: str,
) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / name).write_text("not read: the name alone says it is a motion")
    out = ["--out", str(tmp_path / "frame.png")] if command == "render" else []
    line = _refused(capsys, [command, "--character", name, *out])
    assert line == (
        f"woz-app {command}: {name}: {kind} is a motion (a clip), not a character; "
        f"{MOTION_HINT}, e.g. {example} (docs/characters.md)"
    )
    assert not (tmp_path / "frame.png").exists()  # refused, not drawn as the stand-in


def test_a_motion_file_named_as_the_model_is_refused_by_inspect(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, testdata: Path
) -> None:
    shutil.copy(testdata / "bvh" / "bvh_test2.bvh", tmp_path)
    (tmp_path / "character.toml").write_text('model = "bvh_test2.bvh"\n')
    line = _refused(capsys, ["inspect", str(tmp_path)])
    assert line.startswith(f"woz-app inspect: {tmp_path / 'bvh_test2.bvh'}: a BVH file is a motion")
    assert 'e.g. bvh_test2 = "bvh_test2.bvh"' in line
    # the BVH itself is still inspected as a clip (the inspect contract)
    assert main(["inspect", str(tmp_path / "bvh_test2.bvh"), "--json"]) == 0


def test_inspect_refuses_a_clip_json_and_a_vrma_model_but_summarises_a_vrma(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, testdata: Path
) -> None:
    clip = tmp_path / "wave.clip.json"
    clip.write_text("{}")
    line = _refused(capsys, ["inspect", str(clip)])
    assert line.startswith(f"woz-app inspect: {clip}: a woz clip file is a motion (a clip)")
    shutil.copy(testdata / "vrm" / "vrma" / "nop.vrma", tmp_path)
    (tmp_path / "character.toml").write_text('model = "nop.vrma"\n')
    line = _refused(capsys, ["inspect", str(tmp_path)])
    assert line.startswith(f"woz-app inspect: {tmp_path / 'nop.vrma'}: a VRMA file is a motion")
    assert main(["inspect", str(tmp_path / "nop.vrma"), "--json"]) == 0  # the contract's FILE


def _ada_folder(folder: Path, behaviour: str | None = None, toml_edit: str = "") -> Path:
    """Copy the bundled character into ``folder``; optionally replace its behaviour file."""
    if not (ADA / "ada.glb").is_file():
        pytest.fail("bundled character not built")
    folder.mkdir()
    shutil.copy(ADA / "ada.glb", folder)
    shutil.copytree(ADA / "clips", folder / "clips")
    toml = (ADA / "character.toml").read_text()
    (folder / "character.toml").write_text(toml.replace('behaviour = "behaviour.xml"', toml_edit))
    (folder / "behaviour.xml").write_text(
        (ADA / "behaviour.xml").read_text() if behaviour is None else behaviour
    )
    return folder


TYPOS = """<Behaviour version="1">
  <Add name="main">
    <Keyframes><Key t="0" morph="blinkk" value="1"/></Keyframes>
    <Mask joints="head" morphs="happyy">
      <Keyframes><Key t="0" joint="head" euler="0 0 0"/></Keyframes>
    </Mask>
    <Blink morphs="blink"/>
    <Smile morph="grin"/>
  </Add>
</Behaviour>
"""


def test_check_finds_morphs_the_character_lacks_with_suggestions(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    folder = _ada_folder(tmp_path / "c", TYPOS, 'behaviour = "behaviour.xml"')
    assert main(["check", str(folder)]) == 1
    captured = capsys.readouterr()
    file = folder / "behaviour.xml"
    assert captured.err.splitlines() == [
        f"{file}:3 <Key> attribute 'morph': the character has no morph or expression named "
        "'blinkk' (did you mean 'blink'?)",
        f"{file}:4 <Mask> attribute 'morphs': the character has no morph or expression named "
        "'happyy' (did you mean 'happy'?)",
        f"{file}:8 <Smile> attribute 'morph': the character has no morph or expression named "
        "'grin'",
    ]
    assert "OK" not in captured.out


def test_check_finds_joints_the_character_lacks(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, testdata: Path
) -> None:
    shutil.copy(testdata / "gltf" / "RiggedSimple.glb", tmp_path)  # joints Bone, Bone.001
    (tmp_path / "character.toml").write_text(
        'model = "RiggedSimple.glb"\nbehaviour = "b.xml"\n[humanoid]\nleftUpperArm = "Bone"\n'
    )
    (tmp_path / "b.xml").write_text(
        '<Behaviour version="1">\n'
        '  <Mask name="main" joints="leftUpperArm leftLowerArm">\n'
        '    <Keyframes><Key t="0" joint="leftUpperArm" euler="0 0 0"/></Keyframes>\n'
        "  </Mask>\n"
        "</Behaviour>\n"
    )
    line = _refused(capsys, ["check", str(tmp_path)])
    assert line == (
        f"{tmp_path / 'b.xml'}:2 <Mask> attribute 'joints': the character has no joint "
        "(humanoid bone) named 'leftLowerArm' (did you mean 'leftUpperArm'?)"
    )


def test_check_rejects_a_misspelt_character_toml_key(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    folder = _ada_folder(tmp_path / "c", toml_edit='behavior = "behaviour.xml"')
    line = _refused(capsys, ["check", str(folder)])
    assert line == (
        f"{folder / 'character.toml'}: unknown key 'behavior' (did you mean 'behaviour'?)"
    )
    assert _refused(capsys, ["inspect", str(folder)]) == f"woz-app inspect: {line}"


def test_check_checks_the_behaviour_file_character_toml_names(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    folder = _ada_folder(tmp_path / "c", toml_edit='behaviour = "other.xml"')
    (folder / "other.xml").write_text('<Behaviour version="1">\n  <Zero duration="1"/>\n')
    line = _refused(capsys, ["check", str(folder)])
    assert line.startswith(f"{folder / 'other.xml'}:")
    (folder / "other.xml").write_text(
        '<Behaviour version="1"><Zero name="main" duration="1"/></Behaviour>\n'
    )
    assert main(["check", str(folder)]) == 0
    out = capsys.readouterr().out
    assert f"OK {folder / 'other.xml'}: 1 definition" in out
    assert "behaviour.xml" not in out  # the file beside it is not the one the desk runs


def test_check_notes_a_behaviour_xml_that_character_toml_does_not_name(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    folder = _ada_folder(tmp_path / "c")
    assert main(["check", str(folder)]) == 0
    out = capsys.readouterr().out
    assert f"OK {folder / 'behaviour.xml'}:" in out
    assert "no behaviour key, so the desk runs no behaviour" in out


@pytest.mark.parametrize(
    ("value", "message"),
    [
        ("0", "0 is not a positive finite number"),
        ("-2.5", "-2.5 is not a positive finite number"),
        ("inf", "inf is not a positive finite number"),
        ("nan", "nan is not a positive finite number"),
        ('"cm"', "must be a positive number (model units → metres), not a string"),
        ("true", "must be a positive number"),
    ],
)
def test_scale_must_be_a_positive_finite_number(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, value: str, message: str
) -> None:
    folder = _ada_folder(tmp_path / "c", toml_edit=f"scale = {value}")
    line = _refused(capsys, ["check", str(folder)])
    assert line.startswith(f"{folder / 'character.toml'}: scale: {message}")


def test_scale_is_stored_as_a_float(tmp_path: Path) -> None:
    from woz_app.character.character_file import read_character_file

    folder = _ada_folder(tmp_path / "c", toml_edit="scale = 1")
    settings = read_character_file(folder / "character.toml")
    assert settings["scale"] == 1.0 and isinstance(settings["scale"], float)
    assert "scale" not in read_character_file(ADA / "character.toml")  # default: absent
