"""VRM 1.0 / 0.x specifics on the real test files, and the broken files."""

from __future__ import annotations

import json
import struct
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tests.paths import TESTDATA
from woz_app.character.character_file import load_character
from woz_app.character.deform import Deformer
from woz_app.character.errors import CharacterError
from woz_app.motion.names import EXPRESSION_PRESETS, HUMANOID_BONES, REQUIRED_HUMANOID_BONES
from woz_app.motion.pose import Pose

VRM = TESTDATA / "vrm"


def _file(rel: str) -> Path:
    path = VRM / rel
    if not path.is_file():
        pytest.fail("test data missing from tests/data")
    return path


def _json(path: Path) -> dict[str, Any]:
    raw = path.read_bytes()
    length = struct.unpack_from("<I", raw, 12)[0]
    return json.loads(raw[20 : 20 + length])


def test_expression_migration_has_18_presets_and_6_custom() -> None:
    char = load_character(_file("vrm1/expression_migration.vrm"))
    presets = [e.name for e in char.expressions.values() if e.preset]
    custom = [e.name for e in char.expressions.values() if not e.preset]
    assert sorted(presets) == sorted(EXPRESSION_PRESETS)
    assert len(custom) == 6
    assert char.format == "vrm1"
    assert set(char.humanoid) == REQUIRED_HUMANOID_BONES
    # binds resolve against the raw file: node → mesh, index, weight
    raw = _json(_file("vrm1/expression_migration.vrm"))["extensions"]["VRMC_vrm"]["expressions"]
    for group in ("preset", "custom"):
        for name, spec in raw[group].items():
            binds = spec.get("morphTargetBinds", [])
            expected = [(b["node"], b["index"], b["weight"]) for b in binds]
            got = [
                (char.meshes[b.mesh].node, b.index, round(b.weight, 6))
                for b in char.expressions[name].binds
            ]
            assert got == [(n, i, round(w, 6)) for n, i, w in expected], name
            assert char.expressions[name].is_binary == spec.get("isBinary", False)
            assert char.expressions[name].override_blink.value == spec.get("overrideBlink", "none")


def test_vrm1_basic_armature_maps_53_bones_with_lookat_bone() -> None:
    path = _file("vrm1/basic_armature_vrm1.vrm")
    char = load_character(path)
    raw = _json(path)["extensions"]["VRMC_vrm"]["humanoid"]["humanBones"]
    assert len(char.humanoid) == 53
    nodes = _json(path)["nodes"]
    assert char.humanoid == {b: nodes[v["node"]]["name"] for b, v in raw.items()}
    assert "leftThumbMetacarpal" in char.humanoid
    assert char.look_at is not None and char.look_at.type == "bone"
    assert len(char.skeleton.joints) == 54


def test_vrm0_thumbs_are_renamed_and_facing_is_turned() -> None:
    path = _file("vrm0/basic_armature.vrm")
    char = load_character(path)
    assert char.format == "vrm0"
    assert len(char.humanoid) == 53
    raw = {b["bone"]: b["node"] for b in _json(path)["extensions"]["VRM"]["humanoid"]["humanBones"]}
    names = char.skeleton.names
    assert char.humanoid["leftThumbMetacarpal"] == names[raw["leftThumbProximal"]]
    assert char.humanoid["leftThumbProximal"] == names[raw["leftThumbIntermediate"]]
    assert char.humanoid["leftThumbDistal"] == names[raw["leftThumbDistal"]]
    assert char.humanoid["rightThumbMetacarpal"] == names[raw["rightThumbProximal"]]
    assert all(b in HUMANOID_BONES for b in char.humanoid)
    # 0.x faces −Z: the skeleton's root matrix turns it 180° about +Y
    np.testing.assert_allclose(char.skeleton.root_matrix, np.diag([-1.0, 1.0, -1.0, 1.0]))
    # in character space (facing +Z, +Y up) the character's left hand is at +X
    left = char.skeleton.rest_global[char.skeleton.index[char.humanoid["leftHand"]], 0, 3]
    assert left > 0.0


def test_vrm0_weights_scaled_and_presets_mapped() -> None:
    path = _file("vrm0/simple_morph.vrm")
    char = load_character(path)
    groups = _json(path)["extensions"]["VRM"]["blendShapeMaster"]["blendShapeGroups"]
    a = next(g for g in groups if g["presetName"] == "a")
    expr = char.expressions["aa"]
    assert [b.weight for b in expr.binds] == pytest.approx([0.01 * b["weight"] for b in a["binds"]])
    assert {"happy", "sad", "relaxed", "blinkLeft", "blinkRight", "lookUp"} <= set(char.expressions)
    assert "surprised" not in char.expressions  # 0.x has no surprised


def test_vrm0_custom_normal_binds_named_targets() -> None:
    char = load_character(_file("vrm0/custom_normal.vrm"))
    assert {"LookRight", "Blink_L"} <= set(char.morph_target_names)
    look = char.expressions["lookRight"]
    assert len(look.binds) == 1
    mesh = char.meshes[look.binds[0].mesh]
    assert mesh.target_names[look.binds[0].index] == "LookRight"


def test_expression_drives_bound_target_and_direct_target_names() -> None:
    char = load_character(_file("vrm0/custom_normal.vrm"))
    d = Deformer(char)
    blink = char.expressions["blinkLeft"].binds[0]
    tid = d.target_ids[(blink.mesh, blink.index)]
    w = d.target_weights(Pose.from_channels(weights={"blinkLeft": 0.4}))
    assert w[tid] == pytest.approx(0.4 * blink.weight)
    w = d.target_weights(Pose.from_channels(weights={"Blink_L": 0.7}))
    assert w[tid] == pytest.approx(0.7)
    rest, _ = d.deform_pose(Pose.neutral())
    rest = rest.copy()
    moved, _ = d.deform_pose(Pose.from_channels(weights={"blinkLeft": 1.0}))
    assert np.abs(moved - rest).max() > 1e-3


@pytest.mark.parametrize(
    ("rel", "pattern"),
    [
        ("negative/broken_human_bone.vrm", r"humanoid bone 'spine' refers to node 12345"),
        (
            "negative/broken_extensions_required.vrm",
            r"requires unsupported glTF extension\(s\) VRMC_materials_hdr_emissiveMultiplier$",
        ),
    ],
)
def test_broken_files_are_rejected_with_clear_messages(rel: str, pattern: str) -> None:
    with pytest.raises(CharacterError, match=pattern):
        load_character(_file(rel))
