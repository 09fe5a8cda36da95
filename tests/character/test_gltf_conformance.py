"""Conformance of the glTF/VRM loader over every real test file.

Expected values are computed *independently* here: pygltflib parses the container, accessors are
read element by element with :mod:`struct`, transforms use scipy's ``Rotation`` and the glTF
formulas written out (T·R·S, global = parent · local, LBS Σ w·(G·IBM)·v, morph base + Σ w·Δ,
sampler evaluation per glTF Appendix C).  Nothing from ``woz_app.character`` is used for them.
"""

from __future__ import annotations

import base64
import math
import struct
from pathlib import Path
from typing import Any

import numpy as np
import pygltflib
import pytest
from scipy.spatial.transform import Rotation

from tests.paths import TESTDATA
from woz_app.character.character_file import load_character
from woz_app.character.errors import CharacterError
from woz_app.character.summary import summarise


def _model_files() -> list[Path]:
    if not TESTDATA.is_dir():
        return []
    files = [
        p
        for sub in ("gltf", "vrm")
        for p in sorted((TESTDATA / sub).rglob("*"))
        if p.suffix.lower() in (".gltf", ".glb", ".vrm", ".vrma") and "negative" not in p.parts
    ]
    return files


MODEL_FILES = _model_files()
IDS = [str(p.relative_to(TESTDATA)) for p in MODEL_FILES]

# --------------------------------------------------------------------------- reference reader
_FMT = {5120: "b", 5121: "B", 5122: "h", 5123: "H", 5125: "I", 5126: "f"}
_NORM = {5120: 127.0, 5121: 255.0, 5122: 32767.0, 5123: 65535.0}
_N = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}


