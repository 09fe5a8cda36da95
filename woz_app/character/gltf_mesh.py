"""glTF meshes → :class:`~woz_app.character.model.MeshNode` / ``Primitive`` (formats.md §1.2–1.3).

One :class:`MeshNode` per scene node with a ``mesh``.  Primitives are triangulated (strips and
fans converted; points and lines skipped with a warning), ``JOINTS_n``/``WEIGHTS_n`` sets are
concatenated and renormalised (influences past the skin's joints dropped with a warning),
normals are normalised, and morph targets keep POSITION/NORMAL deltas.  Target names come from
``mesh.extras.targetNames``, else a primitive's ``extras.targetNames``, else ``morph_<i>``;
duplicates get ``_<index>`` appended.  Default weights: ``node.weights``, else
``mesh.weights``, else zeros.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from woz_app.character.container import GltfDocument, describe
from woz_app.character.errors import CharacterError
from woz_app.character.model import MeshNode, MorphTarget, Primitive, Skin

__all__ = ["read_meshes", "scene_nodes"]


def scene_nodes(doc: GltfDocument, n: int) -> set[int]:
    """Return the nodes reachable from the default scene (every node if there are no scenes)."""
    scenes = doc.items("scenes")
    idx = doc.json.get("scene", 0)
    if not scenes:
        return set(range(n))
    scene = doc.item("scenes", idx, "'scene'")
    roots = scene.get("nodes", []) or []
    if not isinstance(roots, list):
        raise doc.error(f"scenes[{idx}].nodes must be an array of node indices")
    out: set[int] = set()
    stack: list[Any] = list(roots)
    nodes = doc.items("nodes")
    while stack:
        k = stack.pop()
        if isinstance(k, bool) or not isinstance(k, int) or not 0 <= k < n:
            shown = k if isinstance(k, int) else describe(k)
            raise doc.error(f"scene refers to node {shown}, but there are {n}")
        if k in out:
            continue
        out.add(k)
        stack.extend(nodes[k].get("children", []) or [])  # checked by the skeleton reader
    return out


def read_meshes(
    doc: GltfDocument,
    names: list[str],
    skins: list[Skin],
    texcoords: list[int],
    warnings: list[str],
) -> list[MeshNode]:
    """Return one :class:`MeshNode` per node of the default scene that holds a mesh.

    Parameters
    ----------
    doc
        The parsed file.
    names
        Unique node names (for unnamed meshes).
    skins
        The file's skins (``node.skin`` indexes them).
    texcoords
        Per material, the ``TEXCOORD_<n>`` set its base colour texture uses (an out-of-range
        ``material`` falls back to the default one).
    warnings
        Survivable problems are appended here.

    Raises
    ------
    CharacterError
        Bad mesh/skin/accessor indices, Draco compression, mismatched attribute counts.
    """
    nodes = doc.items("nodes")
    in_scene = scene_nodes(doc, len(nodes))
    out: list[MeshNode] = []
    budget = _VertexBudget(doc)
    meshes = doc.items("meshes")
    drawn = sum(
        len(p) if isinstance(p := meshes[m].get("primitives"), list) else 0
        for ni, node in enumerate(nodes)
        if ni in in_scene
        and isinstance(m := node.get("mesh"), int)
        and not isinstance(m, bool)
        and 0 <= m < len(meshes)
    )
    if drawn > doc.limits.max_nodes:  # many nodes may show one mesh: count before reading
        raise doc.limit_error(f"the scene draws {drawn} primitives", "max_nodes")
    for ni, node in enumerate(nodes):
        if "mesh" not in node or ni not in in_scene:
            continue
        mesh_index = node["mesh"]
        mesh = doc.item("meshes", mesh_index, f"nodes[{ni}].mesh")
        primitives = mesh.get("primitives", []) or []
        if not isinstance(primitives, list) or not all(isinstance(p, dict) for p in primitives):
            raise doc.error(f"meshes[{mesh_index}].primitives must be an array of objects")
        skin_index = node.get("skin")
        if skin_index is not None and not (
            isinstance(skin_index, int)
            and not isinstance(skin_index, bool)
            and 0 <= skin_index < len(skins)
        ):
            shown = skin_index if isinstance(skin_index, int) else describe(skin_index)
            raise CharacterError(
                f"{doc.path}: nodes[{ni}].skin refers to skins[{shown}], but there are {len(skins)}"
            )
        n_joints = len(skins[skin_index].joints) if skin_index is not None else 0
        prims: list[Primitive] = []
        n_targets = -1
        for pi, prim in enumerate(primitives):
            where = f"meshes[{mesh_index}].primitives[{pi}]"
            p = _primitive(doc, prim, where, n_joints, texcoords, warnings, budget)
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
        if default is not None:
            where = f"nodes[{ni}].weights" if "weights" in node else f"meshes[{mesh_index}].weights"
            vals = np.asarray(doc.numbers(default, where)[:n_targets], dtype=np.float64)
            weights[: vals.size] = vals
        mesh_name = mesh.get("name")
        out.append(
            MeshNode(
                name=mesh_name if isinstance(mesh_name, str) and mesh_name else names[ni],
                node=ni,
                mesh=int(mesh_index),
                skin=skin_index if skinned else None,
                primitives=tuple(prims),
                target_names=target_names,
                default_weights=weights,
            )
        )
    return out


def _extras_names(owner: Any) -> Any:
    extras = owner.get("extras") if isinstance(owner, dict) else None
    return extras.get("targetNames") if isinstance(extras, dict) else None


def _target_names(mesh: dict[str, Any], n_targets: int) -> tuple[str, ...]:
    candidates: list[Any] = [_extras_names(mesh)]
    for prim in mesh.get("primitives", []) or []:
        candidates.append(_extras_names(prim))
    for names in candidates:
        if (
            isinstance(names, list)
            and len(names) >= n_targets
            and n_targets
            and all(isinstance(x, str) for x in names[:n_targets])
        ):
            picked = list(names[:n_targets])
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


class _VertexBudget:
    """Counts the vertices of every primitive against ``max_vertices`` before reading them."""

    def __init__(self, doc: GltfDocument) -> None:
        self.doc = doc
        self.used = 0

    def take(self, count: int, where: str) -> None:
        self.used += count
        if self.used > self.doc.limits.max_vertices:
            raise self.doc.limit_error(
                f"{where} brings the model to {self.used} vertices", "max_vertices"
            )


def _primitive(
    doc: GltfDocument,
    prim: dict[str, Any],
    where: str,
    n_joints: int,
    texcoords: list[int],
    warnings: list[str],
    budget: _VertexBudget,
) -> Primitive | None:
    extensions = prim.get("extensions")
    if isinstance(extensions, dict) and "KHR_draco_mesh_compression" in extensions:
        raise CharacterError(f"{doc.path}: {where} uses Draco compression (not supported)")
    attrs = prim.get("attributes") or {}
    if not isinstance(attrs, dict):
        raise doc.error(f"{where}.attributes must be an object")
    if "POSITION" not in attrs:
        warnings.append(f"{where} has no POSITION; skipped")
        return None
    budget.take(doc.accessor_count(attrs["POSITION"], f"{where}.POSITION"), where)
    pos = doc.accessor(attrs["POSITION"], f"{where}.POSITION").astype(np.float32)
    if pos.shape[1] != 3:
        raise doc.error(f"{where}.POSITION must be VEC3")
    n = pos.shape[0]

    def attr(name: str, width: int, minimum: int | None = None) -> np.ndarray[Any, Any] | None:
        if name not in attrs:
            return None
        count = doc.accessor_count(attrs[name], f"{where}.{name}")
        if count != n:
            raise CharacterError(f"{doc.path}: {where}.{name} has {count} items, POSITION has {n}")
        a = doc.accessor(attrs[name], f"{where}.{name}")
        if a.shape[1] < (width if minimum is None else minimum):
            raise doc.error(f"{where}.{name} has {a.shape[1]} components, {width} are needed")
        return a[:, :width]

    normals = attr("NORMAL", 3)
    if normals is not None:
        normals = normals.astype(np.float32)
        ln = np.linalg.norm(normals, axis=1, keepdims=True)
        normals = (normals / np.where(ln > 1e-12, ln, 1.0)).astype(np.float32)
    mat = prim.get("material")
    if mat is not None and not (
        isinstance(mat, int) and not isinstance(mat, bool) and 0 <= mat < len(texcoords)
    ):
        shown = mat if isinstance(mat, int) else describe(mat)
        warnings.append(f"{where}.material {shown} out of range; default material used")
        mat = None
    uv_set = texcoords[mat] if mat is not None else 0
    uvs = attr(f"TEXCOORD_{uv_set}", 2)
    if uvs is None and uv_set != 0:
        warnings.append(f"{where} has no TEXCOORD_{uv_set} for its texture; using TEXCOORD_0")
        uvs = attr("TEXCOORD_0", 2)
    colors = attr("COLOR_0", 4, minimum=3)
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
    mode = doc.integer(prim.get("mode", 4), f"{where}.mode", maximum=6)
    if "indices" in prim:
        idx = doc.accessor(prim["indices"], f"{where}.indices")
        if idx.dtype.kind not in "iu" or idx.shape[1] != 1:
            raise doc.error(f"{where}.indices must be SCALAR integers")
        idx = idx.reshape(-1).astype(np.int64)
        if idx.size and (idx.max() >= n or idx.min() < 0):
            raise CharacterError(f"{doc.path}: {where}.indices refer past its {n} vertices")
    else:
        idx = np.arange(n, dtype=np.int64)
    tris = _triangles(mode, idx)
    if tris is None:
        warnings.append(f"{where}: mode {mode} (points/lines) is not drawn")
        tris = np.zeros((0, 3), dtype=np.int64)
    targets: list[MorphTarget] = []
    specs = prim.get("targets", []) or []
    if not isinstance(specs, list) or not all(isinstance(t, dict) for t in specs):
        raise doc.error(f"{where}.targets must be an array of objects")
    for ti, target in enumerate(specs):
        tw = f"{where}.targets[{ti}]"
        for key in ("POSITION", "NORMAL"):
            if key in target and doc.accessor_count(target[key], f"{tw}.{key}") != n:
                raise doc.error(f"{tw}.{key} does not have {n} items like POSITION")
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
