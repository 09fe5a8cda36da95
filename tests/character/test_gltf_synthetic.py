"""Loader features the real test files do not cover, on small generated glTF files.

CUBICSPLINE translation/weights, STEP scale, normalised-i16 rotation output, node ``matrix``,
several skins sharing joints with a non-joint node between joints, nested skeletons, unnamed and
duplicate names, ``JOINTS_1``/``WEIGHTS_1`` sets, triangle strips.
"""

from __future__ import annotations

import base64
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from woz_app.character.animation import animated_state, sample_channel
from woz_app.character.character_file import load_character
from woz_app.character.summary import joint_list, summarise


class Builder:
    """Accumulates typed arrays into one data-URI buffer with accessors."""

    def __init__(self) -> None:
        self.blob = b""
        self.views: list[dict[str, Any]] = []
        self.accessors: list[dict[str, Any]] = []

    def add(self, data: np.ndarray, type_: str, ctype: int, **extra: Any) -> int:
        raw = np.ascontiguousarray(data).tobytes()
        self.blob += b"\0" * (-len(self.blob) % 4)
        self.views.append({"buffer": 0, "byteOffset": len(self.blob), "byteLength": len(raw)})
        self.blob += raw
        count = data.shape[0]
        acc = {
            "bufferView": len(self.views) - 1,
            "componentType": ctype,
            "count": count,
            "type": type_,
            **extra,
        }
        self.accessors.append(acc)
        return len(self.accessors) - 1

    def f32(self, data: Any, type_: str) -> int:
        arr = np.asarray(data, np.float32)
        extra = {}
        if type_ == "SCALAR":
            extra = {"min": [float(arr.min())], "max": [float(arr.max())]}
        if type_ == "VEC3":
            extra = {"min": arr.min(0).tolist(), "max": arr.max(0).tolist()}
        return self.add(arr, type_, 5126, **extra)

    def write(self, path: Path, doc: dict[str, Any]) -> Path:
        doc = {"asset": {"version": "2.0"}, **doc}
        doc["buffers"] = [
            {
                "byteLength": len(self.blob),
                "uri": "data:application/gltf-buffer;base64,"
                + base64.b64encode(self.blob).decode(),
            }
        ]
        doc["bufferViews"] = self.views
        doc["accessors"] = self.accessors
        path.write_text(json.dumps(doc))
        return path


def _anim_file(tmp: Path) -> Path:
    b = Builder()
    pos = b.f32([[0, 0, 0], [1, 0, 0], [0, 1, 0]], "VEC3")
    d0 = b.f32([[0, 1, 0], [0, 1, 0], [0, 1, 0]], "VEC3")
    d1 = b.f32([[1, 0, 0], [0, 0, 0], [0, 0, 0]], "VEC3")
    times = b.f32([0.0, 1.0, 3.0], "SCALAR")
    # CUBICSPLINE translation: per key [in-tangent, value, out-tangent]
    cubic_t = b.f32(
        [
            [0, 0, 0],
            [0, 0, 0],
            [1, 0, 0],
            [0, 0, 0],
            [1, 2, 0],
            [0, 0, 0],
            [2, 0, 0],
            [3, 2, 0],
            [0, 0, 0],
        ],
        "VEC3",
    )
    step_s = b.f32([[1, 1, 1], [2, 2, 2], [3, 3, 3]], "VEC3")
    q = Rotation.from_euler("y", [[0], [90], [180]], degrees=True).as_quat()
    q[2] *= -1  # take the long-way sign: slerp must still go the short way
    rot = b.add(np.round(q * 32767).astype(np.int16), "VEC4", 5122, normalized=True)
    # CUBICSPLINE weights, 2 targets: key = [a1 a2, v1 v2, b1 b2]
    cubic_w = b.f32([0, 0, 1, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0.5, 0, 0], "SCALAR")
    strip = b.add(np.array([0, 1, 2], np.uint16), "SCALAR", 5123)
    doc = {
        "scenes": [{"nodes": [0, 1]}],
        "nodes": [
            {"mesh": 0},
            {"name": "mover", "matrix": [2, 0, 0, 0, 0, 2, 0, 0, 0, 0, 2, 0, 5, 0, 0, 1]},
        ],
        "meshes": [
            {
                "primitives": [
                    {
                        "attributes": {"POSITION": pos},
                        "indices": strip,
                        "mode": 5,
                        "targets": [{"POSITION": d0}, {"POSITION": d1}],
                    }
                ],
                "weights": [0.25, 0.0],
            }
        ],
        "animations": [
            {
                "channels": [
                    {"sampler": 0, "target": {"node": 1, "path": "translation"}},
                    {"sampler": 1, "target": {"node": 1, "path": "scale"}},
                    {"sampler": 2, "target": {"node": 1, "path": "rotation"}},
                    {"sampler": 3, "target": {"node": 0, "path": "weights"}},
                ],
                "samplers": [
                    {"input": times, "output": cubic_t, "interpolation": "CUBICSPLINE"},
                    {"input": times, "output": step_s, "interpolation": "STEP"},
                    {"input": times, "output": rot},
                    {"input": times, "output": cubic_w, "interpolation": "CUBICSPLINE"},
                ],
            }
        ],
    }
    return b.write(tmp / "anim.gltf", doc)


