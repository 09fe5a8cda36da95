"""The committed bundled character equals a fresh build of it: byte for byte in one environment,
semantically (within stated tolerances) on any machine and with any numpy/scipy.

Floating-point output is byte-identical only for the same library versions on the same CPU
(numpy's SIMD kernels differ across versions and processors), so the committed files are
compared with a fresh build *semantically*, by an independent GLB reader written here:

============================  =====================================================
what                          tolerance
============================  =====================================================
JSON structure: names, order, exact (every string, integer and boolean, every key)
topology, humanoid, expressions
any float in the JSON         1e-5 absolute (accessor min/max, VRM numbers)
indices (topology)            exact
POSITION, morph deltas        1e-5 m (10 µm: 1/100 of a pixel at 1 m on a 4K screen)
inverse bind matrices         1e-5
NORMAL                        2e-3 (0.1°; normals come from cross products)
skin weights (per vertex and  1/255 + 1e-6 on the dense vertex × joint matrix (one step
joint, dense)                 of an 8-bit normalised weight; joint slots may reorder)
other attributes              1e-3, or one step of a normalised integer
clip JSON numbers             2e-6 (the files round to 6 decimals: one last-digit step)
character.toml, behaviour,    exact text
README
============================  =====================================================

Byte identity is asserted where it holds: two builds in this environment are identical.
"""

from __future__ import annotations

import json
import struct
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tests.paths import REPO_ROOT

ADA = REPO_ROOT / "characters" / "ada"

POSITION_TOL = 1e-5
NORMAL_TOL = 2e-3
MATRIX_TOL = 1e-5
JSON_FLOAT_TOL = 1e-5
CLIP_TOL = 2e-6
OTHER_TOL = 1e-3

_DTYPES = {5120: "<i1", 5121: "<u1", 5122: "<i2", 5123: "<u2", 5125: "<u4", 5126: "<f4"}
_NORMALISE = {5120: 127.0, 5121: 255.0, 5122: 32767.0, 5123: 65535.0}
_WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}


class Glb:
    """A minimal, independent GLB reader: the JSON and each accessor as a float64 array."""

    def __init__(self, path: Path) -> None:
        data = path.read_bytes()
        magic, version, _length = struct.unpack_from("<III", data, 0)
        assert magic == 0x46546C67 and version == 2, path
        json_len, _ = struct.unpack_from("<II", data, 12)
        self.json: dict[str, Any] = json.loads(data[20 : 20 + json_len])
        offset = 20 + json_len
        bin_len, _ = struct.unpack_from("<II", data, offset)
        self.bin = data[offset + 8 : offset + 8 + bin_len]

    def accessor(self, index: int) -> tuple[np.ndarray, int]:
        """Return ``(values (count, width) float64, componentType)`` of accessor ``index``."""
        acc = self.json["accessors"][index]
        width = _WIDTH[acc["type"]]
        dtype = np.dtype(_DTYPES[acc["componentType"]])
        if "bufferView" in acc:
            values = self._view(
                acc["bufferView"], acc.get("byteOffset", 0), acc["count"], width, dtype
            )
        else:
            values = np.zeros((acc["count"], width))
        if "sparse" in acc:  # values replace the base at the given rows
            sparse = acc["sparse"]
            idx = sparse["indices"]
            rows = self._view(
                idx["bufferView"],
                idx.get("byteOffset", 0),
                sparse["count"],
                1,
                np.dtype(_DTYPES[idx["componentType"]]),
            ).astype(int)[:, 0]
            val = sparse["values"]
            values[rows] = self._view(
                val["bufferView"], val.get("byteOffset", 0), sparse["count"], width, dtype
            )
        if acc.get("normalized"):
            values /= _NORMALISE[acc["componentType"]]
        return values, acc["componentType"]

    def _view(
        self, view_index: int, offset: int, count: int, width: int, dtype: np.dtype
    ) -> np.ndarray:
        view = self.json["bufferViews"][view_index]
        stride = view.get("byteStride", width * dtype.itemsize)
        start = view.get("byteOffset", 0) + offset
        return np.ndarray((count, width), dtype, self.bin, start, (stride, dtype.itemsize)).astype(
            np.float64
        )

    def roles(self) -> dict[int, str]:
        """Map accessor index → its role: POSITION, NORMAL, indices, target:POSITION, IBM…"""
        roles: dict[int, str] = {}
        for mesh in self.json.get("meshes", []):
            for prim in mesh["primitives"]:
                for name, acc in prim["attributes"].items():
                    roles[acc] = name
                if "indices" in prim:
                    roles[prim["indices"]] = "indices"
                for target in prim.get("targets", []):
                    for name, acc in target.items():
                        roles[acc] = f"target:{name}"
        for skin in self.json.get("skins", []):
            if "inverseBindMatrices" in skin:
                roles[skin["inverseBindMatrices"]] = "IBM"
        return roles


