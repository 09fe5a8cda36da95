"""VRMC_node_constraint 1.0 (woz_app.character.node_constraints): reading, order, evaluation.

Synthetic files are copies of Ada (identity rest rotations, so a pose rotation is the local
change) with extra nodes carrying the extension; one case uses basic_armature_vrm1.vrm, whose
rest rotations are not identities, against the specification's pseudocode.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tests.character.glb_json import edited_copy
from woz_app.character.gltf import load_model
from woz_app.character.model import Character
from woz_app.character.node_constraints import (
    AIM_AXES,
    NodeConstraint,
    NodeConstraintStage,
    constraint_order,
    node_constraint_stages,
    read_node_constraints,
)
from woz_app.character.pose_stages import PoseStage, StagedMotion
from woz_app.character.skeleton import LocalTRS
from woz_app.motion.pose import ChannelLayout, Pose
from woz_app.motion.primitives import Procedural

ROOT = Path(__file__).resolve().parents[2]
ADA = ROOT / "characters" / "ada" / "ada.glb"
VRM = ROOT / "tests" / "data" / "vrm"
ARMATURE = VRM / "vrm1" / "basic_armature_vrm1.vrm"


def _q(axis: str, degrees: float | list[float]) -> np.ndarray:
    return np.asarray(Rotation.from_euler(axis, degrees, degrees=True).as_quat(), dtype=float)


def _r(axis: str, degrees: float) -> Rotation:
    return Rotation.from_euler(axis, degrees, degrees=True)


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(abs(abs(float(np.dot(a, b))) - 1.0) < 1e-9)


def _ext(kind: str, source: int, weight: float | None = None, **more: Any) -> dict[str, Any]:
    body: dict[str, Any] = {"source": source, **more}
    if weight is not None:
        body["weight"] = weight
    return {"VRMC_node_constraint": {"specVersion": "1.0", "constraint": {kind: body}}}


def _index(doc: dict[str, Any], name: str) -> int:
    return next(i for i, n in enumerate(doc["nodes"]) if n.get("name") == name)


def _add(
    doc: dict[str, Any],
    name: str,
    parent: str,
    *,
    translation: tuple[float, float, float] = (0.0, 0.0, 0.0),
    rotation: np.ndarray | None = None,
    extensions: dict[str, Any] | None = None,
) -> int:
    node: dict[str, Any] = {"name": name, "translation": list(translation)}
    if rotation is not None:
        node["rotation"] = [float(v) for v in rotation]
    if extensions is not None:
        node["extensions"] = extensions
    doc["nodes"].append(node)
    index = len(doc["nodes"]) - 1
    doc["nodes"][_index(doc, parent)].setdefault("children", []).append(index)
    used = doc.setdefault("extensionsUsed", [])
    if extensions and "VRMC_node_constraint" not in used:
        used.append("VRMC_node_constraint")
    return index


def _ada_with(tmp_path: Path, build: Any, name: str = "c.vrm") -> Character:
    return load_model(edited_copy(ADA, tmp_path / name, build))


def _stage(character: Character) -> NodeConstraintStage:
    (stage,) = node_constraint_stages(character)
    return stage


def _local_after(character: Character, rotations: dict[str, np.ndarray], node: str) -> np.ndarray:
    """The constrained local rotation of ``node`` for a pose, read back through the pose."""
    stage = _stage(character)
    joints, morphs = stage.channels()
    layout = ChannelLayout.standard().extended(joints, morphs)
    pose = Pose.from_channels(rotations=rotations, layout=layout)
    out = stage.apply(pose, 0.0)
    sk = character.skeleton
    direct = stage.local_rotations(pose)[sk.index[node]]
    through_pose: np.ndarray = sk.local_rotations(out)[sk.index[node]]
    assert _same(direct, through_pose)  # the renderer's L·G⁻¹·q·G gives the same rotation
    return through_pose


# --------------------------------------------------------------------------- rotation


ROTATION_TABLE = [
    # (source pose rotation, weight, expected local rotation of the destination)
    (_q("x", 90), 1.0, _q("x", 90)),
    (_q("x", 90), 0.5, _q("x", 45)),
    (_q("x", 90), 0.0, _q("x", 0)),
    (_q("y", -40), 1.0, _q("y", -40)),
    (_q("xyz", [10, 20, 30]), 1.0, _q("xyz", [10, 20, 30])),
]


@pytest.mark.parametrize(("source", "weight", "expected"), ROTATION_TABLE)
def test_rotation_constraint(
    tmp_path: Path, source: np.ndarray, weight: float, expected: np.ndarray
) -> None:
    def build(doc: dict[str, Any]) -> None:
        _add(
            doc,
            "sub_arm",
            "chest",
            extensions=_ext("rotation", _index(doc, "leftUpperArm"), weight),
        )

    character = _ada_with(tmp_path, build)
    (c,) = character.constraints
    assert (c.kind, c.weight) == ("rotation", weight)
    got = _local_after(character, {"leftUpperArm": source}, "sub_arm")
    assert _same(got, expected)


def test_rotation_constraint_with_a_rest_rotation(tmp_path: Path) -> None:
    """Local–Local: ``dstRest · srcDelta`` (the change is applied in the destination's frame)."""
    rest = _q("z", 90)

    def build(doc: dict[str, Any]) -> None:
        _add(doc, "sub", "chest", rotation=rest, extensions=_ext("rotation", _index(doc, "neck")))

    character = _ada_with(tmp_path, build)
    got = _local_after(character, {"neck": _q("x", 30)}, "sub")
    expected = (Rotation.from_quat(rest) * Rotation.from_quat(_q("x", 30))).as_quat()
    assert _same(got, expected)


# --------------------------------------------------------------------------- roll

ROLL_TABLE = [
    # (destination rest, roll axis, source pose rotation, weight, expected local rotation)
    (None, "X", _q("x", 60), 1.0, _q("x", 60)),  # pure twist about the arm: all of it
    (None, "X", _q("x", 60), 0.5, _q("x", 30)),
    (None, "X", _q("x", 60), 0.0, _q("x", 0)),
    (None, "X", _q("y", 40), 1.0, _q("x", 0)),  # pure swing: none of it
    (None, "Y", _q("y", 25), 1.0, _q("y", 25)),
    (None, "Z", _q("x", 60), 1.0, _q("z", 0)),
    # the destination's X is the world's +Y: a turn of the source about +Y is its roll
    (_q("z", 90), "X", _q("y", 50), 1.0, (Rotation.from_quat(_q("z", 90)) * _r("x", 50)).as_quat()),
]


@pytest.mark.parametrize(("rest", "axis", "source", "weight", "expected"), ROLL_TABLE)
def test_roll_constraint(
    tmp_path: Path,
    rest: np.ndarray | None,
    axis: str,
    source: np.ndarray,
    weight: float,
    expected: np.ndarray,
) -> None:
    def build(doc: dict[str, Any]) -> None:
        ext = _ext("roll", _index(doc, "leftLowerArm"), weight, rollAxis=axis)
        _add(doc, "twist", "leftLowerArm", translation=(0.1, 0, 0), rotation=rest, extensions=ext)

    character = _ada_with(tmp_path, build)
    got = _local_after(character, {"leftLowerArm": source}, "twist")
    assert _same(got, expected), (got, expected)


def test_roll_keeps_the_twist_of_a_swung_and_twisted_source(tmp_path: Path) -> None:
    """Source ``Ry(40) · Rx(60)`` (twist about the arm, then a swing): the roll is ``Rx(60)``."""

    def build(doc: dict[str, Any]) -> None:
        ext = _ext("roll", _index(doc, "leftLowerArm"), rollAxis="X")
        _add(doc, "twist", "leftLowerArm", extensions=ext)

    character = _ada_with(tmp_path, build)
    source = Rotation.from_euler("y", 40, degrees=True) * Rotation.from_euler("x", 60, degrees=True)
    got = _local_after(character, {"leftLowerArm": source.as_quat()}, "twist")
    assert _same(got, _q("x", 60))


# --------------------------------------------------------------------------- aim

AIM_TABLE = [
    # (aim axis, destination rest, upper-arm pose rotation, weight, expected local rotation)
    ("PositiveX", None, _q("z", 0), 1.0, _q("z", 0)),  # already aiming at the elbow
    ("PositiveX", None, _q("z", -45), 1.0, _q("z", -45)),  # arm 45° down: the sleeve follows
    ("PositiveX", None, _q("z", -45), 0.5, _q("z", -22.5)),
    ("PositiveX", None, _q("z", -45), 0.0, _q("z", 0)),
    ("PositiveX", None, _q("y", 30), 1.0, _q("y", 30)),
    ("NegativeY", _q("z", 90), _q("z", -45), 1.0, _q("z", 45)),  # its -Y points along +X at rest
]


@pytest.mark.parametrize(("axis", "rest", "arm", "weight", "expected"), AIM_TABLE)
def test_aim_constraint(
    tmp_path: Path,
    axis: str,
    rest: np.ndarray | None,
    arm: np.ndarray,
    weight: float,
    expected: np.ndarray,
) -> None:
    def build(doc: dict[str, Any]) -> None:
        upper = doc["nodes"][_index(doc, "leftUpperArm")]
        lower = doc["nodes"][_index(doc, "leftLowerArm")]
        lower["translation"] = [float(np.linalg.norm(lower["translation"])), 0.0, 0.0]  # on +X
        ext = _ext("aim", _index(doc, "leftLowerArm"), weight, aimAxis=axis)
        # a sleeve node beside the upper arm (a child of the shoulder, at the arm's joint)
        _add(
            doc,
            "sleeve",
            "leftShoulder",
            translation=tuple(upper["translation"]),
            rotation=rest,
            extensions=ext,
        )

    character = _ada_with(tmp_path, build)
    got = _local_after(character, {"leftUpperArm": arm}, "sleeve")
    assert _same(got, expected), (got, expected)
    if weight == 1.0:  # the aim axis points at the elbow
        sk = character.skeleton
        out = _stage(character).local_rotations(Pose.from_channels(rotations={"leftUpperArm": arm}))
        mats = sk.global_matrices(LocalTRS(sk.rest.translations, out, sk.rest.scales))
        to = mats[sk.index["leftLowerArm"], :3, 3] - mats[sk.index["sleeve"], :3, 3]
        along = Rotation.from_quat(mats_rotation(mats[sk.index["sleeve"]])).apply(AIM_AXES[axis])
        np.testing.assert_allclose(along, to / np.linalg.norm(to), atol=1e-9)


def mats_rotation(m: np.ndarray) -> np.ndarray:
    return np.asarray(Rotation.from_matrix(m[:3, :3]).as_quat(), dtype=float)


# --------------------------------------------------------------------------- spec pseudocode


def test_against_the_spec_pseudocode_with_rest_rotations(tmp_path: Path) -> None:
    """basic_armature_vrm1 (non-identity rests): rotation and sibling roll as the spec writes."""

    def build(doc: dict[str, Any]) -> None:
        lower = _index(doc, "lower_arm.L")
        parent = next(i for i, n in enumerate(doc["nodes"]) if lower in n.get("children", []))
        twist_rest = _q("xyz", [10, -20, 35])
        _add(
            doc,
            "roll_twin",
            doc["nodes"][parent]["name"],
            rotation=twist_rest,
            extensions=_ext("roll", lower, 0.7, rollAxis="Y"),
        )
        _add(
            doc,
            "copy_twin",
            doc["nodes"][parent]["name"],
            rotation=_q("x", 15),
            extensions=_ext("rotation", lower, 0.6),
        )

    character = load_model(edited_copy(ARMATURE, tmp_path / "armature.vrm", build))
    sk = character.skeleton
    stage = _stage(character)
    pose = Pose.from_channels(rotations={"leftLowerArm": _q("xyz", [25, 40, -15])})
    local = stage.local_rotations(pose)
    src = sk.index["lower_arm.L"]
    src_rest = Rotation.from_quat(sk.rest.rotations[src])
    src_now = Rotation.from_quat(sk.local_rotations(pose)[src])
    delta = src_rest.inv() * src_now

    def slerp(a: Rotation, b: Rotation, w: float) -> Rotation:
        return a * Rotation.from_rotvec((a.inv() * b).as_rotvec() * w)

    # rotation: slerp(dstRest, dstRest · srcDelta, weight)
    d = sk.index["copy_twin"]
    dst_rest = Rotation.from_quat(sk.rest.rotations[d])
    assert _same(local[d], slerp(dst_rest, dst_rest * delta, 0.6).as_quat())
    # roll (siblings): the spec's pseudocode line by line
    d = sk.index["roll_twin"]
    dst_rest = Rotation.from_quat(sk.rest.rotations[d])
    in_parent = src_rest * delta * src_rest.inv()
    in_dst = dst_rest.inv() * in_parent * dst_rest
    axis = np.array([0.0, 1.0, 0.0])
    to = in_dst.apply(axis)
    cross = np.cross(axis, to)
    from_to = Rotation.from_rotvec(
        cross / np.linalg.norm(cross) * math.acos(np.clip(np.dot(axis, to), -1, 1))
    )
    target = dst_rest * from_to.inv() * in_dst
    assert _same(local[d], slerp(dst_rest, target, 0.7).as_quat())


# --------------------------------------------------------------------------- reading


def test_the_unknown_constraint_export_loads() -> None:
    character = load_model(VRM / "addon" / "blender_2_40_to_2_93_unknown_constraint.vrm")
    assert character.constraints == ()
    assert node_constraint_stages(character) == []


@pytest.mark.parametrize(
    ("extension", "warning"),
    [
        (
            {
                "VRMC_node_constraint": {
                    "specVersion": "1.0",
                    "constraint": {"position": {"source": 0}},
                }
            },
            "unknown constraint type ('position')",
        ),
        (
            {"VRMC_node_constraint": {"specVersion": "1.0", "constraint": {}}},
            "unknown constraint type (none)",
        ),
        ({"VRMC_node_constraint": {"specVersion": "1.0"}}, "constraint is missing"),
        ({"VRMC_node_constraint": 3}, "is not an object"),
        (_ext("rotation", 10_000), "source is not a node index"),
        (_ext("rotation", -1), "source is not a node index"),
        (_ext("roll", 5, rollAxis="W"), "rollAxis is not one of X, Y, Z"),
        (_ext("aim", 5), "aimAxis is not one of PositiveX"),
        (_ext("rotation", 5), None),
        (
            {
                "VRMC_node_constraint": {
                    "specVersion": "1.0",
                    "constraint": {"rotation": {"source": 5, "weight": "1"}},
                }
            },
            "weight is not a number",
        ),
    ],
)
def test_bad_constraints_are_warnings(
    tmp_path: Path, extension: dict[str, Any], warning: str | None
) -> None:
    def build(doc: dict[str, Any]) -> None:
        _add(doc, "extra", "chest", extensions=extension)

    character = _ada_with(tmp_path, build)
    found = [w for w in character.warnings if "VRMC_node_constraint" in w]
    if warning is None:
        assert found == [] and len(character.constraints) == 1
    else:
        assert character.constraints == ()
        assert len(found) == 1 and warning in found[0], found


def test_self_source_weight_clamp_and_version_are_warnings(tmp_path: Path) -> None:
    def build(doc: dict[str, Any]) -> None:
        me = len(doc["nodes"])
        _add(doc, "selfish", "chest", extensions=_ext("rotation", me))
        ext = _ext("rotation", _index(doc, "neck"), 1.5)
        ext["VRMC_node_constraint"]["specVersion"] = "0.9"
        _add(doc, "heavy", "chest", extensions=ext)

    character = _ada_with(tmp_path, build)
    text = "\n".join(character.warnings)
    assert "source is the node itself" in text
    assert "weight 1.5 clamped to [0, 1]" in text
    assert "specVersion is '0.9'" in text
    (c,) = character.constraints
    assert c.weight == 1.0


def test_several_types_in_one_use_the_first(tmp_path: Path) -> None:
    def build(doc: dict[str, Any]) -> None:
        neck = _index(doc, "neck")
        ext = _ext("aim", neck, aimAxis="PositiveY")
        ext["VRMC_node_constraint"]["constraint"]["roll"] = {"source": neck, "rollAxis": "X"}
        _add(doc, "both", "chest", extensions=ext)

    character = _ada_with(tmp_path, build)
    (c,) = character.constraints
    assert c.kind == "roll"
    assert any("several constraints" in w for w in character.warnings)


# --------------------------------------------------------------------------- order


def test_dependency_order_and_chained_evaluation(tmp_path: Path) -> None:
    """C copies B, B copies the neck; C comes first in the file but is evaluated second."""

    def build(doc: dict[str, Any]) -> None:
        b = len(doc["nodes"]) + 1
        _add(doc, "C", "chest", extensions=_ext("rotation", b, 0.5))
        _add(doc, "B", "chest", extensions=_ext("rotation", _index(doc, "neck")))

    character = _ada_with(tmp_path, build)
    names = [character.skeleton.names[c.node] for c in character.constraints]
    assert names == ["B", "C"]
    got = _local_after(character, {"neck": _q("x", 80)}, "C")
    assert _same(got, _q("x", 40))


def test_cycles_are_dropped_with_warnings() -> None:
    warnings: list[str] = []
    constraints = [
        NodeConstraint("rotation", 1, 2),
        NodeConstraint("rotation", 2, 1),
        NodeConstraint("rotation", 3, 2),  # depends on the cycle
        NodeConstraint("rotation", 4, 0),
    ]
    order = constraint_order(constraints, None, warnings)
    assert [c.node for c in order] == [4]
    assert len(warnings) == 3 and all("dependency cycle" in w for w in warnings)


def test_aim_waits_for_constrained_ancestors() -> None:
    # node 2 (aim) hangs below node 1, which a rotation constraint drives: 1 first
    parents = [-1, 0, 1, 0]
    constraints = [NodeConstraint("aim", 2, 3, "PositiveX"), NodeConstraint("rotation", 1, 0)]
    order = constraint_order(constraints, parents, [])
    assert [c.node for c in order] == [1, 2]
    assert [c.node for c in constraint_order(constraints, None, [])] == [2, 1]


def test_read_skips_non_objects() -> None:
    nodes: list[Any] = [{}, "junk", {"extensions": _ext("rotation", 0)}]
    (c,) = read_node_constraints(nodes, [-1, -1, 0], [])
    assert (c.node, c.source, c.kind, c.axis, c.weight) == (2, 0, "rotation", "", 1.0)


# --------------------------------------------------------------------------- stage


def test_humanoid_destination_uses_the_bone_name(tmp_path: Path) -> None:
    def build(doc: dict[str, Any]) -> None:
        upper_chest = doc["nodes"][_index(doc, "upperChest")]
        upper_chest["extensions"] = _ext("rotation", _index(doc, "neck"))

    character = _ada_with(tmp_path, build)
    stage = _stage(character)
    assert stage.channels() == (("upperChest",), ())
    motion = StagedMotion(
        Procedural(lambda t, values: Pose.from_channels(rotations={"neck": _q("y", 20 * t)})),
        [stage],
    )
    for t in (0.0, 1.0, 0.5):
        pose = motion.sample(t)
        assert _same(pose.rotation("upperChest"), _q("y", 20 * t))


def test_no_stage_without_constraints() -> None:
    assert node_constraint_stages(load_model(ADA)) == []
    assert node_constraint_stages(load_model(ROOT / "tests/data/gltf/RiggedFigure.glb")) == []


@pytest.mark.parametrize(
    ("scaled", "scale"),
    [
        (None, None),
        ("hips", [2.0, 2.0, 2.0]),  # a uniform scale on the chain
        ("leftUpperArm", [1.0, 1.5, 0.5]),  # non-uniform on the source's chain: matrices
    ],
)
@pytest.mark.parametrize(
    "arm",
    [_q("z", -50), _q("xyz", [20, -35, -60]), _q("y", 80)],
)
def test_aim_points_at_the_source(
    tmp_path: Path, scaled: str | None, scale: list[float] | None, arm: np.ndarray
) -> None:
    def build(doc: dict[str, Any]) -> None:
        if scaled is not None:
            doc["nodes"][_index(doc, scaled)]["scale"] = scale
        ext = _ext("aim", _index(doc, "leftLowerArm"), aimAxis="PositiveX")
        _add(doc, "sleeve", "leftShoulder", translation=(0.1, 0.02, 0.0), extensions=ext)

    character = _ada_with(tmp_path, build)
    sk = character.skeleton
    pose = Pose.from_channels(rotations={"leftUpperArm": arm, "leftLowerArm": _q("x", 40)})
    out = _stage(character).local_rotations(pose)
    mats = sk.global_matrices(LocalTRS(sk.rest.translations, out, sk.rest.scales))
    to = mats[sk.index["leftLowerArm"], :3, 3] - mats[sk.index["sleeve"], :3, 3]
    along = Rotation.from_quat(mats_rotation(mats[sk.index["sleeve"]])).apply([1.0, 0.0, 0.0])
    np.testing.assert_allclose(along, to / np.linalg.norm(to), atol=1e-9)


def test_constraints_see_the_pose_after_vrm_look_at(tmp_path: Path) -> None:
    """The secondary order lookAt → constraints: a copy of Ada's left eye (lookAt set to
    90° → 10°) turns 5° for a 45° gaze, not 45°."""
    from woz_app.character.character_stages import apply_stages
    from woz_app.character.vrm_look_at import eye_angles, vrm_look_at_stages
    from woz_app.motion.lookat import yaw_pitch_quat

    def build(doc: dict[str, Any]) -> None:
        _add(doc, "eye_copy", "head", extensions=_ext("rotation", _index(doc, "leftEye")))
        look_at = doc["extensions"]["VRMC_vrm"]["lookAt"]
        for key in ("Inner", "Outer"):
            look_at[f"rangeMapHorizontal{key}"] = {"inputMaxValue": 90.0, "outputScale": 10.0}
        for key in ("Down", "Up"):
            look_at[f"rangeMapVertical{key}"] = {"inputMaxValue": 90.0, "outputScale": 10.0}

    character = _ada_with(tmp_path, build)
    stages: list[PoseStage] = [*vrm_look_at_stages(character), *node_constraint_stages(character)]
    assert [s.name for s in stages] == ["VRM lookAt", "node constraints"]
    eye = yaw_pitch_quat(math.radians(45.0), 0.0)
    pose = apply_stages(Pose.from_channels(rotations={"leftEye": eye}), 0.0, stages)
    assert eye_angles(pose.rotation("eye_copy")) == pytest.approx((5.0, 0.0), abs=1e-9)
