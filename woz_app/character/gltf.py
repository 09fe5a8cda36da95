"""The one loader for glTF 2.0 and VRM 1.0 / 0.x models: :func:`load_model`.

What it reads (formats.md §1–2): nodes (TRS, or ``matrix`` decomposed), every skin (joint
order ≠ node order, no ``skeleton``, several skins), meshes and primitives (triangles, strips,
fans; ``JOINTS_n``/``WEIGHTS_n`` sets; normalised integers; sparse accessors), morph targets
with names, materials with base colour factors/textures and alpha modes, animations (raw sampler
data), and the VRM extensions (:mod:`woz_app.character.vrm`).  Rigs that are not VRM get a
humanoid map from their joint names (:mod:`woz_app.character.humanoid`).

VRM 0.x faces −Z: its skeleton gets ``root_matrix`` = 180° about +Y so that the character faces
+Z in character space, as three-vrm's ``rotateVRM0`` does; outputs in the file's own space undo
it with ``Character.file_from_character``.

Broken input raises :class:`~woz_app.character.errors.CharacterError` with a message naming the
file and field; survivable problems are appended to ``Character.warnings``.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import numpy as np

from woz_app.character import vrm
from woz_app.character.container import GltfDocument
from woz_app.character.errors import CharacterError
from woz_app.character.gltf_mesh import read_meshes
from woz_app.character.humanoid import guess_humanoid
from woz_app.character.model import (
    Animation,
    AnimationChannel,
    Character,
    Material,
    Skin,
    Texture,
)
from woz_app.character.quat import FloatArray, IntArray, decompose_matrix
from woz_app.character.skeleton import Skeleton

__all__ = ["load_model"]

_log = logging.getLogger(__name__)

VRM0_ROOT = np.diag([-1.0, 1.0, -1.0, 1.0])
"""The 180° turn about +Y that makes a VRM 0.x model face +Z."""


def load_model(path: Path | str) -> Character:
    """Load a ``.gltf``, ``.glb``, ``.vrm`` (1.0 or 0.x) or ``.vrma`` file.

    Raises
    ------
    CharacterError
        The file is not valid glTF 2.0 / VRM (message names the file and what is wrong).
    CharacterFileError
        The file or a buffer/image it refers to cannot be read.
    """
    doc = GltfDocument(Path(path))
    try:
        return _load(doc)
    except CharacterError:
        raise
    except (KeyError, TypeError, ValueError, IndexError, AttributeError, OverflowError) as exc:
        # JSON of the wrong shape somewhere no check names it: still a clear, non-crash error
        raise CharacterError(f"{doc.path}: malformed glTF ({type(exc).__name__}: {exc})") from exc


def _load(doc: GltfDocument) -> Character:
    ext = doc.extensions
    fmt = (
        "vrm1"
        if "VRMC_vrm" in ext
        else "vrm0"
        if "VRM" in ext
        else "vrma"
        if "VRMC_vrm_animation" in ext
        else "gltf"
    )
    warnings = doc.warnings
    skeleton_parts = _nodes(doc)
    names, parents, trs = skeleton_parts
    skins, joint_order = _skins(doc, len(names))
    humanoid: dict[str, int]
    if fmt == "vrm1":
        humanoid = vrm.humanoid_v1(doc, len(names), warnings)
    elif fmt == "vrm0":
        humanoid = vrm.humanoid_v0(doc, len(names), warnings)
    elif fmt == "vrma":
        humanoid = vrm.humanoid_vrma(doc, len(names), warnings)
    else:
        humanoid = _guess(names, parents, joint_order)
    skeleton = Skeleton(
        names,
        parents,
        trs[0],
        trs[1],
        trs[2],
        joints=joint_order,
        humanoid=humanoid,
        root_matrix=VRM0_ROOT if fmt == "vrm0" else None,
    )
    materials = _materials(doc, warnings)
    meshes = read_meshes(doc, names, skins, [m.texcoord for m in materials], warnings)
    animations = _animations(doc, len(names), warnings)
    meta, expressions, look_at = vrm.read_vrm(doc, fmt, meshes, warnings)
    name = str(meta.get("name") or meta.get("title") or doc.path.stem)
    for w in warnings:
        _log.info("%s: %s", doc.path, w)
    return Character(
        name=name,
        path=doc.path,
        format=fmt,
        skeleton=skeleton,
        skins=tuple(skins),
        meshes=tuple(meshes),
        materials=tuple(materials),
        expressions=expressions,
        look_at=look_at,
        animations=tuple(animations),
        meta=meta,
        warnings=warnings,
    )


# ---------------------------------------------------------------------- nodes
def _nodes(doc: GltfDocument) -> tuple[list[str], IntArray, tuple[FloatArray, ...]]:
    nodes = doc.items("nodes")
    n = len(nodes)
    parents = np.full(n, -1, dtype=np.intp)
    t = np.zeros((n, 3))
    r = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
    s = np.ones((n, 3))
    names: list[str] = []
    used: set[str] = set()
    for i, node in enumerate(nodes):
        base = str(node.get("name") or f"node_{i}")
        name = base if base not in used else f"{base}_{i}"
        used.add(name)
        names.append(name)
        for c in node.get("children", []) or []:
            if not isinstance(c, int) or not 0 <= c < n:
                raise CharacterError(
                    f"{doc.path}: nodes[{i}].children refers to node {c}, but there are {n}"
                )
            if parents[c] >= 0:
                raise CharacterError(f"{doc.path}: node {c} has two parents")
            parents[c] = i
        try:
            if "matrix" in node:
                m = np.asarray(node["matrix"], dtype=np.float64).reshape(4, 4).T
                t[i], r[i], s[i] = decompose_matrix(m)
            else:
                t[i] = np.asarray(node.get("translation", [0, 0, 0]), dtype=np.float64)
                r[i] = np.asarray(node.get("rotation", [0, 0, 0, 1]), dtype=np.float64)
                s[i] = np.asarray(node.get("scale", [1, 1, 1]), dtype=np.float64)
        except (ValueError, TypeError) as exc:
            raise CharacterError(f"{doc.path}: nodes[{i}] has a malformed transform") from exc
    return names, parents, (t, r, s)


def _guess(names: list[str], parents: IntArray, joints: list[int]) -> dict[str, int]:
    """Guess the humanoid of a plain glTF rig from its joint names (hierarchy order)."""
    pool = set(joints or range(len(names)))
    depth = np.zeros(len(names), dtype=np.intp)
    for i in range(len(names)):
        j, d = int(parents[i]), 0
        while j >= 0 and d <= len(names):
            j, d = int(parents[j]), d + 1
        depth[i] = d
    order = sorted(pool, key=lambda i: (int(depth[i]), i))
    pos = {node: k for k, node in enumerate(order)}
    sub_parents = []
    for node in order:
        p = int(parents[node])
        while p >= 0 and p not in pos:
            p = int(parents[p])
        sub_parents.append(pos[p] if p >= 0 else -1)
    found = guess_humanoid([names[i] for i in order], sub_parents)
    index = {n: i for i, n in enumerate(names)}
    return {bone: index[joint] for bone, joint in found.items()}


# ---------------------------------------------------------------------- skins
def _skins(doc: GltfDocument, n_nodes: int) -> tuple[list[Skin], list[int]]:
    skins: list[Skin] = []
    order: list[int] = []
    seen: set[int] = set()
    for si, skin in enumerate(doc.items("skins")):
        joints = skin.get("joints", [])
        if not isinstance(joints, list) or not joints:
            raise CharacterError(f"{doc.path}: skins[{si}].joints is missing or empty")
        for j in joints:
            if not isinstance(j, int) or not 0 <= j < n_nodes:
                raise CharacterError(
                    f"{doc.path}: skins[{si}].joints refers to node {j}, but there are {n_nodes}"
                )
        if "inverseBindMatrices" in skin:
            ibm = doc.accessor(skin["inverseBindMatrices"], f"skins[{si}].inverseBindMatrices")
            if ibm.shape[1] != 16 or ibm.shape[0] < len(joints):
                raise CharacterError(
                    f"{doc.path}: skins[{si}].inverseBindMatrices must be {len(joints)} MAT4"
                )
            mats = ibm[: len(joints)].astype(np.float64).reshape(-1, 4, 4).transpose(0, 2, 1)
        else:
            mats = np.tile(np.eye(4), (len(joints), 1, 1))
        skins.append(
            Skin(
                str(skin.get("name") or f"skin_{si}"),
                np.asarray(joints, dtype=np.intp),
                np.ascontiguousarray(mats),
            )
        )
        for j in joints:
            if j not in seen:
                seen.add(j)
                order.append(j)
    return skins, order


# ---------------------------------------------------------------------- materials
def _materials(doc: GltfDocument, warnings: list[str]) -> list[Material]:
    out: list[Material] = []
    textures = doc.items("textures")
    cache: dict[int, Texture | None] = {}

    def texture(ref: Any, where: str) -> tuple[Texture | None, int]:
        if not isinstance(ref, dict) or not isinstance(ref.get("index"), int):
            return None, 0
        ti = int(ref["index"])
        coord = int(ref.get("texCoord", 0))
        if ti in cache:
            return cache[ti], coord
        if not 0 <= ti < len(textures):
            warnings.append(f"{where} refers to textures[{ti}], which does not exist")
            cache[ti] = None
            return None, coord
        src = textures[ti].get("source")
        if not isinstance(src, int):
            src = next(
                (
                    e.get("source")
                    for e in (textures[ti].get("extensions") or {}).values()
                    if isinstance(e, dict) and isinstance(e.get("source"), int)
                ),
                None,
            )
        tex = None
        if isinstance(src, int):
            try:
                data, mime = doc.image_bytes(src)
                tex = Texture(
                    str(doc.items("images")[src].get("name") or f"image_{src}"), data, mime
                )
            except CharacterError as exc:
                warnings.append(f"texture {ti} not loaded: {exc}")
        cache[ti] = tex
        return tex, coord

    for mi, mat in enumerate(doc.items("materials")):
        pbr = mat.get("pbrMetallicRoughness") or {}
        tex, coord = texture(pbr.get("baseColorTexture"), f"materials[{mi}]")
        factor = [float(x) for x in (pbr.get("baseColorFactor") or [1, 1, 1, 1])][:4]
        emissive = [float(x) for x in (mat.get("emissiveFactor") or [0, 0, 0])][:3]
        mode = str(mat.get("alphaMode", "OPAQUE")).upper()
        if mode not in ("OPAQUE", "MASK", "BLEND"):
            warnings.append(f"materials[{mi}].alphaMode {mode!r} unknown; using OPAQUE")
            mode = "OPAQUE"
        out.append(
            Material(
                name=str(mat.get("name") or f"material_{mi}"),
                base_color_factor=(factor[0], factor[1], factor[2], factor[3]),
                base_color_texture=tex,
                texcoord=coord,
                metallic_factor=float(pbr.get("metallicFactor", 1.0)),
                roughness_factor=float(pbr.get("roughnessFactor", 1.0)),
                emissive_factor=(emissive[0], emissive[1], emissive[2]),
                alpha_mode=mode,
                alpha_cutoff=float(mat.get("alphaCutoff", 0.5)),
                double_sided=bool(mat.get("doubleSided", False)),
                unlit="KHR_materials_unlit" in (mat.get("extensions") or {}),
            )
        )
    return out


# ---------------------------------------------------------------------- animations
def _animations(doc: GltfDocument, n_nodes: int, warnings: list[str]) -> list[Animation]:
    out: list[Animation] = []
    used: set[str] = set()
    for ai, anim in enumerate(doc.items("animations")):
        base = str(anim.get("name") or f"animation_{ai}")
        name = base if base not in used else f"{base}_{ai}"
        used.add(name)
        samplers = anim.get("samplers", []) or []
        channels: list[AnimationChannel] = []
        for ci, ch in enumerate(anim.get("channels", []) or []):
            where = f"animations[{ai}].channels[{ci}]"
            target = ch.get("target") or {}
            node = target.get("node")
            path = target.get("path")
            if node is None:
                continue
            if not isinstance(node, int) or not 0 <= node < n_nodes:
                raise CharacterError(
                    f"{doc.path}: {where} targets node {node}, but there are {n_nodes}"
                )
            if path not in ("translation", "rotation", "scale", "weights"):
                warnings.append(f"{where}: path {path!r} not supported; ignored")
                continue
            si = ch.get("sampler")
            if not isinstance(si, int) or not 0 <= si < len(samplers):
                raise CharacterError(f"{doc.path}: {where}.sampler {si} out of range")
            sampler = samplers[si]
            interp = str(sampler.get("interpolation", "LINEAR")).upper()
            if interp not in ("LINEAR", "STEP", "CUBICSPLINE"):
                raise CharacterError(f"{doc.path}: {where}: interpolation {interp!r} unknown")
            times = doc.accessor(sampler.get("input"), where + " input").reshape(-1)
            times = times.astype(np.float64)
            values = doc.accessor(sampler.get("output"), where + " output").astype(np.float64)
            k = times.size
            if k == 0:
                continue
            if np.any(np.diff(times) < 0):
                raise CharacterError(f"{doc.path}: {where}: input times decrease")
            per_key = values.size // (k * (3 if interp == "CUBICSPLINE" else 1))
            if per_key == 0 or values.size != per_key * k * (3 if interp == "CUBICSPLINE" else 1):
                raise CharacterError(
                    f"{doc.path}: {where}: output has {values.size} values, "
                    f"which does not fit {k} keys"
                )
            vals = (
                values.reshape(k, 3, per_key)
                if interp == "CUBICSPLINE"
                else values.reshape(k, per_key)
            )
            channels.append(AnimationChannel(node, str(path), times, vals, interp))
        duration = max((float(c.times[-1]) for c in channels), default=0.0)
        out.append(Animation(name, tuple(channels), duration))
    return out
