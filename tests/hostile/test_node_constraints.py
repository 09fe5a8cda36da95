"""Hostile VRMC_node_constraint data: bounded work, warnings instead of failures.

Files are copies of Ada with extra nodes built in ``tmp_path``.  The deep-chain case runs in a
child process under :mod:`tests.hostile.bounded` (memory cap and a timeout), so a quadratic
regression in the dependency order or the stage fails the test instead of hanging it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from tests.character.glb_json import edited_copy
from tests.hostile.bounded import run_python
from woz_app.character.gltf import load_model
from woz_app.character.node_constraints import node_constraint_stages
from woz_app.limits import Limits, use_limits

ADA = Path(__file__).resolve().parents[2] / "characters" / "ada" / "ada.glb"


def _ext(kind: str, source: int, **more: Any) -> dict[str, Any]:
    body = {"source": source, **more}
    return {"VRMC_node_constraint": {"specVersion": "1.0", "constraint": {kind: body}}}


def _chain(doc: dict[str, Any], depth: int, every: int) -> None:
    """Hang a chain of ``depth`` nodes below the hips; every ``every``-th aims at its parent's
    parent and the others copy their parent's rotation (a constraint on every node)."""
    nodes = doc["nodes"]
    parent = next(i for i, n in enumerate(nodes) if n.get("name") == "hips")
    for k in range(depth):
        index = len(nodes)
        if k % every == 0 and k >= 2:
            ext = _ext("aim", index - 2, aimAxis="PositiveY")
        else:
            ext = _ext("rotation", parent)
        nodes.append({"name": f"link{k}", "translation": [0.0, 0.001, 0.0], "extensions": ext})
        nodes[parent].setdefault("children", []).append(index)
        parent = index


@pytest.mark.slow
def test_a_deep_chain_of_constraints_loads_and_applies_bounded(tmp_path: Path) -> None:
    path = edited_copy(ADA, tmp_path / "deep.vrm", lambda doc: _chain(doc, 1000, 3))
    code = (
        "from woz_app.character.gltf import load_model\n"
        "from woz_app.character.node_constraints import node_constraint_stages\n"
        "from woz_app.motion.pose import Pose, ChannelLayout\n"
        f"c = load_model({str(path)!r})\n"
        "(stage,) = node_constraint_stages(c)\n"
        "layout = ChannelLayout.standard().extended(*stage.channels())\n"
        "pose = stage.apply(Pose.from_channels(rotations={'hips': [0, 0.1, 0, 1]},"
        " layout=layout), 0.0)\n"
        "print(len(c.constraints), int(pose.joint_mask.sum()))\n"
    )
    outcome = run_python(code, timeout_s=60.0)
    assert outcome.returncode == 0, outcome.stderr[-2000:]
    assert outcome.stdout.split() == ["1000", "1001"]


def test_over_the_limit_none_and_a_warning(tmp_path: Path) -> None:
    path = edited_copy(ADA, tmp_path / "many.vrm", lambda doc: _chain(doc, 40, 1000))
    with use_limits(Limits(max_node_constraints=39)):
        character = load_model(path)
    assert character.constraints == ()
    assert node_constraint_stages(character) == []
    (line,) = [w for w in character.warnings if "max_node_constraints" in w]
    assert "40 node constraints" in line and "WOZ_APP_LIMITS=max_node_constraints=" in line
    with use_limits(Limits(max_node_constraints=40)):
        assert len(load_model(path).constraints) == 40


@pytest.mark.parametrize(
    "spec",
    [
        {"specVersion": 1.0, "constraint": {"roll": {"source": True, "rollAxis": "X"}}},
        {"specVersion": "1.0", "constraint": {"aim": {"source": 3, "aimAxis": ["PositiveX"]}}},
        {"specVersion": "1.0", "constraint": {"rotation": {"source": 3, "weight": 1e308}}},
        {"specVersion": "1.0", "constraint": {"rotation": {"source": 3.5}}},
        {"specVersion": "1.0", "constraint": {"rotation": []}},
        {"specVersion": "1.0", "constraint": {"x" * 10_000: {}}},
        [],
        None,
    ],
)
def test_malformed_constraints_load_with_a_short_warning(tmp_path: Path, spec: Any) -> None:
    def build(doc: dict[str, Any]) -> None:
        doc["nodes"].append({"name": "odd", "extensions": {"VRMC_node_constraint": spec}})
        doc["nodes"][0].setdefault("children", []).append(len(doc["nodes"]) - 1)

    character = load_model(edited_copy(ADA, tmp_path / "odd.vrm", build))
    lines = [w for w in character.warnings if "VRMC_node_constraint" in w]
    assert lines and all(len(w) < 300 for w in lines), lines
    assert all(c.weight <= 1.0 for c in character.constraints)
