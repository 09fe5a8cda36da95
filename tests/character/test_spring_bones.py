"""VRM spring bones: reading VRMC_springBone / VRM 0.x secondaryAnimation, and the stage.

Reading runs on real VRM files with hair chains added (tests/character/spring_fixtures.py);
the simulation runs on a small rig built in memory: a head with three straight chains of five
joints, 5 cm bones, sticking out horizontally unless a test says otherwise.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.character.spring_fixtures import hair_rig, vrm_with_springs
from tests.paths import TESTDATA
from woz_app.character.gltf import load_model
from woz_app.character.model import Character
from woz_app.character.pose_stages import StagedMotion
from woz_app.character.spring_bones import (
    Collider,
    SpringBones,
    SpringChain,
    SpringJoint,
    parse_vrm0_secondary,
    parse_vrm1_springs,
    read_spring_bones,
)
from woz_app.character.spring_stage import SpringBoneStage, spring_bone_stages
from woz_app.limits import Limits
from woz_app.motion.pose import Pose
from woz_app.motion.primitives import Procedural

VRM1 = TESTDATA / "vrm" / "vrm1" / "basic_armature_vrm1.vrm"
VRM0 = TESTDATA / "vrm" / "vrm0" / "basic_armature.vrm"
MATERIAL = TESTDATA / "vrm" / "addon" / "material.vrm"


# ---------------------------------------------------------------------- helpers
def _layout(stage: SpringBoneStage) -> Any:
    return Pose.empty().layout.extended(stage.channels()[0])


def _pose(stage: SpringBoneStage, x: float = 0.0, y: float = 0.0) -> Pose:
    return Pose.from_channels(root_position=(x, y, 0.0), layout=_layout(stage))


def _run(
    stage: SpringBoneStage,
    times: Sequence[float],
    root_x: Callable[[float], float] = lambda t: 0.0,
) -> list[Pose]:
    return [stage.apply(_pose(stage, root_x(t)), t) for t in times]


def _positions(character: Character, pose: Pose, chain: int, joints: int = 5) -> np.ndarray:
    skel = character.skeleton
    g = skel.pose_globals(pose)
    nodes = [skel.index[f"hair{chain}_{j}"] for j in range(joints + 1)]
    return np.asarray(g[nodes, :3, 3] + pose.root_position)


def _bone_dirs(character: Character, pose: Pose, chain: int = 0) -> np.ndarray:
    p = _positions(character, pose, chain)
    d = np.diff(p, axis=0)
    return np.asarray(d / np.linalg.norm(d, axis=1)[:, None])


def _rotations(stage: SpringBoneStage, pose: Pose) -> np.ndarray:
    return np.array([pose.rotation(n) for n in stage.channels()[0]])


def _angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    c = np.clip(np.sum(a * b, axis=-1), -1.0, 1.0)
    return np.asarray(np.degrees(np.arccos(c)))


def _times(rate: int, seconds: float) -> list[float]:
    return [i / rate for i in range(round(seconds * rate) + 1)]


# ---------------------------------------------------------------------- reading: VRM 1.0
def _v1_section(doc: dict[str, Any], chains: list[list[int]], head: int) -> None:
    doc["extensions"]["VRMC_springBone"] = {
        "specVersion": "1.0",
        "colliders": [
            {"node": head, "shape": {"sphere": {"offset": [0, 0.05, 0], "radius": 0.09}}},
            {
                "node": head,
                "shape": {"capsule": {"offset": [0, 0, 0], "radius": 0.03, "tail": [0, 0.1, 0]}},
            },
        ],
        "colliderGroups": [{"name": "head", "colliders": [0, 1]}],
        "springs": [
            {
                "name": f"hair{c}",
                "joints": [
                    {
                        "node": n,
                        "hitRadius": 0.01,
                        "stiffness": 0.8,
                        "gravityPower": 0.3,
                        "gravityDir": [0, -1, 0],
                        "dragForce": 0.6,
                    }
                    for n in nodes
                ],
                "colliderGroups": [0],
                **({"center": head} if c == 1 else {}),
            }
            for c, nodes in enumerate(chains)
        ],
    }


def test_vrm1_springs_are_read_as_head_tail_pairs(tmp_path: Path) -> None:
    path = vrm_with_springs(VRM1, tmp_path / "hair1.vrm", _v1_section, chains=2, length=4)
    character = load_model(path)
    springs = character.spring_bones
    assert not [w for w in character.warnings if "spring" in w]
    assert [c.name for c in springs.chains] == ["hair0", "hair1"]
    assert springs.n_joints == 6  # 4 nodes per spring: the last is only a tail
    names = character.skeleton.names
    chain = springs.chains[0]
    assert [names[j.node] for j in chain.joints] == ["hair0_0", "hair0_1", "hair0_2"]
    assert [names[j.tail] for j in chain.joints if j.tail is not None] == [
        "hair0_1",
        "hair0_2",
        "hair0_3",
    ]
    assert [j.parent for j in chain.joints] == [-1, 0, 1]
    j = chain.joints[0]
    assert (j.stiffness, j.drag, j.gravity_power, j.gravity_dir, j.hit_radius) == (
        0.8,
        0.6,
        0.3,
        (0.0, -1.0, 0.0),
        0.01,
    )
    assert [c.shape for c in springs.colliders] == ["sphere", "capsule"]
    assert springs.colliders[1].tail == (0.0, 0.1, 0.0)
    assert springs.collider_groups[0].colliders == (0, 1)
    assert springs.chains[0].center is None
    head = character.skeleton.humanoid["head"]
    assert springs.chains[1].center == head
    stage = spring_bone_stages(character)[0]
    assert stage.channels() == (
        tuple(f"hair{c}_{i}" for i in range(3) for c in range(2)),
        (),
    )


def test_vrm1_defaults_of_the_schema() -> None:
    springs = parse_vrm1_springs(
        {"springs": [{"joints": [{"node": 1}, {"node": 2}]}]}, [-1, 0, 1], []
    )
    j = springs.chains[0].joints[0]
    assert (j.stiffness, j.drag, j.gravity_power, j.gravity_dir, j.hit_radius) == (
        1.0,
        0.5,
        0.0,
        (0.0, -1.0, 0.0),
        0.0,
    )


def test_vrm1_skipped_nodes_between_joints_are_allowed() -> None:
    # joints 1 → 3: node 2 between them is skipped (it follows its parent rigidly)
    springs = parse_vrm1_springs(
        {"springs": [{"joints": [{"node": 1}, {"node": 3}, {"node": 4}]}]}, [-1, 0, 1, 2, 3], []
    )
    assert [(j.node, j.tail) for j in springs.chains[0].joints] == [(1, 3), (3, 4)]


def test_vrm1_joint_in_two_springs_cuts_the_later_one() -> None:
    warnings: list[str] = []
    springs = parse_vrm1_springs(
        {
            "springs": [
                {"joints": [{"node": 2}, {"node": 3}]},
                {"joints": [{"node": 0}, {"node": 1}, {"node": 2}, {"node": 3}]},
            ]
        },
        [-1, 0, 1, 2],
        warnings,
    )
    assert [[(j.node, j.tail) for j in c.joints] for c in springs.chains] == [[(2, 3)], [(0, 1)]]
    assert len(warnings) == 1 and "already belongs" in warnings[0]


# ---------------------------------------------------------------------- reading: VRM 0.x
def _v0_section(doc: dict[str, Any], chains: list[list[int]], head: int) -> None:
    doc["extensions"]["VRM"]["secondaryAnimation"] = {
        "boneGroups": [
            {
                "comment": "hair",
                "stiffiness": 0.7,
                "gravityPower": 0.2,
                "gravityDir": {"x": 0.5, "y": -0.5, "z": 0.25},
                "dragForce": 0.3,
                "center": -1,
                "hitRadius": 0.015,
                "bones": [chains[0][0], chains[1][0]],
                "colliderGroups": [0],
            },
            {  # a root under a root already taken: nothing new swings
                "comment": "again",
                "bones": [chains[0][1]],
                "colliderGroups": [],
            },
        ],
        "colliderGroups": [
            {
                "node": head,
                "colliders": [
                    {"offset": {"x": 0.01, "y": 0.02, "z": 0.03}, "radius": 0.08},
                    {"offset": {"x": 0, "y": 0, "z": 0}, "radius": 0.05},
                ],
            }
        ],
    }


def test_vrm0_bone_groups_swing_whole_subtrees(tmp_path: Path) -> None:
    path = vrm_with_springs(VRM0, tmp_path / "hair0.vrm", _v0_section, chains=2, length=4)
    character = load_model(path)
    springs = character.spring_bones
    assert not [w for w in character.warnings if "spring" in w]
    assert len(springs.chains) == 2
    names = character.skeleton.names
    chain = springs.chains[0]
    # every node below the root is a joint; the leaf gets the 7 cm tail (None)
    assert [names[j.node] for j in chain.joints] == [f"hair0_{i}" for i in range(4)]
    assert [j.tail is None for j in chain.joints] == [False, False, False, True]
    assert [j.parent for j in chain.joints] == [-1, 0, 1, 2]
    j = chain.joints[0]
    assert (j.stiffness, j.drag, j.gravity_power, j.hit_radius) == (0.7, 0.3, 0.2, 0.015)
    assert j.gravity_dir == (-0.5, -0.5, 0.25)  # Unity → character space: x negated
    assert springs.colliders[0].offset == (0.01, 0.02, -0.03)  # Unity local → file local
    assert springs.colliders[0].radius == 0.08
    assert springs.chains[0].collider_groups == (0,)
    assert springs.n_joints == 8


def test_vrm0_material_file_has_a_group_without_bones() -> None:
    character = load_model(MATERIAL)
    assert character.spring_bones == SpringBones()
    assert not [w for w in character.warnings if "spring" in w]
    assert spring_bone_stages(character) == []


def test_files_without_springs_have_no_stage() -> None:
    for path in (VRM1, VRM0, TESTDATA / "vrm" / "vrm1" / "expression_migration.vrm"):
        character = load_model(path)
        assert not character.spring_bones
        assert spring_bone_stages(character) == []


# ---------------------------------------------------------------------- hostile input
_N = [-1, 0, 1, 2]  # node parents: 0 → 1 → 2 → 3
_GOOD_JOINTS = [{"node": 1}, {"node": 2}, {"node": 3}]


def _spring(**joint: Any) -> dict[str, Any]:
    return {"springs": [{"joints": [{"node": 1, **joint}, {"node": 2}]}]}


HOSTILE_V1: list[tuple[str, Any, str]] = [
    ("not an object", [1, 2], "is not an object"),
    ("springs not an array", {"springs": {"a": 1}}, "is not an array"),
    ("node out of range", {"springs": [{"joints": [{"node": 9}]}]}, "refers to node 9"),
    ("node a boolean", {"springs": [{"joints": [{"node": True}]}]}, "not a whole number"),
    ("node a string", {"springs": [{"joints": [{"node": "1"}]}]}, "not a whole number"),
    ("negative stiffness", _spring(stiffness=-1), "stiffness is -1"),
    ("drag above 1", _spring(dragForce=1.5), "dragForce is 1.5"),
    ("negative hit radius", _spring(hitRadius=-0.1), "hitRadius is -0.1"),
    ("NaN gravity", _spring(gravityPower=math.nan), "not finite"),
    ("huge gravity", _spring(gravityPower=1e300), "max_coordinate"),
    ("gravityDir of 2", _spring(gravityDir=[0, -1]), "3 numbers"),
    (
        "joint not below the one before",
        {"springs": [{"joints": [{"node": 3}, {"node": 1}]}]},
        "is not below",
    ),
    (
        "negative collider radius",
        {"colliders": [{"node": 0, "shape": {"sphere": {"radius": -1}}}]},
        "radius is -1",
    ),
    (
        "sphere and capsule at once",
        {"colliders": [{"node": 0, "shape": {"sphere": {}, "capsule": {}}}]},
        "exactly one",
    ),
    (
        "collider group names a missing collider",
        {"colliderGroups": [{"colliders": [0]}]},
        "refers to collider 0",
    ),
    (
        "spring names a missing group",
        {"springs": [{"joints": _GOOD_JOINTS, "colliderGroups": [3]}]},
        "refers to collider group 3",
    ),
    (
        "center out of range",
        {"springs": [{"joints": _GOOD_JOINTS, "center": -2}]},
        "refers to node -2",
    ),
]


@pytest.mark.parametrize(("case", "ext", "needle"), HOSTILE_V1, ids=[c[0] for c in HOSTILE_V1])
def test_hostile_vrm1_section_is_one_warning_and_no_springs(
    case: str, ext: Any, needle: str
) -> None:
    warnings: list[str] = []
    springs = read_spring_bones({"VRMC_springBone": ext}, "vrm1", [{}] * 4, _N, warnings)
    assert springs == SpringBones(), case
    assert len(warnings) == 1 and warnings[0].startswith("spring bones ignored: ")
    assert needle in warnings[0], warnings[0]


HOSTILE_V0: list[tuple[str, Any, str]] = [
    ("bones not an array", {"boneGroups": [{"bones": 3}]}, "is not an array"),
    ("root out of range", {"boneGroups": [{"bones": [7]}]}, "refers to node 7"),
    ("negative stiffiness", {"boneGroups": [{"stiffiness": -2, "bones": [1]}]}, "stiffiness is -2"),
    ("gravityDir not an object", {"boneGroups": [{"gravityDir": [0, -1, 0]}]}, "not an object"),
    ("center not a node", {"boneGroups": [{"center": 99}]}, "refers to node 99"),
    (
        "negative collider radius",
        {"colliderGroups": [{"node": 0, "colliders": [{"radius": -0.5}]}]},
        "radius is -0.5",
    ),
    (
        "collider group out of range",
        {"boneGroups": [{"bones": [1], "colliderGroups": [0]}]},
        "refers to collider group 0",
    ),
]


@pytest.mark.parametrize(("case", "sec", "needle"), HOSTILE_V0, ids=[c[0] for c in HOSTILE_V0])
def test_hostile_vrm0_section_is_one_warning_and_no_springs(
    case: str, sec: Any, needle: str
) -> None:
    warnings: list[str] = []
    nodes = [{"children": [1]}, {"children": [2]}, {"children": [3]}, {}]
    springs = read_spring_bones({"VRM": {"secondaryAnimation": sec}}, "vrm0", nodes, _N, warnings)
    assert springs == SpringBones(), case
    assert len(warnings) == 1 and needle in warnings[0], warnings


def test_spring_joint_count_is_bounded_by_max_spring_joints() -> None:
    n = 50
    parents = list(range(-1, n - 1))
    chain = {"springs": [{"joints": [{"node": i} for i in range(n)]}]}
    small = Limits.from_text("max_spring_joints=20")
    warnings: list[str] = []
    assert not parse_vrm1_springs(chain, parents, warnings, Limits()).chains == ()
    assert read_spring_bones({"VRMC_springBone": chain}, "vrm1", [], parents, warnings, small) == (
        SpringBones()
    )
    assert "max_spring_joints=20" in warnings[-1] and "WOZ_APP_LIMITS" in warnings[-1]
    # VRM 0.x: one root, a long subtree
    children = [[i + 1] for i in range(n - 1)] + [[]]
    with pytest.raises(Exception, match="max_spring_joints"):
        parse_vrm0_secondary({"boneGroups": [{"bones": [0]}]}, children, [], small)


def test_a_bad_spring_section_does_not_fail_the_load(tmp_path: Path) -> None:
    def bad(doc: dict[str, Any], chains: list[list[int]], head: int) -> None:
        _v1_section(doc, chains, head)
        doc["extensions"]["VRMC_springBone"]["colliders"][0]["shape"]["sphere"]["radius"] = -1

    character = load_model(vrm_with_springs(VRM1, tmp_path / "bad.vrm", bad))
    assert character.spring_bones == SpringBones()
    assert any(w.startswith("spring bones ignored: ") for w in character.warnings)
    assert character.skeleton.humanoid  # the rest of the model loaded


# ---------------------------------------------------------------------- simulation
def _expected_hang(stiffness: float, gravity: float, joints: int = 5) -> list[float]:
    """Degrees below horizontal of each bone at rest balance: force along the bone."""
    out = []
    rest = np.array([1.0, 0.0, 0.0])
    for _ in range(joints):
        f = stiffness * rest + gravity * np.array([0.0, -1.0, 0.0])
        d = f / np.linalg.norm(f)
        out.append(float(np.degrees(np.arcsin(-d[1]))))
        rest = d
    return out


SETTLE = [
    # stiffness, gravity power, expected bone angles below horizontal after 2 s (degrees)
    (0.0, 1.0, [90.0, 90.0, 90.0, 90.0, 90.0]),
    (1.0, 1.0, _expected_hang(1.0, 1.0)),
    (2.0, 0.5, _expected_hang(2.0, 0.5)),
    (0.5, 2.0, _expected_hang(0.5, 2.0)),
]


@pytest.mark.parametrize(("stiffness", "gravity", "angles"), SETTLE)
def test_hanging_chain_settles_to_the_balance_of_stiffness_and_gravity(
    stiffness: float, gravity: float, angles: list[float]
) -> None:
    character = hair_rig(stiffness=stiffness, gravity_power=gravity, drag=0.4)
    stage = SpringBoneStage(character)
    pose = _run(stage, _times(60, 2.0))[-1]
    for chain in range(3):
        d = _bone_dirs(character, pose, chain)
        got = np.degrees(np.arcsin(-d[:, 1]))
        assert np.allclose(got, angles, atol=0.5), (chain, got.round(2), angles)


def test_gravity_alone_hangs_the_chain_along_gravity_dir() -> None:
    g = np.array([0.6, -0.8, 0.0])
    character = hair_rig(stiffness=0.0, gravity_power=1.0, gravity_dir=g)
    pose = _run(SpringBoneStage(character), _times(60, 3.0))[-1]
    assert np.all(_angle_deg(_bone_dirs(character, pose), g) < 0.1)


def test_a_finer_step_keeps_the_balance() -> None:
    character = hair_rig(stiffness=1.0, gravity_power=1.0)
    coarse = _run(SpringBoneStage(character), _times(60, 3.0))[-1]
    fine = _run(SpringBoneStage(character, step=1 / 120), _times(60, 3.0))[-1]
    assert np.all(_angle_deg(_bone_dirs(character, coarse), _bone_dirs(character, fine)) < 0.2)


def test_first_call_returns_the_driving_pose() -> None:
    character = hair_rig(stiffness=1.0, gravity_power=1.0)
    stage = SpringBoneStage(character)
    pose = stage.apply(_pose(stage, 0.3), 5.0)
    assert np.allclose(_rotations(stage, pose), [0, 0, 0, 1], atol=1e-9)


def test_stiffness_returns_a_displaced_chain_to_rest() -> None:
    character = hair_rig(stiffness=1.0, gravity_power=0.0, direction=(0.0, 0.0, 1.0))
    stage = SpringBoneStage(character)
    # the head jumps 10 cm sideways at t = 0 + and stays there: the hair lags, then returns
    poses = _run(stage, _times(60, 3.0), lambda t: 0.1 if t > 0 else 0.0)
    angle = [
        float(np.max(2 * np.degrees(np.arccos(np.clip(np.abs(_rotations(stage, p)[:, 3]), 0, 1)))))
        for p in poses
    ]
    assert max(angle[:12]) > 10.0  # really displaced
    assert angle[-1] < 0.1  # back at rest


def _swing_energy(drag: float) -> list[float]:
    """Per 0.25 s window, the summed squared tail speed after a sideways jump of the head."""
    character = hair_rig(stiffness=1.0, gravity_power=0.0, drag=drag, direction=(0, 0, 1))
    stage = SpringBoneStage(character)
    energy = []
    last = None
    window = 0.0
    for i, t in enumerate(_times(120, 2.0)):
        pose = stage.apply(_pose(stage, 0.1 if t > 0 else 0.0), t)
        tips = np.array([_positions(character, pose, c)[-1] for c in range(3)])
        if last is not None:
            window += float(np.sum((tips - last) ** 2)) * 120**2
        last = tips
        if i and i % 30 == 0:
            energy.append(window)
            window = 0.0
    return energy


def test_drag_damps_the_swing() -> None:
    low, high = _swing_energy(0.1), _swing_energy(0.7)
    assert all(b < a for a, b in itertools.pairwise(low[1:])), low
    assert all(b < a for a, b in itertools.pairwise(high[1:])), high
    assert sum(high[2:]) < 0.2 * sum(low[2:])


def _sinus(t: float) -> float:
    return 0.2 * math.sin(2 * math.pi * t)


@pytest.mark.parametrize("rate", [30, 60, 90])
def test_following_a_moving_head_stays_sane(rate: int) -> None:
    character = hair_rig(stiffness=0.5, gravity_power=0.5, drag=0.4)
    stage = SpringBoneStage(character)
    poses = _run(stage, _times(rate, 3.0), _sinus)
    previous = None
    for pose in poses:
        q = _rotations(stage, pose)
        assert np.all(np.isfinite(q))
        for chain in range(3):
            bones = np.linalg.norm(np.diff(_positions(character, pose, chain), axis=0), axis=1)
            assert np.allclose(bones, 0.05, atol=1e-6)
        if previous is not None:
            change = 2 * np.degrees(np.arccos(np.clip(np.abs(np.sum(q * previous, axis=1)), 0, 1)))
            # no flips: under twice what the head's top speed (1.26 m/s) turns a 5 cm bone by
            assert change.max() < math.degrees(2 * 0.4 * math.pi / 0.05 / rate)
        previous = q


def _rates_differ(root_x: Callable[[float], float], seconds: float = 2.0) -> float:
    character = hair_rig(stiffness=0.5, gravity_power=0.5, drag=0.4)
    runs = {}
    for rate in (30, 60, 90):
        stage = SpringBoneStage(character)
        runs[rate] = _run(stage, _times(rate, seconds), root_x)
    worst = 0.0
    for k in range(int(seconds * 30) + 1):  # the 30 Hz times are common to all three rates
        a = _rotations(stage, runs[30][k])
        for rate in (60, 90):
            b = _rotations(stage, runs[rate][k * rate // 30])
            worst = max(worst, float(np.max(np.abs(np.abs(np.sum(a * b, axis=1)) - 1.0))))
            worst = max(worst, float(np.max(np.abs(a - b))))
    return worst


def test_rates_agree_for_a_still_head() -> None:
    assert _rates_differ(lambda t: 0.0) < 1e-9


def test_rates_agree_for_a_head_moving_at_constant_speed() -> None:
    # the drivers are interpolated linearly between samples: exact for linear motion
    assert _rates_differ(lambda t: 0.3 * t) < 1e-9


def test_rates_nearly_agree_for_a_head_moving_sinusoidally() -> None:
    # 30 Hz samples only see the sine at 30 Hz: the difference is the chord error of a
    # linear interpolation (≈ 1 mm of head motion), a fraction of a degree
    worst = _rates_differ(_sinus)
    assert 1e-9 < worst < 2e-2


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(0.0, 1.0, allow_nan=False), max_size=40))
def test_any_sampling_gives_the_same_poses_at_the_same_times(extra: list[float]) -> None:
    # a head moving at constant speed, sampled at the 10 Hz times plus arbitrary others
    character = hair_rig(stiffness=0.5, gravity_power=0.5, drag=0.4)
    common = [i / 10 for i in range(11)]

    def head(t: float) -> float:
        return 0.25 * t

    reference = SpringBoneStage(character)
    want = [_rotations(reference, p) for p in _run(reference, common, head)]
    stage = SpringBoneStage(character)
    times = sorted(set(common) | set(extra))
    got = {t: _rotations(stage, p) for t, p in zip(times, _run(stage, times, head), strict=True)}
    for t, q in zip(common, want, strict=True):
        assert np.allclose(got[t], q, atol=1e-9), t


def _with_collider(collider: Collider, hit: float) -> tuple[Character, np.ndarray]:
    character = hair_rig(
        chains=1, stiffness=0.0, gravity_power=1.0, hit_radius=hit, colliders=(collider,)
    )
    pose = _run(SpringBoneStage(character), _times(60, 2.0))[-1]
    return character, _positions(character, pose, 0)


COLLIDERS = [
    # in the way of the chain hanging straight down (x = 0, y from 0.05 to -0.2 on the head)
    ("sphere", Collider(1, (0.03, -0.1, 0.0), 0.05)),
    ("capsule", Collider(1, (0.03, -0.1, -0.1), 0.05, (0.03, -0.1, 0.1))),
]


@pytest.mark.parametrize(("case", "collider"), COLLIDERS, ids=[c[0] for c in COLLIDERS])
def test_colliders_push_the_tails_out(case: str, collider: Collider) -> None:
    hit = 0.01
    character, tails = _with_collider(collider, hit)
    world = character.skeleton.rest_global[1]
    a = world[:3, :3] @ np.array(collider.offset) + world[:3, 3]
    b = world[:3, :3] @ np.array(collider.tail or collider.offset) + world[:3, 3]
    ab = b - a
    s = np.clip((tails - a) @ ab / max(float(ab @ ab), 1e-12), 0, 1)
    dist = np.linalg.norm(tails - (a + s[:, None] * ab), axis=1)
    # pushed out onto the surface with the bone length kept: touching, not inside
    assert np.all(dist[1:] >= collider.radius + hit - 1e-9), (case, dist)
    assert np.any(dist[1:] < collider.radius + hit + 1e-6), (case, dist)  # resting on it
    # without the collider, the chain hangs through it
    free = hair_rig(chains=1, stiffness=0.0, gravity_power=1.0)
    loose = _positions(free, _run(SpringBoneStage(free), _times(60, 2.0))[-1], 0)
    d_free = np.linalg.norm(
        loose - (a + np.clip((loose - a) @ ab / max(float(ab @ ab), 1e-12), 0, 1)[:, None] * ab),
        axis=1,
    )
    assert np.any(d_free < collider.radius + hit - 0.01), case


def test_two_runs_are_identical() -> None:
    character = hair_rig(
        stiffness=0.5,
        gravity_power=0.5,
        hit_radius=0.01,
        colliders=(Collider(1, (0.1, -0.05, 0.0), 0.05),),
    )
    times = [0.0, 0.013, 0.05, 0.051, 0.2, 0.21, 0.5, 0.9, 1.4]
    a = [_rotations(s, p) for s in [SpringBoneStage(character)] for p in _run(s, times, _sinus)]
    b = [_rotations(s, p) for s in [SpringBoneStage(character)] for p in _run(s, times, _sinus)]
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))


def test_reset_and_time_going_backwards_start_over() -> None:
    character = hair_rig(stiffness=0.5, gravity_power=1.0)
    stage = SpringBoneStage(character)
    first = _rotations(stage, stage.apply(_pose(stage), 0.0))
    later = _run(stage, _times(60, 1.0))[-1]
    assert not np.allclose(_rotations(stage, later), first, atol=1e-3)
    back = stage.apply(_pose(stage), 0.5)  # earlier than 1.0: starts over at 0.5
    assert np.array_equal(_rotations(stage, back), first)
    _run(stage, [0.6, 0.7])
    stage.reset()
    assert np.array_equal(_rotations(stage, stage.apply(_pose(stage), 0.7)), first)


def test_a_long_pause_simulates_only_max_gap() -> None:
    character = hair_rig(stiffness=0.5, gravity_power=1.0)
    paused = SpringBoneStage(character)
    paused.apply(_pose(paused), 0.0)
    after = paused.apply(_pose(paused), 3600.0)
    fresh = SpringBoneStage(character)
    fresh.apply(_pose(fresh), 0.0)
    two = fresh.apply(_pose(fresh), 2.0)
    assert np.allclose(_rotations(paused, after), _rotations(fresh, two), atol=1e-12)


def test_center_space_ignores_the_body_moving() -> None:
    # the whole character translates: in the head's space nothing moves, so nothing swings
    moved = {}
    for center in (False, True):
        character = hair_rig(stiffness=0.5, gravity_power=0.0, center=center)
        stage = SpringBoneStage(character)
        poses = _run(stage, _times(60, 1.0), _sinus)
        moved[center] = max(float(np.max(np.abs(_rotations(stage, p)[:, :3]))) for p in poses)
    assert moved[False] > 0.05
    assert moved[True] < 1e-9


def test_staged_motion_drives_the_stage() -> None:
    character = hair_rig(stiffness=0.5, gravity_power=1.0)
    stages = spring_bone_stages(character)
    assert len(stages) == 1 and stages[0].name == "spring bones"
    motion = StagedMotion(Procedural(lambda t, values: Pose.from_channels()), stages)
    poses = [motion.sample(t) for t in _times(60, 1.0)]
    direct = _run(SpringBoneStage(character), _times(60, 1.0))
    for a, b in zip(poses, direct, strict=True):
        assert np.allclose(_rotations(stages[0], a), _rotations(stages[0], b), atol=1e-12)  # type: ignore[arg-type]


def test_a_loaded_vrm0_chain_hangs_down(tmp_path: Path) -> None:
    def section(doc: dict[str, Any], chains: list[list[int]], head: int) -> None:
        _v0_section(doc, chains, head)
        group = doc["extensions"]["VRM"]["secondaryAnimation"]["boneGroups"][0]
        group.update(
            {"stiffiness": 0.0, "gravityPower": 1.0, "gravityDir": {"x": 0, "y": -1, "z": 0}}
        )
        group["colliderGroups"] = []

    character = load_model(vrm_with_springs(VRM0, tmp_path / "hang.vrm", section))
    stage = spring_bone_stages(character)[0]
    assert isinstance(stage, SpringBoneStage)
    layout = Pose.empty().layout.extended(stage.channels()[0])
    for t in _times(60, 2.0):
        pose = stage.apply(Pose.empty(layout), t)
    skel = character.skeleton
    g = skel.pose_globals(pose)
    nodes = [skel.index[f"hair0_{i}"] for i in range(4)]
    d = np.diff(g[nodes, :3, 3], axis=0)
    d /= np.linalg.norm(d, axis=1)[:, None]
    assert np.all(d[:, 1] < -0.999), d


def test_a_spring_skipping_a_node_hangs_through_it() -> None:
    character = hair_rig(chains=1, joints=5)
    index = character.skeleton.index
    n = [index[f"hair0_{i}"] for i in range(6)]
    # joints hair0_0 → hair0_2 → hair0_3 → hair0_4: hair0_1 is skipped (rigid on hair0_0)
    character.spring_bones = SpringBones(
        (
            SpringChain(
                "skip",
                (
                    SpringJoint(n[0], n[2], -1, stiffness=0.0, gravity_power=1.0),
                    SpringJoint(n[2], n[3], 0, stiffness=0.0, gravity_power=1.0),
                    SpringJoint(n[3], n[4], 1, stiffness=0.0, gravity_power=1.0),
                ),
            ),
        )
    )
    stage = SpringBoneStage(character)
    assert stage.channels()[0] == ("hair0_0", "hair0_2", "hair0_3")
    pose = _run(stage, _times(60, 3.0))[-1]
    p = _positions(character, pose, 0)
    down = np.array([0.0, -1.0, 0.0])
    for head, tail in ((0, 2), (2, 3), (3, 4)):
        d = p[tail] - p[head]
        assert _angle_deg(d / np.linalg.norm(d), down) < 0.1, (head, tail)
    assert np.allclose(np.linalg.norm(p[2] - p[0]), 0.1, atol=1e-9)  # 2 bones of 5 cm, straight