def _hermite(p0, m0, p1, m1, u):
    return (
        (2 * u**3 - 3 * u**2 + 1) * p0
        + (u**3 - 2 * u**2 + u) * m0
        + (-2 * u**3 + 3 * u**2) * p1
        + (u**3 - u**2) * m1
    )


def test_matrix_node_is_decomposed(tmp_path: Path) -> None:
    char = load_character(_anim_file(tmp_path))
    skel = char.skeleton
    i = skel.index["mover"]
    np.testing.assert_allclose(skel.rest.translations[i], [5, 0, 0])
    np.testing.assert_allclose(skel.rest.scales[i], [2, 2, 2])
    expected = np.diag([2.0, 2.0, 2.0, 1.0])
    expected[0, 3] = 5.0
    np.testing.assert_allclose(skel.rest_global[i], expected, atol=1e-12)


@pytest.mark.parametrize("t", [-1.0, 0.0, 0.4, 1.0, 2.2, 3.0, 7.0])
def test_samplers_follow_appendix_c(tmp_path: Path, t: float) -> None:
    char = load_character(_anim_file(tmp_path))
    (anim,) = char.animations
    assert anim.name == "animation_0" and anim.duration == pytest.approx(3.0)
    trans, scale, rot, weights = anim.channels
    tc = min(max(t, 0.0), 3.0)
    # translation CUBICSPLINE
    if tc <= 1.0:
        exp = _hermite(
            np.array([0, 0, 0.0]),
            np.array([1, 0, 0.0]) * 1.0,
            np.array([1, 2, 0.0]),
            np.array([0, 0, 0.0]) * 1.0,
            tc,
        )
    else:
        exp = _hermite(
            np.array([1, 2, 0.0]),
            np.zeros(3),
            np.array([3, 2, 0.0]),
            np.array([2, 0, 0.0]) * 2.0,
            (tc - 1.0) / 2.0,
        )
    np.testing.assert_allclose(sample_channel(trans, t), exp, atol=1e-6)
    # scale STEP
    key = 0 if tc < 1.0 else 1 if tc < 3.0 else 2
    np.testing.assert_allclose(sample_channel(scale, t), [key + 1] * 3)
    # rotation LINEAR from normalised i16, shortest path: angle about Y grows 0 → 90 → 180
    angle = 90.0 * tc if tc <= 1.0 else 90.0 + 45.0 * (tc - 1.0)
    got = Rotation.from_quat(sample_channel(rot, t))
    assert got.magnitude() == pytest.approx(np.radians(min(angle, 180.0)), abs=2e-3)
    # weights CUBICSPLINE with 2 targets
    if tc <= 1.0:
        w = [_hermite(1.0, 0.0, 0.0, 0.0, tc), _hermite(0.0, 0.0, 1.0, 0.0, tc)]
    else:
        u = (tc - 1.0) / 2.0
        w = [_hermite(0.0, 0.0, 0.0, 0.0, u), _hermite(1.0, 0.0, 0.5, 0.0, u)]
    np.testing.assert_allclose(sample_channel(weights, t), w, atol=1e-6)


