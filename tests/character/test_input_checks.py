"""The checks and the linear-time rewrites behind issue 9, against simple reference versions.

* the humanoid guess of a plain glTF rig, the nearest-joint parents and the node depths are
  linear in the number of nodes now; each is compared with the straightforward (quadratic)
  version on random trees in any node order;
* interleaved accessors are read through a strided view instead of index arrays: compared with
  a per-element decoding;
* degenerate node matrices (a zero scale) and non-finite ones give a rotation, not a crash;
* the decoded-size budget of a file counts every accessor read, however often it is shared.
"""

from __future__ import annotations

import base64
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.hostile.model_files import write_model
from woz_app.character.container import GltfDocument
from woz_app.character.errors import CharacterError
from woz_app.character.gltf import _guess, load_model
from woz_app.character.humanoid import _mapped_ancestors, guess_humanoid
from woz_app.character.skeleton import Skeleton, node_depths
from woz_app.errors import InputLimitError
from woz_app.limits import Limits, use_limits
from woz_app.motion import quat

NAMES = [
    "Hips", "Spine", "Spine1", "Chest", "Neck", "Head", "LeftUpLeg", "LeftLeg", "LeftFoot",
    "RightUpLeg", "RightLeg", "RightFoot", "LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand",
    "RightShoulder", "RightArm", "RightForeArm", "RightHand", "LeftHandThumb1", "helper",
    "Armature", "root", "LeftEye", "jaw",
]  # fmt: skip


@st.composite
def trees(draw: st.DrawFn, max_size: int = 40) -> tuple[list[str], list[int]]:
    """A random forest in a random node order: unique names (some humanoid) and parents."""
    n = draw(st.integers(1, max_size))
    order = draw(st.permutations(range(n)))  # node i is created as the order[i]-th
    parents = [-1] * n
    for k in range(1, n):
        if draw(st.booleans()) or k < 2:
            parents[order[k]] = order[draw(st.integers(0, k - 1))]
    names = [
        f"{NAMES[draw(st.integers(0, len(NAMES) - 1))]}" if draw(st.booleans()) else f"n{i}"
        for i in range(n)
    ]
    seen: set[str] = set()
    unique = []
    for i, name in enumerate(names):
        unique.append(name if name not in seen else f"{name}_{i}")
        seen.add(unique[-1])
    return unique, parents


def _naive_depth(parents: list[int], i: int) -> int:
    d = 0
    while parents[i] >= 0:
        i, d = parents[i], d + 1
    return d


def _naive_guess(names: list[str], parents: list[int], joints: list[int]) -> dict[str, int]:
    """The original quadratic version of ``woz_app.character.gltf._guess``."""
    pool = set(joints or range(len(names)))
    order = sorted(pool, key=lambda i: (_naive_depth(parents, i), i))
    pos = {node: k for k, node in enumerate(order)}
    sub_parents = []
    for node in order:
        p = parents[node]
        while p >= 0 and p not in pos:
            p = parents[p]
        sub_parents.append(pos[p] if p >= 0 else -1)
    found = guess_humanoid([names[i] for i in order], sub_parents)
    index = {n: i for i, n in enumerate(names)}
    return {bone: index[joint] for bone, joint in found.items()}


@settings(max_examples=150, deadline=None)
@given(tree=trees(), data=st.data())
def test_the_linear_humanoid_guess_equals_the_quadratic_one(
    tree: tuple[list[str], list[int]], data: st.DataObject
) -> None:
    names, parents = tree
    joints = data.draw(st.lists(st.integers(0, len(names) - 1), unique=True))
    got = _guess(names, np.asarray(parents, dtype=np.intp), joints)
    assert got == _naive_guess(names, parents, joints)


@settings(max_examples=150, deadline=None)
@given(tree=trees())
def test_node_depths_and_joint_parents_equal_the_naive_ones(
    tree: tuple[list[str], list[int]],
) -> None:
    names, parents = tree
    n = len(names)
    assert node_depths(parents).tolist() == [_naive_depth(parents, i) for i in range(n)]
    joints = list(range(0, n, 2))
    skel = Skeleton(names, parents, np.zeros((n, 3)), joints=joints)
    expected = []
    pos = {node: k for k, node in enumerate(joints)}
    for node in joints:
        p = parents[node]
        while p >= 0 and p not in pos:
            p = parents[p]
        expected.append(pos[p] if p >= 0 else -1)
    assert skel.joint_parents.tolist() == expected


@settings(max_examples=150, deadline=None)
@given(tree=trees(), data=st.data())
def test_mapped_ancestors_equal_the_naive_ones(
    tree: tuple[list[str], list[int]], data: st.DataObject
) -> None:
    _, parents = tree
    mapped = set(data.draw(st.lists(st.integers(0, len(parents) - 1), unique=True)))
    got = _mapped_ancestors(parents, mapped)
    for node in mapped:
        chain, i = set(), node
        while parents[i] >= 0:
            i = parents[i]
            chain.add(i)
        assert got[node] == chain & mapped


def test_a_parent_cycle_is_an_error() -> None:
    with pytest.raises(CharacterError, match="parent cycle"):
        node_depths([1, 2, 0])
    with pytest.raises(CharacterError, match="out of range"):
        node_depths([5])


