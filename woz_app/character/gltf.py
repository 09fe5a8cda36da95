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
from woz_app.character.container import GltfDocument, describe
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
from woz_app.character.mtoon import read_mtoon
from woz_app.character.node_constraints import read_node_constraints
from woz_app.character.skeleton import Skeleton, node_depths
from woz_app.character.spring_bones import read_spring_bones
from woz_app.character.units import apply_units
from woz_app.errors import InputLimitError, WozError
from woz_app.motion import quat
from woz_app.motion.arrays import FloatArray, IntArray

__all__ = ["load_model"]

_log = logging.getLogger(__name__)

VRM0_ROOT = np.diag([-1.0, 1.0, -1.0, 1.0])
"""The 180° turn about +Y that makes a VRM 0.x model face +Z."""


def load_model(path: Path | str) -> Character:
    """Load a ``.gltf``, ``.glb``, ``.vrm`` (1.0 or 0.x) or ``.vrma`` file.

    Every number is validated (finite, within ``max_coordinate``; times within
    ``max_duration_s``; rotations unit quaternions, normalised when slightly off) and every
    count checked against :mod:`woz_app.limits` before anything is allocated.

    Raises
    ------
    CharacterError
        The file is not valid glTF 2.0 / VRM (message names the file and what is wrong).
    CharacterFileError
        The file or a buffer/image it refers to cannot be read.
    InputLimitError
        A size, count, depth or magnitude is beyond its limit (the message says how to raise
        it).
    OutsideFolderError
        A buffer or image URI names a file outside the model's folder.
    """
    doc = GltfDocument(Path(path))
    try:
        return _load(doc)
    except WozError:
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
    try:
        skeleton = Skeleton(
            names,
            parents,
            trs[0],
            trs[1],
            trs[2],
            joints=joint_order,
            humanoid=humanoid,
            root_matrix=VRM0_ROOT if fmt == "vrm0" else None,
            limits=doc.limits,
        )
    except (CharacterError, InputLimitError) as exc:
        raise type(exc)(f"{doc.path}: {exc}") from None
    materials = _materials(doc, warnings)
    meshes = read_meshes(doc, names, skins, [m.texcoord for m in materials], warnings)
    animations = _animations(doc, len(names), warnings)
    meta, expressions, look_at = vrm.read_vrm(doc, fmt, meshes, warnings)
    springs = read_spring_bones(doc.extensions, fmt, doc.items("nodes"), parents, warnings)
    constraints = read_node_constraints(doc.items("nodes"), parents, warnings, limits=doc.limits)
    name = str(meta.get("name") or meta.get("title") or doc.path.stem)
    for w in warnings:
        _log.info("%s: %s", doc.path, w)
    character = Character(
        name=name,
        path=doc.path,
        format=fmt,
        skeleton=skeleton,
        skins=tuple(skins),
        meshes=tuple(meshes),
        materials=tuple(materials),
        expressions=expressions,
        look_at=look_at,
        spring_bones=springs,
        constraints=constraints,
        animations=tuple(animations),
        meta=meta,
        warnings=warnings,
    )
    if fmt == "vrma":  # a clip, metres by its specification: nothing to draw or frame
        return character
    return apply_units(character)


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
        where = f"nodes[{i}]"
        raw_name = node.get("name")
        name = raw_name if isinstance(raw_name, str) and raw_name else f"node_{i}"
        while name in used:
            name = f"{name}_{i}"
        used.add(name)
        names.append(name)
        children = node.get("children", []) or []
        if not isinstance(children, list):
            raise doc.error(f"{where}.children must be an array of node indices")
        for c in children:
            if isinstance(c, bool) or not isinstance(c, int) or not 0 <= c < n:
                shown = c if isinstance(c, int) else describe(c)
                raise doc.error(f"{where}.children refers to node {shown}, but there are {n}")
            if parents[c] >= 0:
                raise doc.error(f"node {c} has two parents")
            parents[c] = i
        if "matrix" in node:
            m = np.asarray(doc.numbers(node["matrix"], f"{where}.matrix", 16)).reshape(4, 4).T
            t[i], r[i], s[i] = quat.decompose_matrix(m)
            continue
        if "translation" in node:
            t[i] = doc.numbers(node["translation"], f"{where}.translation", 3)
        if "rotation" in node:
            q = np.asarray(doc.numbers(node["rotation"], f"{where}.rotation", 4))
            r[i] = doc.unit_quaternions(q, f"{where}.rotation")
        if "scale" in node:
            s[i] = doc.numbers(node["scale"], f"{where}.scale", 3)
    return names, parents, (t, r, s)


