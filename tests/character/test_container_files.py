"""Container plumbing (accessors, URIs, errors), ``character.toml`` and ``woz-app inspect``."""

from __future__ import annotations

import base64
import json
import shutil
import struct
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tests.paths import TESTDATA
from woz_app import cli
from woz_app.character.character_file import load_character
from woz_app.character.container import GltfDocument
from woz_app.character.errors import CharacterError, CharacterFileError


def _triangle(tmp: Path, **extra: Any) -> Path:
    """A one-triangle .gltf with an embedded buffer; ``extra`` overrides top-level keys."""
    pos = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32).tobytes()
    joints = np.array([[0, 0, 0, 0]] * 3, np.uint8).tobytes()
    weights = np.array([[255, 0, 0, 0]] * 3, np.uint8).tobytes()
    blob = pos + joints + weights
    doc: dict[str, Any] = {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0, 1]}],
        "nodes": [{"mesh": 0, "skin": 0}, {"name": "root", "translation": [0, 2, 0]}],
        "skins": [{"joints": [1]}],
        "meshes": [
            {"primitives": [{"attributes": {"POSITION": 0, "JOINTS_0": 1, "WEIGHTS_0": 2}}]}
        ],
        "buffers": [
            {
                "byteLength": len(blob),
                "uri": "data:application/octet-stream;base64," + base64.b64encode(blob).decode(),
            }
        ],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 36},
            {"buffer": 0, "byteOffset": 36, "byteLength": 12},
            {"buffer": 0, "byteOffset": 48, "byteLength": 12},
        ],
        "accessors": [
            {
                "bufferView": 0,
                "componentType": 5126,
                "count": 3,
                "type": "VEC3",
                "min": [0, 0, 0],
                "max": [1, 1, 0],
            },
            {"bufferView": 1, "componentType": 5121, "count": 3, "type": "VEC4"},
            {
                "bufferView": 2,
                "componentType": 5121,
                "normalized": True,
                "count": 3,
                "type": "VEC4",
            },
        ],
    }
    doc.update(extra)
    path = tmp / "tri.gltf"
    path.write_text(json.dumps(doc))
    return path


def test_embedded_triangle_skins_and_normalises(tmp_path: Path) -> None:
    char = load_character(_triangle(tmp_path))
    prim = char.meshes[0].primitives[0]
    np.testing.assert_allclose(prim.weights[:, 0], 1.0)
    from woz_app.character.summary import summarise

    # skinned to "root" (translation y=2) with identity IBM: everything moves up by 2
    assert summarise(char)["bounds"] == [[0.0, 2.0, 0.0], [1.0, 3.0, 0.0]]
    assert summarise(char)["joints"] == ["root"]


@pytest.mark.parametrize(
    ("change", "error", "pattern"),
    [
        (
            {"extensionsRequired": ["KHR_draco_mesh_compression"]},
            CharacterError,
            "requires unsupported glTF extension",
        ),
        ({"asset": {"version": "1.0"}}, CharacterError, "only glTF 2.x"),
        (
            {"nodes": [{"mesh": 0, "skin": 0, "children": [7]}, {}]},
            CharacterError,
            r"nodes\[0\].children refers to node 7",
        ),
        ({"skins": [{"joints": [5]}]}, CharacterError, r"skins\[0\].joints refers to node 5"),
        (
            {"buffers": [{"byteLength": 60, "uri": "missing.bin"}]},
            CharacterFileError,
            "missing.bin",
        ),
        (
            {"meshes": [{"primitives": [{"attributes": {"POSITION": 9}}]}]},
            CharacterError,
            r"accessors\[9\]",
        ),
    ],
)
def test_broken_gltf_gives_clear_errors(
    tmp_path: Path, change: dict[str, Any], error: type[Exception], pattern: str
) -> None:
    with pytest.raises(error, match=pattern):
        load_character(_triangle(tmp_path, **change))


def test_glb_truncated_and_not_gltf(tmp_path: Path) -> None:
    bad = tmp_path / "bad.glb"
    bad.write_bytes(struct.pack("<III", 0x46546C67, 2, 1000) + b"\0" * 20)
    with pytest.raises(CharacterError, match="GLB header says 1000 bytes"):
        GltfDocument(bad)
    junk = tmp_path / "junk.gltf"
    junk.write_bytes(b"\x80\x81 not json")
    with pytest.raises(CharacterError, match="not a glTF file"):
        GltfDocument(junk)


def test_sparse_accessor_matches_the_sample() -> None:
    path = TESTDATA / "gltf" / "SimpleSparseAccessor.gltf"
    if not path.is_file():
        pytest.fail("test data missing from tests/data")
    doc = GltfDocument(path)
    acc = doc.json["accessors"]
    sparse_i = next(i for i, a in enumerate(acc) if "sparse" in a)
    values = doc.accessor(sparse_i, "test")
    # the sample's sparse part lifts vertices 8, 10 and 12 of the top row (y = 1) to 2, 3, 4
    np.testing.assert_allclose(values[7:, 1], [1, 2, 1, 3, 1, 4, 1])
    np.testing.assert_allclose(values[:7, 1], 0.0)