@settings(max_examples=100, deadline=None)
@given(
    count=st.integers(0, 20),
    width=st.sampled_from([("SCALAR", 1), ("VEC2", 2), ("VEC3", 3), ("VEC4", 4), ("MAT4", 16)]),
    ctype=st.sampled_from([(5121, "<u1"), (5123, "<u2"), (5125, "<u4"), (5126, "<f4")]),
    pad=st.integers(0, 8),
    offset=st.integers(0, 3),
    seed=st.integers(0, 2**32 - 1),
)
def test_strided_accessors_equal_a_per_element_decoding(
    tmp_path_factory: pytest.TempPathFactory,
    count: int,
    width: tuple[str, int],
    ctype: tuple[int, str],
    pad: int,
    offset: int,
    seed: int,
) -> None:
    type_name, k = width
    code, dtype = ctype
    size = np.dtype(dtype).itemsize
    elem = k * size
    stride = (elem + pad * size + 3) // 4 * 4 if pad else None
    step = stride or elem
    start = offset * 4
    rng = np.random.default_rng(seed)
    blob = bytearray(rng.integers(0, 256, start + step * count + 8, dtype=np.uint8).tobytes())
    expected = np.zeros((count, k), dtype=dtype)
    for i in range(count):
        row = np.arange(k, dtype=np.float64) + i if dtype == "<f4" else rng.integers(0, 50, k)
        values = np.asarray(row, dtype=dtype)
        blob[start + i * step : start + i * step + elem] = values.tobytes()
        expected[i] = values
    view: dict[str, Any] = {"buffer": 0, "byteOffset": 0, "byteLength": len(blob)}
    if stride is not None:
        view["byteStride"] = stride
    doc = {
        "asset": {"version": "2.0"},
        "buffers": [
            {
                "byteLength": len(blob),
                "uri": "data:application/octet-stream;base64,"
                + base64.b64encode(bytes(blob)).decode(),
            }
        ],
        "bufferViews": [view],
        "accessors": [
            {
                "bufferView": 0,
                "byteOffset": start,
                "componentType": code,
                "count": count,
                "type": type_name,
            }
        ],
    }
    path = tmp_path_factory.mktemp("acc") / "a.gltf"
    path.write_text(json.dumps(doc))
    got = GltfDocument(path).accessor(0, "test")
    np.testing.assert_array_equal(got, expected.astype(got.dtype))


@pytest.mark.parametrize(
    "matrix",
    [
        np.zeros((4, 4)),
        np.diag([1.0, 1.0, 0.0, 1.0]),
        np.diag([0.0, 2.0, 0.0, 1.0]),
        np.diag([1.0, -1.0, 0.0, 1.0]),
        np.full((4, 4), np.nan),
    ],
)
def test_degenerate_matrices_still_have_a_rotation(matrix: np.ndarray) -> None:
    q = quat.rotation_of(matrix)
    assert np.all(np.isfinite(q)) and np.isclose(np.linalg.norm(q), 1.0)


def test_a_node_of_zero_scale_loads(tmp_path: Path) -> None:
    def change(doc: dict[str, Any]) -> None:
        doc["nodes"].append({"name": "hidden", "scale": [0.0, 0.0, 0.0], "children": [3]})
        doc["nodes"].append({"name": "below", "matrix": [0.0] * 15 + [1.0]})
        doc["scenes"][0]["nodes"].append(2)

    character = load_model(write_model(tmp_path, change))
    assert np.all(np.isfinite(character.skeleton.rest_global_rotation))


def test_the_decoded_budget_counts_shared_accessors(tmp_path: Path) -> None:
    def change(doc: dict[str, Any]) -> None:
        doc["meshes"][0]["primitives"][0]["targets"] = [{"POSITION": 0}] * 50

    path = write_model(tmp_path, change)
    load_model(path)  # 50 targets of 3 vertices: a few kB
    tight = Limits(max_model_arrays_mb=2 / 1024)  # 2 KiB
    with use_limits(tight), pytest.raises(InputLimitError, match="max_model_arrays_mb"):
        load_model(path)


def test_the_vertex_budget_counts_every_primitive(tmp_path: Path) -> None:
    def change(doc: dict[str, Any]) -> None:
        doc["meshes"][0]["primitives"] *= 4

    path = write_model(tmp_path, change)
    assert load_model(path).n_vertices == 12
    with (
        use_limits(Limits(max_vertices=10)),
        pytest.raises(InputLimitError, match=r"primitives\[3\] brings the model to 12 vertices"),
    ):
        load_model(path)


def test_external_files_count_against_the_model_budget(tmp_path: Path) -> None:
    """Ten accessors of one float each, over ten 1 MiB files: 10 MiB held for 40 bytes."""

    def change(doc: dict[str, Any]) -> None:
        for i in range(10):
            doc["buffers"].append({"uri": f"part{i}.bin", "byteLength": 1 << 20})
            doc["bufferViews"].append({"buffer": i + 1, "byteLength": 4})
            doc["accessors"].append(
                {"bufferView": len(doc["bufferViews"]) - 1, "componentType": 5126, "count": 1,
                 "type": "SCALAR"}
            )  # fmt: skip
        doc["nodes"][1]["weights"] = []
        doc["meshes"][0]["primitives"][0]["targets"] = []
        doc["animations"].append(
            {
                "samplers": [
                    {"input": 6 + i, "output": 6 + i, "interpolation": "STEP"} for i in range(10)
                ],
                "channels": [
                    {"sampler": i, "target": {"node": 1, "path": "weights"}} for i in range(10)
                ],
            }
        )

    for i in range(10):
        (tmp_path / f"part{i}.bin").write_bytes(b"\0" * (1 << 20))
    path = write_model(tmp_path, change)
    assert len(load_model(path).animations) == 2
    with (
        use_limits(Limits(max_model_arrays_mb=4.0)),
        pytest.raises(
            InputLimitError, match=r"buffers\[4\]\.uri 'part3\.bin'.*max_model_arrays_mb"
        ),
    ):
        load_model(path)