def assert_json_close(a: Any, b: Any, where: str = "$", tol: float = JSON_FLOAT_TOL) -> None:
    """Exact on structure, strings, ints and booleans; floats within ``tol``."""
    __tracebackhide__ = True
    if isinstance(a, dict):
        assert isinstance(b, dict) and list(a) == list(b), f"{where}: keys {list(a)} != {b!r}"
        for key in a:
            assert_json_close(a[key], b[key], f"{where}.{key}", tol)
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), f"{where}: lengths differ"
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            assert_json_close(x, y, f"{where}[{i}]", tol)
    elif isinstance(a, float) or isinstance(b, float):
        assert isinstance(b, int | float) and not isinstance(b, bool), f"{where}: {a!r} {b!r}"
        assert abs(a - b) <= tol, f"{where}: {a!r} != {b!r} (tolerance {tol})"
    else:
        assert a == b, f"{where}: {a!r} != {b!r}"


def _dense_weights(glb: Glb, prim: dict[str, Any], n_joints: int) -> np.ndarray:
    joints, _ = glb.accessor(prim["attributes"]["JOINTS_0"])
    weights, _ = glb.accessor(prim["attributes"]["WEIGHTS_0"])
    dense = np.zeros((joints.shape[0], n_joints))
    rows = np.repeat(np.arange(joints.shape[0]), joints.shape[1])
    np.add.at(dense, (rows, joints.astype(int).ravel()), weights.ravel())
    return dense


def assert_glb_equivalent(built: Path, committed: Path) -> None:
    """Assert the two GLB files describe the same character within the module's tolerances."""
    __tracebackhide__ = True
    new, old = Glb(built), Glb(committed)
    assert_json_close(new.json, old.json)
    assert len(new.bin) == len(old.bin)
    roles = old.roles()
    skip = {"JOINTS_0", "WEIGHTS_0"}  # compared as the dense weight matrix below
    for index, role in roles.items():
        if role in skip:
            continue
        a, kind = new.accessor(index)
        b, _ = old.accessor(index)
        step = 1.0 / _NORMALISE.get(kind, np.inf) + 1e-6
        tol = {
            "POSITION": POSITION_TOL,
            "target:POSITION": POSITION_TOL,
            "NORMAL": NORMAL_TOL,
            "target:NORMAL": NORMAL_TOL,
            "IBM": MATRIX_TOL,
            "indices": 0.0,
        }.get(role, max(OTHER_TOL, step if np.isfinite(step) else 0.0))
        worst = float(np.max(np.abs(a - b))) if a.size else 0.0
        assert worst <= tol, f"accessor {index} ({role}) differs by {worst:.3g} > {tol:.3g}"
    n_joints = max(len(s["joints"]) for s in old.json.get("skins", [{"joints": [0]}]))
    for m, mesh in enumerate(old.json.get("meshes", [])):
        for p, prim in enumerate(mesh["primitives"]):
            if "JOINTS_0" not in prim["attributes"]:
                continue
            a = _dense_weights(new, prim, n_joints)
            b = _dense_weights(old, prim, n_joints)
            worst = float(np.max(np.abs(a - b)))
            assert worst <= 1 / 255 + 1e-6, f"meshes[{m}].primitives[{p}] weights: {worst:.3g}"