def test_animated_state_and_bounds_with_strip_and_default_weights(tmp_path: Path) -> None:
    char = load_character(_anim_file(tmp_path))
    prim = char.meshes[0].primitives[0]
    assert prim.indices.tolist() == [[0, 1, 2]]
    assert char.meshes[0].target_names == ("morph_0", "morph_1")
    # rest: mesh.weights [0.25, 0] lift every vertex by 0.25
    assert summarise(char)["bounds"] == [[0.0, 0.25, 0.0], [1.0, 1.25, 0.0]]
    local, weights = animated_state(char, "animation_0", 1.0)
    np.testing.assert_allclose(weights[0], [0.0, 1.0])
    np.testing.assert_allclose(local.translations[1], [1, 2, 0])
    bounds = summarise(char, "animation_0", 1.0)["bounds"]
    np.testing.assert_allclose(bounds, [[0, 0, 0], [1, 1, 0]], atol=1e-6)  # vertex 0 → x=1


def _skins_file(tmp: Path) -> Path:
    """root(non-joint, rotated) → a → mid(non-joint) → b → c; skin0 = [b, a], skin1 = [c, b]."""
    b = Builder()
    pos = b.f32([[0, 0, 0], [0, 1, 0], [0, 2, 0]], "VEC3")
    j0 = b.add(np.array([[0, 1, 0, 0]] * 3, np.uint8), "VEC4", 5121)
    w0 = b.f32([[0.5, 0.0, 0, 0]] * 3, "VEC4")
    j1 = b.add(np.array([[0, 0, 0, 0]] * 3, np.uint8), "VEC4", 5121)
    w1 = b.f32([[0.5, 0, 0, 0]] * 3, "VEC4")
    doc = {
        "scenes": [{"nodes": [0, 5, 6]}],
        "nodes": [
            {"name": "root", "children": [1], "rotation": [0, 0.7071068, 0, 0.7071068]},
            {"name": "a", "children": [2], "translation": [0, 1, 0]},
            {"name": "mid", "children": [3], "translation": [0, 0, 1]},
            {"name": "b", "children": [4], "translation": [1, 0, 0]},
            {"name": "b", "translation": [0, 1, 0]},
            {"mesh": 0, "skin": 0, "translation": [100, 0, 0]},
            {"mesh": 0, "skin": 1},
        ],
        "skins": [{"joints": [3, 1]}, {"joints": [4, 3], "skeleton": 3}],
        "meshes": [
            {
                "primitives": [
                    {
                        "attributes": {
                            "POSITION": pos,
                            "JOINTS_0": j0,
                            "WEIGHTS_0": w0,
                            "JOINTS_1": j1,
                            "WEIGHTS_1": w1,
                        }
                    }
                ]
            }
        ],
    }
    return b.write(tmp / "skins.gltf", doc)


def test_several_skins_share_joints_in_documented_order(tmp_path: Path) -> None:
    char = load_character(_skins_file(tmp_path))
    skel = char.skeleton
    assert skel.names[3] == "b" and skel.names[4] == "b_4"  # duplicate names made unique
    assert list(skel.joints) == [3, 1, 4]
    assert joint_list(char) == ["b", "a", "b_4"]
    assert skel.joint_parents.tolist() == [1, -1, 0]  # b's joint parent is a (mid skipped)
    prim = char.meshes[0].primitives[0]
    assert prim.joints.shape == (3, 8)  # JOINTS_0 + JOINTS_1
    # identity IBMs, all weight on each skin's joint 0 (0.5 in set 0 + 0.5 in set 1):
    # skin 0 → node b (3), skin 1 → node b_4 (4)
    verts = summarise(char)["bounds"]
    g = skel.rest_global
    expected = []
    for v in ([0, 0, 0], [0, 1, 0], [0, 2, 0]):
        vh = np.r_[v, 1.0]
        expected.append((g[3] @ vh)[:3])
        expected.append((g[4] @ vh)[:3])
    expected = np.array(expected)
    np.testing.assert_allclose(verts, [expected.min(0), expected.max(0)], atol=1e-6)