def test_character_toml_schema_and_errors(tmp_path: Path) -> None:
    model = _triangle(tmp_path)
    (tmp_path / "character.toml").write_text(
        f'model = "{model.name}"\nname = "Tri"\nbehaviour = "behaviour.xml"\n'
        '[humanoid]\nhips = "root"\n[visemes]\naa = "aa"\nPP = { mouth_closed = 0.8 }\n'
        '[gaze]\nhead = "hips"\n[clips]\nwave = "clips/wave.bvh"\n'
    )
    char = load_character(tmp_path)
    assert char.name == "Tri"
    assert char.humanoid == {"hips": "root"}
    assert char.settings["visemes"] == {"aa": {"aa": 1.0}, "PP": {"mouth_closed": 0.8}}
    assert char.settings["clips"]["wave"] == str(tmp_path / "clips" / "wave.bvh")
    (tmp_path / "character.toml").write_text(f'model = "{model.name}"\n[visemes]\nXX = "aa"\n')
    with pytest.raises(CharacterError, match=r"visemes.XX: not an Oculus viseme"):
        load_character(tmp_path)
    (tmp_path / "character.toml").write_text(f'model = "{model.name}"\n[humanoid]\nhips = "no"\n')
    with pytest.raises(CharacterError, match=r"humanoid.hips: no joint named 'no'"):
        load_character(tmp_path)
    (tmp_path / "character.toml").write_text('name = "x"\n')
    with pytest.raises(CharacterError, match="model: required"):
        load_character(tmp_path)


def test_inspect_json_contract(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = TESTDATA / "gltf" / "RiggedSimple.glb"
    if not path.is_file():
        pytest.fail("test data missing from tests/data")
    assert cli.main(["inspect", str(path), "--json", "--clip", "animation_0", "--time", "1"]) == 0
    data = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    contract = {"joints", "humanoid", "morphs", "clips", "vertices", "bounds"}  # DESIGN §4
    assert set(data) == contract | {"units", "humanoid_source"}  # extended compatibly
    assert data["joints"] == ["Bone", "Bone.001"]
    assert data["vertices"] == 160
    assert len(data["bounds"]) == 2 and len(data["bounds"][0]) == 3
    assert data["clips"]["animation_0"] == pytest.approx(2.0833, abs=1e-3)


def test_inspect_bvh_and_errors(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    bvh = TESTDATA / "bvh" / "test_freebvh.bvh"
    if not bvh.is_file():
        pytest.fail("test data missing from tests/data")
    assert cli.main(["inspect", str(bvh), "--json"]) == 0
    data = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert data["vertices"] == 0 and data["bounds"] is None
    assert data["humanoid"]["hips"] == "mixamorig:Hips"
    assert cli.main(["inspect", str(tmp_path / "nope.glb"), "--json"]) == 1
    err = capsys.readouterr().err
    assert "no such file" in err and "Traceback" not in err
    broken = TESTDATA / "vrm" / "negative" / "broken_human_bone.vrm"
    assert cli.main(["inspect", str(broken)]) == 1
    assert "12345" in capsys.readouterr().err


def test_inspect_character_dir_with_listed_clips(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    model = TESTDATA / "vrm" / "vrm0" / "custom_normal.vrm"
    bvh = TESTDATA / "bvh" / "test_freebvh.bvh"
    if not (model.is_file() and bvh.is_file()):
        pytest.fail("test data missing from tests/data")
    shutil.copy(model, tmp_path / model.name)  # a character's files stay in its folder
    shutil.copy(bvh, tmp_path / bvh.name)
    (tmp_path / "character.toml").write_text(
        f'model = "{model.name}"\n[clips]\nmix = "{bvh.name}"\n'
    )
    assert cli.main(["inspect", str(tmp_path), "--json"]) == 0
    rest = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert rest["clips"]["mix"] == pytest.approx(68 / 30.0, abs=1e-3)  # 69 frames at 30 fps
    assert cli.main(["inspect", str(tmp_path), "--json", "--clip", "mix", "--time", "1"]) == 0
    moved = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert moved["vertices"] == rest["vertices"]
    assert not np.allclose(moved["bounds"], rest["bounds"], atol=1e-3)
    assert cli.main(["inspect", str(tmp_path), "--clip", "nope"]) == 1
    assert "no clip named 'nope'" in capsys.readouterr().err


def test_facing_minus_z_turns_a_plain_gltf(tmp_path: Path) -> None:
    model = _triangle(tmp_path)
    (tmp_path / "character.toml").write_text(f'model = "{model.name}"\nfacing = "-z"\n')
    char = load_character(tmp_path)
    np.testing.assert_allclose(char.skeleton.root_matrix, np.diag([-1.0, 1.0, -1.0, 1.0]))
    from woz_app.character.summary import summarise

    # inspect bounds stay in the file's own space
    assert summarise(char)["bounds"] == [[0.0, 2.0, 0.0], [1.0, 3.0, 0.0]]
    (tmp_path / "character.toml").write_text(f'model = "{model.name}"\nfacing = "up"\n')
    with pytest.raises(CharacterError, match="facing"):
        load_character(tmp_path)


@pytest.mark.parametrize(
    ("text", "expected"),
    [("", "relaxed"), ('stance = "relaxed"\n', "relaxed"), ('stance = "rest"\n', "rest")],
)
def test_stance_key(tmp_path: Path, text: str, expected: str) -> None:
    model = _triangle(tmp_path)
    (tmp_path / "character.toml").write_text(f'model = "{model.name}"\n{text}')
    assert load_character(tmp_path).settings["stance"] == expected


@pytest.mark.parametrize("bad", ['"Relaxed"', '"t-pose"', "1", "true"])
def test_stance_key_refuses_other_values(tmp_path: Path, bad: str) -> None:
    model = _triangle(tmp_path)
    (tmp_path / "character.toml").write_text(f'model = "{model.name}"\nstance = {bad}\n')
    with pytest.raises(CharacterError, match=r"character\.toml.*stance.*\"relaxed\" or \"rest\""):
        load_character(tmp_path)
