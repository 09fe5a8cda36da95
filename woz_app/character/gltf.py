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
from woz_app.character.humanoid import guess_humanoid
from woz_app.character.model import (
    Animation,
    AnimationChannel,
    Character,
    Material,
    MeshNode,
    MorphTarget,
    Primitive,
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
    ext = doc.extensions
    fmt = "vrm1" if "VRMC_vrm" in ext else "vrm0" if "VRM" in ext else "gltf"
    warnings = doc.warnings
    skeleton_parts = _nodes(doc)
    names, parents, trs = skeleton_parts
    skins, joint_order = _skins(doc, len(names))
    humanoid: dict[str, int]
    if fmt == "vrm1":
        humanoid = vrm.humanoid_v1(doc, len(names), warnings)
    elif fmt == "vrm0":
        humanoid = vrm.humanoid_v0(doc, len(names), warnings)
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
    meshes = _meshes(doc, names, skins, len(materials), warnings)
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


def _scene_nodes(doc: GltfDocument, n: int, parents: IntArray | None = None) -> set[int]:
    scenes = doc.items("scenes")
    idx = doc.json.get("scene", 0)
    if not scenes:
        return set(range(n))
    scene = doc.item("scenes", idx, "'scene'")
    out: set[int] = set()
    stack = [int(c) for c in scene.get("nodes", []) or []]
    nodes = doc.items("nodes")
    while stack:
        k = stack.pop()
        if not 0 <= k < n:
            raise CharacterError(f"{doc.path}: scene refers to node {k}, but there are {n}")
        if k in out:
            continue
        out.add(k)
        stack.extend(int(c) for c in nodes[k].get("children", []) or [])
    return out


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


# ---------------------------------------------------------------------- meshes
def _meshes(
    doc: GltfDocument,
    names: list[str],
    skins: list[Skin],
    n_materials: int,
    warnings: list[str],
) -> list[MeshNode]:
    nodes = doc.items("nodes")
    in_scene = _scene_nodes(doc, len(nodes))
    out: list[MeshNode] = []
    for ni, node in enumerate(nodes):
        if "mesh" not in node or ni not in in_scene:
            continue
        mesh_index = node["mesh"]
        mesh = doc.item("meshes", mesh_index, f"nodes[{ni}].mesh")
        skin_index = node.get("skin")
        if skin_index is not None and not (
            isinstance(skin_index, int) and 0 <= skin_index < len(skins)
        ):
            raise CharacterError(
                f"{doc.path}: nodes[{ni}].skin refers to skins[{skin_index}], "
                f"but there are {len(skins)}"
            )
        n_joints = len(skins[skin_index].joints) if skin_index is not None else 0
        prims: list[Primitive] = []
        n_targets = -1
        for pi, prim in enumerate(mesh.get("primitives", []) or []):
            where = f"meshes[{mesh_index}].primitives[{pi}]"
            p = _primitive(doc, prim, where, n_joints, n_materials, warnings)
            if p is None:
                continue
            if n_targets >= 0 and len(p.targets) != n_targets:
                warnings.append(
                    f"{where}: {len(p.targets)} targets, other primitives have "
                    f"{n_targets}; extra targets ignored"
                )
            n_targets = max(n_targets, len(p.targets))
            prims.append(p)
        n_targets = max(n_targets, 0)
        skinned = skin_index is not None and all(p.joints is not None for p in prims)
        if skin_index is not None and not skinned:
            warnings.append(f"nodes[{ni}]: skin without JOINTS_0/WEIGHTS_0; drawn rigidly")
        target_names = _target_names(mesh, n_targets)
        weights = np.zeros(n_targets)
        default = node.get("weights", mesh.get("weights"))
        if isinstance(default, list):
            vals = np.asarray(default[:n_targets], dtype=np.float64)
            weights[: vals.size] = vals
        out.append(
            MeshNode(
                name=str(mesh.get("name") or names[ni]),
                node=ni,
                mesh=int(mesh_index),
                skin=skin_index if skinned else None,
                primitives=tuple(prims),
                target_names=target_names,
                default_weights=weights,
            )
        )
    return out


def _target_names(mesh: dict[str, Any], n_targets: int) -> tuple[str, ...]:
    candidates: list[Any] = [(mesh.get("extras") or {}).get("targetNames")]
    for prim in mesh.get("primitives", []) or []:
        candidates.append((prim.get("extras") or {}).get("targetNames"))
    for names in candidates:
        if isinstance(names, list) and len(names) >= n_targets and n_targets:
            picked = [str(x) for x in names[:n_targets]]
            # unique, keeping duplicates apart
            seen: dict[str, int] = {}
            out = []
            for k, nm in enumerate(picked):
                out.append(nm if nm not in seen else f"{nm}_{k}")
                seen[nm] = k
            return tuple(out)
    return tuple(f"morph_{k}" for k in range(n_targets))


def _triangles(mode: int, idx: np.ndarray[Any, Any]) -> np.ndarray[Any, Any] | None:
    if mode == 4:
        m = idx.size // 3
        return idx[: m * 3].reshape(m, 3)
    if mode == 5:  # strip
        if idx.size < 3:
            return np.zeros((0, 3), dtype=idx.dtype)
        k = np.arange(idx.size - 2)
        tri = np.stack([idx[k], idx[k + 1], idx[k + 2]], axis=1)
        odd = k % 2 == 1
        tri[odd] = tri[odd][:, [1, 0, 2]]
        return tri
    if mode == 6:  # fan
        if idx.size < 3:
            return np.zeros((0, 3), dtype=idx.dtype)
        k = np.arange(1, idx.size - 1)
        return np.stack([np.full(k.size, idx[0]), idx[k], idx[k + 1]], axis=1)
    return None


def _primitive(
    doc: GltfDocument,
    prim: dict[str, Any],
    where: str,
    n_joints: int,
    n_materials: int,
    warnings: list[str],
) -> Primitive | None:
    if "extensions" in prim and "KHR_draco_mesh_compression" in (prim["extensions"] or {}):
        raise CharacterError(f"{doc.path}: {where} uses Draco compression (not supported)")
    attrs = prim.get("attributes") or {}
    if "POSITION" not in attrs:
        warnings.append(f"{where} has no POSITION; skipped")
        return None
    pos = doc.accessor(attrs["POSITION"], f"{where}.POSITION").astype(np.float32)
    n = pos.shape[0]

    def attr(name: str, width: int) -> np.ndarray[Any, Any] | None:
        if name not in attrs:
            return None
        a = doc.accessor(attrs[name], f"{where}.{name}")
        if a.shape[0] != n:
            raise CharacterError(
                f"{doc.path}: {where}.{name} has {a.shape[0]} items, POSITION has {n}"
            )
        return a[:, :width]

    normals = attr("NORMAL", 3)
    if normals is not None:
        normals = normals.astype(np.float32)
        ln = np.linalg.norm(normals, axis=1, keepdims=True)
        normals = (normals / np.where(ln > 1e-12, ln, 1.0)).astype(np.float32)
    mat = prim.get("material")
    if mat is not None and not (isinstance(mat, int) and 0 <= mat < n_materials):
        warnings.append(f"{where}.material {mat} out of range; default material used")
        mat = None
    uvs = attr("TEXCOORD_0", 2)
    colors = attr("COLOR_0", 4)
    if colors is not None:
        if colors.dtype.kind != "f":
            colors = colors.astype(np.float32)
        if colors.shape[1] == 3:
            colors = np.concatenate([colors, np.ones((n, 1), np.float32)], axis=1)
    joints = weights = None
    sets = 0
    while f"JOINTS_{sets}" in attrs and f"WEIGHTS_{sets}" in attrs:
        sets += 1
    if sets and n_joints:
        joints = np.concatenate(
            [attr(f"JOINTS_{k}", 4) for k in range(sets)],
            axis=1,
        ).astype(np.intp)
        weights = np.concatenate(
            [attr(f"WEIGHTS_{k}", 4) for k in range(sets)],
            axis=1,
        ).astype(np.float32)
        bad = (joints >= n_joints) | (joints < 0)
        if np.any(bad & (weights > 0)):
            warnings.append(
                f"{where}: JOINTS refer past the skin's {n_joints} joints; "
                "those influences are dropped"
            )
        weights[bad] = 0.0
        joints[bad] = 0
        weights = np.maximum(weights, 0.0)
        total = weights.sum(axis=1, keepdims=True)
        empty = total[:, 0] <= 1e-8
        if np.any(empty):
            warnings.append(
                f"{where}: {int(empty.sum())} vertices have no skin weight; "
                "bound to the skin's first joint"
            )
            weights[empty, 0] = 1.0
            total[empty] = 1.0
        weights = (weights / total).astype(np.float32)
    mode = int(prim.get("mode", 4))
    if "indices" in prim:
        idx = doc.accessor(prim["indices"], f"{where}.indices").reshape(-1).astype(np.int64)
        if idx.size and (idx.max() >= n or idx.min() < 0):
            raise CharacterError(f"{doc.path}: {where}.indices refer past its {n} vertices")
    else:
        idx = np.arange(n, dtype=np.int64)
    tris = _triangles(mode, idx)
    if tris is None:
        warnings.append(f"{where}: mode {mode} (points/lines) is not drawn")
        tris = np.zeros((0, 3), dtype=np.int64)
    targets: list[MorphTarget] = []
    for ti, target in enumerate(prim.get("targets", []) or []):
        tw = f"{where}.targets[{ti}]"
        dp = doc.accessor(target["POSITION"], tw + ".POSITION") if "POSITION" in target else None
        dn = doc.accessor(target["NORMAL"], tw + ".NORMAL") if "NORMAL" in target else None
        for arr, what in ((dp, "POSITION"), (dn, "NORMAL")):
            if arr is not None and arr.shape != (n, 3):
                raise CharacterError(
                    f"{doc.path}: {tw}.{what} has shape {arr.shape}, expected ({n}, 3)"
                )
        targets.append(
            MorphTarget(
                positions=np.zeros((n, 3), np.float32) if dp is None else dp.astype(np.float32),
                normals=None if dn is None else dn.astype(np.float32),
            )
        )
    return Primitive(
        positions=np.ascontiguousarray(pos, dtype=np.float32),
        normals=normals,
        uvs=None if uvs is None else uvs.astype(np.float32),
        colors=None if colors is None else colors.astype(np.float32),
        joints=joints,
        weights=weights,
        indices=np.ascontiguousarray(tris, dtype=np.uint32),
        material=mat,
        targets=tuple(targets),
    )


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