def _guess(names: list[str], parents: IntArray, joints: list[int]) -> dict[str, int]:
    """Guess the humanoid of a plain glTF rig from its joint names (hierarchy order).

    Linear in the number of nodes: one pass for the depths, one over the nodes in depth order
    for each joint's nearest joint ancestor.
    """
    n = len(names)
    pool = np.zeros(n, dtype=bool)
    pool[list(joints) if joints else slice(None)] = True
    depth = node_depths(parents)
    by_depth = np.argsort(depth, kind="stable")  # parents before children, then node order
    order = [int(i) for i in by_depth if pool[i]]
    pos = np.full(n, -1, dtype=np.intp)
    pos[order] = np.arange(len(order))
    # nearest ancestor in the pool, filled parents-first
    nearest = np.full(n, -1, dtype=np.intp)
    for node in by_depth:
        p = int(parents[node])
        if p >= 0:
            nearest[node] = p if pool[p] else nearest[p]
    sub_parents = [int(pos[nearest[node]]) if nearest[node] >= 0 else -1 for node in order]
    found = guess_humanoid([names[i] for i in order], sub_parents)
    index = {name: i for i, name in enumerate(names)}
    return {bone: index[joint] for bone, joint in found.items()}


# ---------------------------------------------------------------------- skins
def _skins(doc: GltfDocument, n_nodes: int) -> tuple[list[Skin], list[int]]:
    skins: list[Skin] = []
    order: list[int] = []
    seen: set[int] = set()
    total = 0
    for si, skin in enumerate(doc.items("skins")):
        where = f"skins[{si}]"
        joints = skin.get("joints", [])
        if not isinstance(joints, list) or not joints:
            raise doc.error(f"{where}.joints is missing or empty")
        total += len(joints)  # each joint of each skin gets a 4×4 matrix
        if total > doc.limits.max_nodes:
            raise doc.limit_error(
                f"{where}: the skins list {total} joints or more in all", "max_nodes"
            )
        for j in joints:
            if isinstance(j, bool) or not isinstance(j, int) or not 0 <= j < n_nodes:
                shown = j if isinstance(j, int) else describe(j)
                raise doc.error(f"{where}.joints refers to node {shown}, but there are {n_nodes}")
        if "skeleton" in skin:
            doc.item("nodes", skin["skeleton"], f"{where}.skeleton")
        if "inverseBindMatrices" in skin:
            ibm = doc.accessor(skin["inverseBindMatrices"], f"{where}.inverseBindMatrices")
            if ibm.shape[1] != 16 or ibm.shape[0] < len(joints):
                raise doc.error(f"{where}.inverseBindMatrices must be {len(joints)} MAT4")
            mats = ibm[: len(joints)].astype(np.float64).reshape(-1, 4, 4).transpose(0, 2, 1)
        else:
            mats = np.tile(np.eye(4), (len(joints), 1, 1))
        raw_name = skin.get("name")
        skins.append(
            Skin(
                raw_name if isinstance(raw_name, str) and raw_name else f"skin_{si}",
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
def _object(doc: GltfDocument, value: Any, where: str) -> dict[str, Any]:
    """``value`` if it is a JSON object, ``{}`` if absent; anything else is an error."""
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise doc.error(f"{where} must be an object, not {describe(value)}")
    return value


def _materials(doc: GltfDocument, warnings: list[str]) -> list[Material]:
    out: list[Material] = []
    textures = doc.items("textures")
    cache: dict[int, Texture | None] = {}

    def texture(ref: Any, where: str) -> tuple[Texture | None, int]:
        if not isinstance(ref, dict) or not isinstance(ref.get("index"), int):
            return None, 0
        ti = int(ref["index"])
        coord = doc.integer(ref.get("texCoord", 0), f"{where}.texCoord", maximum=31)
        if ti in cache:
            return cache[ti], coord
        if not 0 <= ti < len(textures):
            warnings.append(f"{where} refers to textures[{ti}], which does not exist")
            cache[ti] = None
            return None, coord
        src = textures[ti].get("source")
        if not isinstance(src, int):
            exts = textures[ti].get("extensions")
            src = next(
                (
                    e.get("source")
                    for e in (exts.values() if isinstance(exts, dict) else ())
                    if isinstance(e, dict) and isinstance(e.get("source"), int)
                ),
                None,
            )
        tex = None
        if isinstance(src, int) and not isinstance(src, bool):
            try:
                data, mime = doc.image_bytes(src)
                image_name = doc.items("images")[src].get("name")
                tex = Texture(
                    image_name if isinstance(image_name, str) and image_name else f"image_{src}",
                    data,
                    mime,
                )
            except CharacterError as exc:  # a missing or broken image: drawn untextured
                warnings.append(f"texture {ti} not loaded: {exc}")
        cache[ti] = tex
        return tex, coord

    for mi, mat in enumerate(doc.items("materials")):
        where = f"materials[{mi}]"
        pbr = _object(doc, mat.get("pbrMetallicRoughness"), f"{where}.pbrMetallicRoughness")
        tex, coord = texture(pbr.get("baseColorTexture"), where)
        factor = doc.numbers(
            pbr.get("baseColorFactor", [1.0, 1.0, 1.0, 1.0]), f"{where}.baseColorFactor"
        )
        emissive = doc.numbers(
            mat.get("emissiveFactor", [0.0, 0.0, 0.0]), f"{where}.emissiveFactor"
        )
        if len(factor) < 4 or len(emissive) < 3:
            raise doc.error(f"{where}: baseColorFactor needs 4 numbers, emissiveFactor 3")
        mode = mat.get("alphaMode", "OPAQUE")
        if not isinstance(mode, str) or mode.upper() not in ("OPAQUE", "MASK", "BLEND"):
            shown = repr(mode[:20]) if isinstance(mode, str) else describe(mode)
            warnings.append(f"{where}.alphaMode {shown} unknown; using OPAQUE")
            mode = "OPAQUE"
        raw_name = mat.get("name")
        out.append(
            Material(
                name=raw_name if isinstance(raw_name, str) and raw_name else f"material_{mi}",
                base_color_factor=(factor[0], factor[1], factor[2], factor[3]),
                base_color_texture=tex,
                texcoord=coord,
                metallic_factor=doc.number(
                    pbr.get("metallicFactor", 1.0), f"{where}.metallicFactor"
                ),
                roughness_factor=doc.number(
                    pbr.get("roughnessFactor", 1.0), f"{where}.roughnessFactor"
                ),
                emissive_factor=(emissive[0], emissive[1], emissive[2]),
                alpha_mode=mode.upper(),
                alpha_cutoff=doc.number(mat.get("alphaCutoff", 0.5), f"{where}.alphaCutoff"),
                double_sided=mat.get("doubleSided", False) is True,
                unlit="KHR_materials_unlit"
                in _object(doc, mat.get("extensions"), f"{where}.extensions"),
                mtoon=read_mtoon(
                    mat, mi, doc.extensions, lambda ref, at: texture(ref, at)[0], warnings
                ),
            )
        )
    return out


# ---------------------------------------------------------------------- animations
_WIDTHS = {"translation": 3, "rotation": 4, "scale": 3}
"""Values per key of each node path (``weights``: one per morph target)."""


def _animations(doc: GltfDocument, n_nodes: int, warnings: list[str]) -> list[Animation]:
    out: list[Animation] = []
    used: set[str] = set()
    lim = doc.limits
    for ai, anim in enumerate(doc.items("animations")):
        raw_name = anim.get("name")
        base = raw_name if isinstance(raw_name, str) and raw_name else f"animation_{ai}"
        name = base
        while name in used:
            name = f"{name}_{ai}"
        used.add(name)
        samplers = anim.get("samplers", []) or []
        channel_specs = anim.get("channels", []) or []
        for key, arr in (("samplers", samplers), ("channels", channel_specs)):
            if not isinstance(arr, list) or not all(isinstance(x, dict) for x in arr):
                raise doc.error(f"animations[{ai}].{key} must be an array of objects")
            if len(arr) > lim.max_nodes:
                raise doc.limit_error(f"animations[{ai}].{key} has {len(arr)} entries", "max_nodes")
        channels: list[AnimationChannel] = []
        keys = 0
        for ci, ch in enumerate(channel_specs):
            where = f"animations[{ai}].channels[{ci}]"
            target = _object(doc, ch.get("target"), f"{where}.target")
            node = target.get("node")
            path = target.get("path")
            if node is None:
                continue
            if isinstance(node, bool) or not isinstance(node, int) or not 0 <= node < n_nodes:
                shown = node if isinstance(node, int) else describe(node)
                raise doc.error(f"{where} targets node {shown}, but there are {n_nodes}")
            if path not in ("translation", "rotation", "scale", "weights"):
                shown = repr(path[:40]) if isinstance(path, str) else describe(path)
                warnings.append(f"{where}: path {shown} not supported; ignored")
                continue
            si = ch.get("sampler")
            if isinstance(si, bool) or not isinstance(si, int) or not 0 <= si < len(samplers):
                raise doc.error(f"{where}.sampler is out of range (there are {len(samplers)})")
            sampler = samplers[si]
            interp = sampler.get("interpolation", "LINEAR")
            if not isinstance(interp, str) or interp.upper() not in (
                "LINEAR",
                "STEP",
                "CUBICSPLINE",
            ):
                raise doc.error(f"{where}: interpolation unknown (LINEAR, STEP or CUBICSPLINE)")
            interp = interp.upper()
            per = 3 if interp == "CUBICSPLINE" else 1
            k = doc.accessor_count(sampler.get("input"), where + " input")
            keys += k
            if keys > lim.max_clip_keys:
                raise doc.limit_error(f"animations[{ai}] has {keys} keys or more", "max_clip_keys")
            times = doc.accessor(sampler.get("input"), where + " input", bound="max_duration_s")
            if times.shape[1] != 1:
                raise doc.error(f"{where}: the input accessor must be SCALAR times")
            times = times.reshape(-1).astype(np.float64)
            if k == 0:
                continue
            if float(times.max()) > lim.max_duration_s:
                raise doc.limit_error(
                    f"{where} input has the time {float(times.max()):g} s", "max_duration_s"
                )
            if np.any(np.diff(times) < 0):
                raise doc.error(f"{where}: input times decrease")
            out_count = doc.accessor_count(sampler.get("output"), where + " output")
            if out_count % (k * per):
                raise doc.error(
                    f"{where}: the output has {out_count} elements, which does not fit {k} keys"
                )
            values = doc.accessor(sampler.get("output"), where + " output").astype(np.float64)
            per_key = values.size // (k * per)
            want = _WIDTHS.get(str(path))
            if per_key == 0 or (want is not None and per_key != want):
                raise doc.error(
                    f"{where}: output has {values.size} values, which does not fit {k} keys "
                    f"of {path}"
                )
            vals = values.reshape(k, 3, per_key) if per > 1 else values.reshape(k, per_key)
            if path == "rotation":
                if per > 1:
                    vals[:, 1] = doc.unit_quaternions(vals[:, 1], where + " output")
                else:
                    vals = doc.unit_quaternions(vals, where + " output")
            channels.append(AnimationChannel(node, str(path), times, vals, interp))
        duration = max((float(c.times[-1]) for c in channels), default=0.0)
        out.append(Animation(name, tuple(channels), duration))
    return out
