"""Hostile MToon parameters: the model still loads and renders, with one warning per field.

The files are the add-on's MToon test models with their material JSON replaced in
``tmp_path``; each runs ``woz-app inspect --json`` / ``woz-app render`` in a bounded child
process (:mod:`tests.hostile.bounded`).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from tests.character.glb_json import edited_copy
from tests.hostile.bounded import woz_app
from tests.paths import TESTDATA

ADDON = TESTDATA / "vrm" / "addon"

JUNK: list[Any] = [
    None,
    True,
    "1e999",
    1e308,
    -1e308,
    [],
    [1e308] * 3,
    ["a", "b", "c"],
    {"r": 1},
    list(range(100_000)),
]


def _v1(doc: dict[str, Any]) -> None:
    for i, mat in enumerate(doc["materials"]):
        ext = mat["extensions"]["VRMC_materials_mtoon"]
        for j, key in enumerate(sorted(ext)):
            if key != "specVersion":
                ext[key] = JUNK[(i + j) % len(JUNK)]


def _v0(doc: dict[str, Any]) -> None:
    for i, props in enumerate(doc["extensions"]["VRM"]["materialProperties"]):
        for j, group in enumerate(("floatProperties", "vectorProperties", "textureProperties")):
            values = props.get(group)
            if isinstance(values, dict):
                for k, key in enumerate(sorted(values)):
                    values[key] = JUNK[(i + j + k) % len(JUNK)]
            props[group] = values if i % 2 else JUNK[(i + j) % len(JUNK)]


@pytest.mark.parametrize(
    ("source", "edit"),
    [("mtoon1_2_20_61_vrm1.vrm", _v1), ("mtoon1_2_20_61_vrm0.vrm", _v0)],
    ids=["vrm1", "vrm0"],
)
def test_junk_mtoon_values_load_and_render(tmp_path: Path, source: str, edit) -> None:
    path = edited_copy(ADDON / source, tmp_path / source, edit)
    inspected = woz_app("inspect", "--json", str(path))
    assert inspected.returncode == 0, inspected.stderr
    assert json.loads(inspected.stdout)["vertices"] > 0
    warnings = inspected.stderr_lines
    assert "Traceback" not in inspected.stderr
    assert len(warnings) >= 8
    assert all(line.startswith("woz-app inspect: warning: materials[") for line in warnings)
    assert not any("1e999" in line or "'a'" in line for line in warnings)  # never the values
    out = tmp_path / "frame.png"
    rendered = woz_app("render", "--character", str(path), "--out", str(out), "--size", "64x48")
    assert rendered.returncode == 0, rendered.stderr
    assert out.is_file() and out.stat().st_size > 0