@pytest.fixture(scope="module")
def fresh_builds(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    from tools.character_builder import build_character

    first = tmp_path_factory.mktemp("build1")
    second = tmp_path_factory.mktemp("build2")
    build_character(first)
    build_character(second)
    return first, second


def _files(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file())


@pytest.mark.slow
def test_two_builds_in_one_environment_are_byte_identical(fresh_builds):
    first, second = fresh_builds
    assert _files(first) == _files(second)
    for name in _files(first):
        assert (first / name).read_bytes() == (second / name).read_bytes(), name


@pytest.mark.slow
def test_a_fresh_build_has_the_committed_files(fresh_builds):
    assert _files(fresh_builds[0]) == _files(ADA)


@pytest.mark.slow
def test_the_committed_model_equals_a_fresh_build_within_tolerance(fresh_builds):
    assert_glb_equivalent(fresh_builds[0] / "ada.glb", ADA / "ada.glb")


@pytest.mark.slow
def test_the_committed_clips_equal_a_fresh_build_within_tolerance(fresh_builds):
    for clip in sorted((fresh_builds[0] / "clips").iterdir()):
        built = json.loads(clip.read_text(encoding="utf-8"))
        committed = json.loads((ADA / "clips" / clip.name).read_text(encoding="utf-8"))
        assert_json_close(built, committed, clip.name, tol=CLIP_TOL)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["character.toml", "behaviour.xml", "README.md"])
def test_the_committed_text_files_equal_a_fresh_build(fresh_builds, name):
    built = (fresh_builds[0] / name).read_text(encoding="utf-8")
    assert built == (ADA / name).read_text(encoding="utf-8")


# The comparator itself must be able to fail: each row perturbs one thing in a copy.
def _perturbed_copy(tmp_path: Path, change: str) -> Path:
    glb = Glb(ADA / "ada.glb")
    doc, binary = glb.json, bytearray(glb.bin)
    roles = glb.roles()
    if change == "rename a node":
        doc["nodes"][3]["name"] += "_x"
    elif change == "move a vertex 0.1 mm":
        index = next(i for i, r in roles.items() if r == "POSITION")
        acc = doc["accessors"][index]
        view = doc["bufferViews"][acc["bufferView"]]
        at = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
        (x,) = struct.unpack_from("<f", binary, at)
        struct.pack_into("<f", binary, at, x + 1e-4)
    elif change == "swap two triangle indices":
        index = next(i for i, r in roles.items() if r == "indices")
        acc = doc["accessors"][index]
        view = doc["bufferViews"][acc["bufferView"]]
        at = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
        size = np.dtype(_DTYPES[acc["componentType"]]).itemsize
        binary[at : at + size], binary[at + size : at + 2 * size] = (
            binary[at + size : at + 2 * size],
            binary[at : at + size],
        )
    text = json.dumps(doc, separators=(",", ":")).encode()
    text += b" " * (-len(text) % 4)
    out = tmp_path / "ada.glb"
    body = struct.pack("<II", len(text), 0x4E4F534A) + text
    body += struct.pack("<II", len(binary), 0x004E4942) + bytes(binary)
    out.write_bytes(struct.pack("<III", 0x46546C67, 2, 12 + len(body)) + body)
    return out


def test_the_comparator_accepts_an_identical_copy(tmp_path):
    assert_glb_equivalent(_perturbed_copy(tmp_path, "none"), ADA / "ada.glb")


@pytest.mark.parametrize(
    "change", ["rename a node", "move a vertex 0.1 mm", "swap two triangle indices"]
)
def test_the_comparator_finds_a_real_difference(tmp_path, change):
    with pytest.raises(AssertionError):
        assert_glb_equivalent(_perturbed_copy(tmp_path, change), ADA / "ada.glb")