class Ref:
    """A deliberately plain glTF reader (slow, obvious code)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        g = pygltflib.GLTF2()
        if path.suffix.lower() == ".gltf":
            self.g = g.load_json(str(path))
        else:
            self.g = g.load_binary(str(path))
        self.blobs: dict[int, bytes] = {}

    def buffer(self, i: int) -> bytes:
        if i not in self.blobs:
            uri = self.g.buffers[i].uri
            if uri is None:
                self.blobs[i] = self.g.binary_blob()
            elif uri.startswith("data:"):
                self.blobs[i] = base64.b64decode(uri.split(",", 1)[1])
            else:
                self.blobs[i] = (self.path.parent / uri).read_bytes()
        return self.blobs[i]

    def _read(self, view_i: int, offset: int, ctype: int, n: int, count: int) -> list[list[float]]:
        view = self.g.bufferViews[view_i]
        data = self.buffer(view.buffer)
        size = struct.calcsize("<" + _FMT[ctype])
        stride = view.byteStride or size * n
        base = (view.byteOffset or 0) + offset
        return [
            list(struct.unpack_from("<" + _FMT[ctype] * n, data, base + k * stride))
            for k in range(count)
        ]

    def accessor(self, i: int) -> np.ndarray:
        acc = self.g.accessors[i]
        n = _N[acc.type]
        if acc.bufferView is None:
            rows = [[0.0] * n for _ in range(acc.count)]
        else:
            rows = self._read(acc.bufferView, acc.byteOffset or 0, acc.componentType, n, acc.count)
        if acc.sparse is not None:
            sp = acc.sparse
            idx = self._read(
                sp.indices.bufferView,
                sp.indices.byteOffset or 0,
                sp.indices.componentType,
                1,
                sp.count,
            )
            val = self._read(
                sp.values.bufferView, sp.values.byteOffset or 0, acc.componentType, n, sp.count
            )
            for (k,), v in zip(idx, val, strict=True):
                rows[int(k)] = v
        out = np.array(rows, dtype=np.float64)
        if acc.normalized:
            out = np.maximum(out / _NORM[acc.componentType], -1.0)
        return out

    # transforms
    def local(self, i: int, anim: dict[tuple[int, str], np.ndarray] | None = None) -> np.ndarray:
        node = self.g.nodes[i]
        anim = anim or {}
        if node.matrix and not any((i, p) in anim for p in ("translation", "rotation", "scale")):
            return np.array(node.matrix, dtype=np.float64).reshape(4, 4).T
        t = anim.get((i, "translation"), np.array(node.translation or [0, 0, 0], float))
        r = anim.get((i, "rotation"), np.array(node.rotation or [0, 0, 0, 1], float))
        s = anim.get((i, "scale"), np.array(node.scale or [1, 1, 1], float))
        m = np.eye(4)
        m[:3, :3] = Rotation.from_quat(r).as_matrix() @ np.diag(s)
        m[:3, 3] = t
        return m

    def parent_of(self) -> dict[int, int]:
        return {c: p for p, node in enumerate(self.g.nodes) for c in (node.children or [])}

    def global_(self, i: int, anim: dict[tuple[int, str], np.ndarray] | None = None) -> np.ndarray:
        parents = self.parent_of()
        m = self.local(i, anim)
        while i in parents:
            i = parents[i]
            m = self.local(i, anim) @ m
        return m

    def scene_nodes(self) -> set[int]:
        g = self.g
        if not g.scenes:
            return set(range(len(g.nodes)))
        todo = list(g.scenes[g.scene or 0].nodes or [])
        seen: set[int] = set()
        while todo:
            k = todo.pop()
            seen.add(k)
            todo.extend(g.nodes[k].children or [])
        return seen

    def target_names(self, mesh_i: int) -> list[str]:
        mesh = self.g.meshes[mesh_i]
        n = len(mesh.primitives[0].targets or [])
        names = (mesh.extras or {}).get("targetNames")
        return list(names) if names else [f"morph_{k}" for k in range(n)]

    def vertices(self, clip: str | None = None, t: float = 0.0) -> np.ndarray:
        anim_vals: dict[tuple[int, str], np.ndarray] = {}
        if clip is not None:
            anim_vals = self.sample(clip, t)
        out = []
        for ni in sorted(self.scene_nodes()):
            node = self.g.nodes[ni]
            if node.mesh is None:
                continue
            mesh = self.g.meshes[node.mesh]
            weights = anim_vals.get((ni, "weights"))
            if weights is None:
                weights = np.array(
                    getattr(node, "weights", None)
                    or mesh.weights
                    or [0.0] * len(mesh.primitives[0].targets or []),
                    float,
                )
            for prim in mesh.primitives:
                pos = self.accessor(prim.attributes.POSITION)
                for k, target in enumerate(prim.targets or []):
                    if "POSITION" in target and weights[k] != 0:
                        pos = pos + weights[k] * self.accessor(target["POSITION"])
                ph = np.c_[pos, np.ones(len(pos))]
                if node.skin is not None and prim.attributes.JOINTS_0 is not None:
                    skin = self.g.skins[node.skin]
                    ibm = (
                        self.accessor(skin.inverseBindMatrices).reshape(-1, 4, 4).transpose(0, 2, 1)
                        if skin.inverseBindMatrices is not None
                        else np.tile(np.eye(4), (len(skin.joints), 1, 1))
                    )
                    mats = [self.global_(j, anim_vals) @ ibm[k] for k, j in enumerate(skin.joints)]
                    joints = self.accessor(prim.attributes.JOINTS_0).astype(int)
                    w = self.accessor(prim.attributes.WEIGHTS_0)
                    w = w / w.sum(axis=1, keepdims=True)
                    res = np.zeros_like(ph)
                    for v in range(len(ph)):
                        for k in range(4):
                            if w[v, k] > 0:
                                res[v] += w[v, k] * (mats[joints[v, k]] @ ph[v])
                    out.append(res[:, :3])
                else:
                    out.append((ph @ self.global_(ni, anim_vals).T)[:, :3])
        return np.concatenate(out) if out else np.zeros((0, 3))

    def clip_names(self) -> dict[str, float]:
        out: dict[str, float] = {}
        for ai, a in enumerate(self.g.animations):
            name = a.name or f"animation_{ai}"
            out[name] = max(
                float(self.g.accessors[a.samplers[c.sampler].input].max[0]) for c in a.channels
            )
        return out

    def sample(self, clip: str, t: float) -> dict[tuple[int, str], np.ndarray]:
        anims = {(a.name or f"animation_{i}"): a for i, a in enumerate(self.g.animations)}
        a = anims[clip]
        res = {}
        for c in a.channels:
            s = a.samplers[c.sampler]
            times = self.accessor(s.input)[:, 0]
            vals = self.accessor(s.output).reshape(
                len(times) * (3 if s.interpolation == "CUBICSPLINE" else 1), -1
            )
            res[(c.target.node, c.target.path)] = _ref_sample(
                times, vals, s.interpolation, c.target.path, t
            )
        return res


def _ref_sample(times: np.ndarray, vals: np.ndarray, interp: str, path: str, t: float):
    cubic = interp == "CUBICSPLINE"
    key = (lambda k: vals[3 * k + 1]) if cubic else (lambda k: vals[k])
    if path == "weights" and not cubic:
        vals = vals.reshape(len(times), -1)
    if cubic and path == "weights":
        vals = vals.reshape(len(times) * 3, -1)
    if t <= times[0]:
        v = key(0)
    elif t >= times[-1]:
        v = key(len(times) - 1)
    else:
        k = int(np.nonzero(times <= t)[0][-1])
        u = (t - times[k]) / (times[k + 1] - times[k])
        if interp == "STEP":
            v = key(k)
        elif not cubic:
            a, b = key(k), key(k + 1)
            if path == "rotation":
                if np.dot(a, b) < 0:
                    b = -b
                th = math.acos(min(1.0, float(np.dot(a, b))))
                if th < 1e-9:
                    v = a
                else:
                    v = (math.sin((1 - u) * th) * a + math.sin(u * th) * b) / math.sin(th)
            else:
                v = a + u * (b - a)
        else:
            td = times[k + 1] - times[k]
            p0, m0 = vals[3 * k + 1], vals[3 * k + 2] * td
            p1, m1 = vals[3 * (k + 1) + 1], vals[3 * (k + 1)] * td
            v = (
                (2 * u**3 - 3 * u**2 + 1) * p0
                + (u**3 - 2 * u**2 + u) * m0
                + (-2 * u**3 + 3 * u**2) * p1
                + (u**3 - u**2) * m1
            )
    v = np.array(v, dtype=float).reshape(-1)
    if path == "rotation":
        v = v / np.linalg.norm(v)
    return v


# --------------------------------------------------------------------------- tests
@pytest.mark.parametrize("path", MODEL_FILES, ids=IDS)
def test_structure_matches_reference(path: Path) -> None:
    ref = Ref(path)
    char = load_character(path)
    union: list[int] = []
    for skin in ref.g.skins:
        union.extend(j for j in skin.joints if j not in union)
    assert list(char.skeleton.joints) == union
    assert char.skeleton.joint_names[: len(union)] == tuple(char.skeleton.names[j] for j in union)
    names = [
        n
        for ni in sorted(ref.scene_nodes())
        if ref.g.nodes[ni].mesh is not None
        for n in ref.target_names(ref.g.nodes[ni].mesh)
    ]
    assert list(char.morph_target_names) == list(dict.fromkeys(names))
    assert char.clips.keys() == ref.clip_names().keys()
    for name, duration in ref.clip_names().items():
        assert char.clips[name] == pytest.approx(duration, abs=1e-6)
    n_vertices = sum(
        ref.g.accessors[p.attributes.POSITION].count
        for ni in ref.scene_nodes()
        if ref.g.nodes[ni].mesh is not None
        for p in ref.g.meshes[ref.g.nodes[ni].mesh].primitives
    )
    assert char.n_vertices == n_vertices


@pytest.mark.parametrize("path", MODEL_FILES, ids=IDS)
def test_rest_bounds_match_reference(path: Path) -> None:
    ref = Ref(path)
    verts = ref.vertices()
    summary = summarise(load_character(path))
    if verts.size == 0:
        assert summary["bounds"] is None
        return
    np.testing.assert_allclose(summary["bounds"], [verts.min(0), verts.max(0)], atol=1e-4)


CLIP_CASES = [
    ("gltf/RiggedSimple.glb", "animation_0", 1.0),
    ("gltf/RiggedSimple.glb", "animation_0", 1.77),
    ("gltf/RiggedFigure.glb", "animation_0", 0.5),
    ("gltf/RiggedFigure.glb", "animation_0", 1.1),
    ("gltf/SimpleSkin.gltf", "animation_0", 2.25),
    ("gltf/SimpleSkin.gltf", "animation_0", 9.0),
    ("gltf/MorphStressTest/MorphStressTest.gltf", "TheWave", 1.0),
    ("gltf/MorphStressTest/MorphStressTest.gltf", "Individuals", 3.3),
    ("gltf/AnimatedMorphCube.glb", "Square", 1.3),
    ("gltf/AnimatedMorphCube_separate/AnimatedMorphCube.gltf", "Square", 2.6),
    ("gltf/SimpleMorph/SimpleMorph.gltf", "animation_0", 1.5),
]


@pytest.mark.parametrize(("rel", "clip", "t"), CLIP_CASES)
def test_clip_bounds_match_reference(rel: str, clip: str, t: float) -> None:
    path = TESTDATA / rel
    if not path.is_file():
        pytest.fail("test data missing from tests/data")
    verts = Ref(path).vertices(clip, t)
    summary = summarise(load_character(path), clip, t)
    np.testing.assert_allclose(summary["bounds"], [verts.min(0), verts.max(0)], atol=1e-4)
    rest = summarise(load_character(path))["bounds"]
    assert rest is not None


def test_unknown_clip_is_a_clear_error() -> None:
    path = TESTDATA / "gltf" / "RiggedSimple.glb"
    if not path.is_file():
        pytest.fail("test data missing from tests/data")
    with pytest.raises(CharacterError, match=r"no clip named 'nope'.*animation_0"):
        summarise(load_character(path), "nope", 0.0)


def _fmt(value: Any) -> str:
    return repr(value)
