"""Hostile MToon parameters: the model still loads and renders, with one warning per field.

The files are the add-on's MToon test models with their material JSON replaced in
a temporary folder; each runs ``woz-app inspect --json`` / ``woz-app render``, all four runs
in one bounded child process (:func:`tests.hostile.bounded.run_batch`).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from tests.character.glb_json import edited_copy
from tests.hostile.bounded import Outcome, run_batch, woz_app_case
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


SOURCES = {"vrm1": ("mtoon1_2_20_61_vrm1.vrm", _v1), "vrm0": ("mtoon1_2_20_61_vrm0.vrm", _v0)}


@pytest.fixture(scope="module")
def batch(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[Outcome, Outcome, Path]]:
    """Inspect and render each model in one bounded child: id → (inspected, rendered, png)."""
    cases, frames = {}, {}
    for name, (source, edit) in SOURCES.items():
        folder = tmp_path_factory.mktemp(name)
        path = edited_copy(ADDON / source, folder / source, edit)
        frames[name] = out = folder / "frame.png"
        cases[f"{name}:inspect"] = woz_app_case("inspect", "--json", str(path))
        cases[f"{name}:render"] = woz_app_case(
            "render", "--character", str(path), "--out", str(out), "--size", "64x48"
        )
    outcomes = run_batch(cases, timeout_s=300.0)
    return {n: (outcomes[f"{n}:inspect"], outcomes[f"{n}:render"], frames[n]) for n in SOURCES}


@pytest.mark.parametrize("name", list(SOURCES))
def test_junk_mtoon_values_load_and_render(batch, name: str) -> None:
    inspected, rendered, out = batch[name]
    assert inspected.returncode == 0, inspected.stderr
    assert json.loads(inspected.stdout)["vertices"] > 0
    warnings = inspected.stderr_lines
    assert "Traceback" not in inspected.stderr
    assert len(warnings) >= 8
    assert all(line.startswith("woz-app inspect: warning: materials[") for line in warnings)
    assert not any("1e999" in line or "'a'" in line for line in warnings)  # never the values
    assert rendered.returncode == 0, rendered.stderr
    assert out.is_file() and out.stat().st_size > 0
