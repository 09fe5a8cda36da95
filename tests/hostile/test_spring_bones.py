"""Hostile VRM spring bone sections: bounded work, one warning instead of a failed load.

Files are copies of the real VRM test files (and Ada) with chains added in ``tmp_path``.  The
long-chain case runs in a child process under :mod:`tests.hostile.bounded` (memory cap and a
timeout): a quadratic regression in reading or simulating a deep chain fails the test instead
of hanging it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from tests.character.glb_json import edited_copy
from tests.hostile.bounded import run_python
from woz_app.character.gltf import load_model
from woz_app.character.spring_bones import SpringBones
from woz_app.character.spring_stage import spring_bone_stages
from woz_app.limits import Limits, use_limits

ADA = Path(__file__).resolve().parents[2] / "characters" / "ada" / "ada.glb"


def _long_spring(doc: dict[str, Any], length: int) -> None:
    """A chain of ``length`` 1 mm nodes below the head, all one VRM 1.0 spring."""
    nodes = doc["nodes"]
    head = doc["extensions"]["VRMC_vrm"]["humanoid"]["humanBones"]["head"]["node"]
    parent = head
    joints = []
    for k in range(length):
        index = len(nodes)
        nodes.append({"name": f"strand{k}", "translation": [0.001, 0.0, 0.0]})
        nodes[parent].setdefault("children", []).append(index)
        joints.append({"node": index, "gravityPower": 1.0, "stiffness": 0.1})
        parent = index
    doc["extensions"]["VRMC_springBone"] = {
        "specVersion": "1.0",
        "colliders": [{"node": head, "shape": {"sphere": {"radius": 0.1}}}],
        "colliderGroups": [{"colliders": [0]}],
        "springs": [{"joints": joints, "colliderGroups": [0]}],
    }


@pytest.mark.slow
def test_a_long_spring_loads_and_simulates_bounded(tmp_path: Path) -> None:
    path = edited_copy(ADA, tmp_path / "long.vrm", lambda doc: _long_spring(doc, 1500))
    code = (
        "import numpy as np\n"
        "from woz_app.character.gltf import load_model\n"
        "from woz_app.character.spring_stage import spring_bone_stages\n"
        "from woz_app.motion.pose import Pose, ChannelLayout\n"
        f"c = load_model({str(path)!r})\n"
        "(stage,) = spring_bone_stages(c)\n"
        "layout = ChannelLayout.standard().extended(stage.channels()[0])\n"
        "for i in range(20):\n"
        "    pose = stage.apply(Pose.empty(layout), i / 30)\n"
        "print(c.spring_bones.n_joints, bool(np.all(np.isfinite(pose.rotations))))\n"
    )
    outcome = run_python(code, timeout_s=90.0)
    assert outcome.returncode == 0, outcome.stderr[-2000:]
    assert outcome.stdout.split() == ["1499", "True"]


def test_over_the_limit_no_springs_and_a_warning(tmp_path: Path) -> None:
    path = edited_copy(ADA, tmp_path / "many.vrm", lambda doc: _long_spring(doc, 60))
    with use_limits(Limits(max_spring_joints=50)):
        character = load_model(path)
    assert character.spring_bones == SpringBones()
    assert spring_bone_stages(character) == []
    (line,) = [w for w in character.warnings if "max_spring_joints" in w]
    assert line.startswith("spring bones ignored: ")
    assert "WOZ_APP_LIMITS=max_spring_joints=" in line
    with use_limits(Limits(max_spring_joints=70)):
        assert load_model(path).spring_bones.n_joints == 59


@pytest.mark.parametrize(
    "section",
    [
        "a string",
        {"springs": [{"joints": [{"node": 10**30}]}]},
        {"springs": [{"joints": [{"node": 0, "hitRadius": 1e300}]}]},
        {"colliders": [{"node": 0, "shape": {"capsule": {"tail": [0, 0, "1"]}}}]},
        {"springs": [{"joints": [[]] * 3}]},
        {"colliderGroups": [{"colliders": [-1]}]},
    ],
    ids=["string", "huge index", "infinite radius", "string tail", "joint not object", "neg idx"],
)
def test_malformed_sections_never_fail_the_load(tmp_path: Path, section: Any) -> None:
    def edit(doc: dict[str, Any]) -> None:
        doc["extensions"]["VRMC_springBone"] = section

    character = load_model(edited_copy(ADA, tmp_path / "bad.vrm", edit))
    assert character.spring_bones == SpringBones()
    assert sum(w.startswith("spring bones ignored: ") for w in character.warnings) == 1
