"""VRM 1.0 (``VRMC_vrm``) and VRM 0.x (``VRM``) extension reading (formats.md §2).

* humanoid: 1.0 ``humanBones`` object, 0.x ``humanBones`` array with the thumb renames
  (0.x ``ThumbProximal`` → 1.0 ``ThumbMetacarpal``, ``ThumbIntermediate`` → ``ThumbProximal``);
* expressions: 1.0 presets and custom ones with ``morphTargetBinds`` (by node), ``isBinary``
  and overrides; 0.x ``blendShapeMaster.blendShapeGroups`` with binds by *mesh*, weights 0–100
  scaled to 0–1 and preset names mapped to 1.0 names (``joy`` → ``happy``, ``a`` → ``aa``, …);
* lookAt: 1.0 ``lookAt``; 0.x ``firstPerson`` (degree-map curves reduced to their ranges; the
  head offset turned into character space, x and z negated, like the whole 0.x model).

Invalid references in the humanoid raise for required bones and warn otherwise; invalid
expression binds are dropped with a warning.
"""

from __future__ import annotations

from typing import Any, TypeGuard

from woz_app.character.container import GltfDocument, describe
from woz_app.character.errors import CharacterError
from woz_app.character.model import (
    Expression,
    LookAt,
    LookAtRange,
    MeshNode,
    MorphBind,
    Override,
)
from woz_app.motion.names import EXPRESSION_PRESETS, HUMANOID_BONES, REQUIRED_HUMANOID_BONES

__all__ = ["VRM0_PRESETS", "humanoid_v0", "humanoid_v1", "humanoid_vrma", "read_vrm"]

VRM0_PRESETS: dict[str, str] = {
    "neutral": "neutral",
    "a": "aa",
    "i": "ih",
    "u": "ou",
    "e": "ee",
    "o": "oh",
    "blink": "blink",
    "joy": "happy",
    "angry": "angry",
    "sorrow": "sad",
    "fun": "relaxed",
    "lookup": "lookUp",
    "lookdown": "lookDown",
    "lookleft": "lookLeft",
    "lookright": "lookRight",
    "blink_l": "blinkLeft",
    "blink_r": "blinkRight",
}
"""VRM 0.x ``presetName`` (lower case) → VRM 1.0 expression name."""

_V0_RENAME = {
    f"{side}{old}": f"{side}{new}"
    for side in ("left", "right")
    for old, new in (("ThumbProximal", "ThumbMetacarpal"), ("ThumbIntermediate", "ThumbProximal"))
}
_BONES = frozenset(HUMANOID_BONES)


def _check_bones(
    doc: GltfDocument,
    found: dict[str, int],
    bad: dict[str, Any],
    n_nodes: int,
    warnings: list[str],
) -> dict[str, int]:
    for bone, node in bad.items():
        msg = f"humanoid bone '{bone}' refers to node {_shown(node)}, but there are {n_nodes} nodes"
        if bone in REQUIRED_HUMANOID_BONES:
            raise CharacterError(f"{doc.path}: {msg}")
        warnings.append(msg + "; ignored")
    missing = sorted(REQUIRED_HUMANOID_BONES - found.keys())
    if missing:
        raise CharacterError(
            f"{doc.path}: VRM humanoid lacks required bone(s) {', '.join(missing)}"
        )
    return {b: found[b] for b in HUMANOID_BONES if b in found}


def _valid_node(node: Any, n_nodes: int) -> TypeGuard[int]:
    return isinstance(node, int) and not isinstance(node, bool) and 0 <= node < n_nodes


def _obj(value: Any) -> dict[str, Any]:
    """``value`` if it is a JSON object, else ``{}`` (a missing or malformed part)."""
    return value if isinstance(value, dict) else {}


def _list(value: Any) -> list[Any]:
    """``value`` if it is a JSON array, else ``[]``."""
    return value if isinstance(value, list) else []


def _shown(value: Any) -> str:
    """Return an index for a message: the number itself, else its JSON type."""
    return str(value) if isinstance(value, int) else describe(value)


def humanoid_v1(doc: GltfDocument, n_nodes: int, warnings: list[str]) -> dict[str, int]:
    """Return bone → node for ``VRMC_vrm.humanoid.humanBones`` (an object keyed by bone)."""
    bones = _obj(_obj(doc.extensions.get("VRMC_vrm")).get("humanoid")).get("humanBones")
    if not isinstance(bones, dict):
        raise CharacterError(f"{doc.path}: VRMC_vrm.humanoid.humanBones missing or not an object")
    found: dict[str, int] = {}
    bad: dict[str, Any] = {}
    for bone, spec in bones.items():
        node = spec.get("node") if isinstance(spec, dict) else None
        if bone not in _BONES:
            warnings.append(f"humanoid bone name {bone!r} is not a VRM 1.0 bone; ignored")
        elif isinstance(node, int) and _valid_node(node, n_nodes):
            found[bone] = node
        else:
            bad[bone] = node
    return _check_bones(doc, found, bad, n_nodes, warnings)


def humanoid_vrma(doc: GltfDocument, n_nodes: int, warnings: list[str]) -> dict[str, int]:
    """Return bone → node for a ``.vrma`` (``VRMC_vrm_animation.humanoid.humanBones``).

    An animation needs no complete humanoid: invalid or unknown entries are warnings.
    """
    ext = _obj(doc.extensions.get("VRMC_vrm_animation"))
    bones = _obj(ext.get("humanoid")).get("humanBones") or {}
    found: dict[str, int] = {}
    if not isinstance(bones, dict):
        warnings.append("VRMC_vrm_animation.humanoid.humanBones is not an object; ignored")
        return found
    for bone, spec in bones.items():
        node = spec.get("node") if isinstance(spec, dict) else None
        if bone not in _BONES:
            warnings.append(f"humanoid bone name {bone!r} is not a VRM 1.0 bone; ignored")
        elif isinstance(node, int) and _valid_node(node, n_nodes):
            found[bone] = node
        else:
            warnings.append(
                f"humanoid bone '{bone}' refers to node {_shown(node)}, "
                f"but there are {n_nodes} nodes; ignored"
            )
    return {b: found[b] for b in HUMANOID_BONES if b in found}


def humanoid_v0(doc: GltfDocument, n_nodes: int, warnings: list[str]) -> dict[str, int]:
    """Return bone → node (1.0 names) for the 0.x ``VRM.humanoid.humanBones`` array."""
    bones = _obj(_obj(doc.extensions.get("VRM")).get("humanoid")).get("humanBones")
    if not isinstance(bones, list):
        raise CharacterError(f"{doc.path}: VRM.humanoid.humanBones missing or not an array")
    found: dict[str, int] = {}
    bad: dict[str, Any] = {}
    for spec in bones:
        if not isinstance(spec, dict):
            continue
        raw = spec.get("bone")
        bone = _V0_RENAME.get(raw, raw) if isinstance(raw, str) else ""
        node = spec.get("node")
        if bone not in _BONES:
            shown = repr(raw[:40]) if isinstance(raw, str) else describe(raw)
            warnings.append(f"humanoid bone name {shown} is not a VRM bone; ignored")
        elif bone in found:
            warnings.append(f"humanoid bone '{bone}' listed twice; the first is used")
        elif isinstance(node, int) and _valid_node(node, n_nodes):
            found[bone] = node
        else:
            bad[bone] = node
    return _check_bones(doc, found, bad, n_nodes, warnings)


def _override(value: Any) -> Override:
    try:
        return Override(str(value or "none"))
    except ValueError:
        return Override.NONE


def _v1_expression(
    doc: GltfDocument,
    name: str,
    spec: dict[str, Any],
    preset: bool,
    meshes: list[MeshNode] | tuple[MeshNode, ...],
    by_node: dict[int, int],
    warnings: list[str],
) -> Expression:
    binds: list[MorphBind] = []
    where = f"VRMC_vrm.expressions '{name[:40]}'"
    for k, b in enumerate(_list(spec.get("morphTargetBinds"))):
        b = _obj(b)
        node = b.get("node")
        mi = by_node.get(node) if _valid_node(node, 1 << 62) else None
        idx = b.get("index")
        if mi is None or not _valid_node(idx, len(meshes[mi].target_names)):
            warnings.append(
                f"expression '{name}': bind to node {_shown(node)} "
                f"target {_shown(idx)} does not exist; ignored"
            )
            continue
        weight = doc.number(b.get("weight", 1.0), f"{where}.morphTargetBinds[{k}].weight")
        binds.append(MorphBind(mi, idx, min(max(weight, 0.0), 1.0)))
    material = tuple(
        dict(x)
        for key in ("materialColorBinds", "textureTransformBinds")
        for x in _list(spec.get(key))
        if isinstance(x, dict)
    )
    return Expression(
        name=name,
        preset=preset,
        binds=tuple(binds),
        is_binary=spec.get("isBinary", False) is True,
        override_blink=_override(spec.get("overrideBlink")),
        override_look_at=_override(spec.get("overrideLookAt")),
        override_mouth=_override(spec.get("overrideMouth")),
        material_binds=material,
    )


def _range(doc: GltfDocument, spec: Any, default_scale: float, where: str) -> LookAtRange:
    if not isinstance(spec, dict):
        return LookAtRange(90.0, default_scale)
    return LookAtRange(
        doc.number(spec.get("inputMaxValue", 90.0), f"{where}.inputMaxValue"),
        doc.number(spec.get("outputScale", default_scale), f"{where}.outputScale"),
    )


def _v0_range(doc: GltfDocument, spec: Any, default_scale: float, where: str) -> LookAtRange:
    if not isinstance(spec, dict):
        return LookAtRange(90.0, default_scale)
    return LookAtRange(
        doc.number(spec.get("xRange", 90.0), f"{where}.xRange"),
        doc.number(spec.get("yRange", default_scale), f"{where}.yRange"),
    )


_V1_RANGES = (
    "rangeMapHorizontalInner",
    "rangeMapHorizontalOuter",
    "rangeMapVerticalDown",
    "rangeMapVerticalUp",
)


def _count_expressions(doc: GltfDocument, count: int, where: str) -> None:
    if count > doc.limits.max_nodes:
        raise doc.limit_error(f"{where} has {count} expressions", "max_nodes")


def read_vrm(
    doc: GltfDocument,
    fmt: str,
    meshes: list[MeshNode] | tuple[MeshNode, ...],
    warnings: list[str],
) -> tuple[dict[str, Any], dict[str, Expression], LookAt | None]:
    """Return ``(meta, expressions, lookAt)`` for a VRM file (empty for plain glTF)."""
    if fmt == "vrm1":
        return _read_v1(doc, meshes, warnings)
    if fmt == "vrm0":
        return _read_v0(doc, meshes, warnings)
    return {}, {}, None


def _read_v1(
    doc: GltfDocument, meshes: list[MeshNode] | tuple[MeshNode, ...], warnings: list[str]
) -> tuple[dict[str, Any], dict[str, Expression], LookAt | None]:
    root = _obj(doc.extensions.get("VRMC_vrm"))
    meta = dict(_obj(root.get("meta")))
    exprs: dict[str, Expression] = {}
    spec = _obj(root.get("expressions"))
    presets, custom = _obj(spec.get("preset")), _obj(spec.get("custom"))
    _count_expressions(doc, len(presets) + len(custom), "VRMC_vrm.expressions")
    by_node = {m.node: i for i, m in enumerate(meshes)}
    for name, e in presets.items():
        if name not in EXPRESSION_PRESETS:
            warnings.append(f"expression preset {name!r} is not a VRM 1.0 preset; kept as custom")
        if isinstance(e, dict):
            exprs[name] = _v1_expression(
                doc, name, e, name in EXPRESSION_PRESETS, meshes, by_node, warnings
            )
    for name, e in custom.items():
        if name in exprs:
            warnings.append(f"custom expression {name!r} collides with a preset; ignored")
        elif isinstance(e, dict):
            exprs[name] = _v1_expression(doc, name, e, False, meshes, by_node, warnings)
    look = root.get("lookAt")
    look_at = None
    if isinstance(look, dict):
        where = "VRMC_vrm.lookAt"
        off = doc.numbers(
            look.get("offsetFromHeadBone", [0.0, 0.06, 0.0]), f"{where}.offsetFromHeadBone", 3
        )
        kind = look.get("type", "bone")
        if kind not in ("bone", "expression"):
            warnings.append(f"{where}.type is not 'bone' or 'expression'; using 'bone'")
            kind = "bone"
        scale = 10.0 if kind == "bone" else 1.0
        look_at = LookAt(
            type=kind,
            offset_from_head=(off[0], off[1], off[2]),
            horizontal_inner=_range(doc, look.get(_V1_RANGES[0]), scale, where),
            horizontal_outer=_range(doc, look.get(_V1_RANGES[1]), scale, where),
            vertical_down=_range(doc, look.get(_V1_RANGES[2]), scale, where),
            vertical_up=_range(doc, look.get(_V1_RANGES[3]), scale, where),
        )
    return meta, exprs, look_at


def _read_v0(
    doc: GltfDocument, meshes: list[MeshNode] | tuple[MeshNode, ...], warnings: list[str]
) -> tuple[dict[str, Any], dict[str, Expression], LookAt | None]:
    root = _obj(doc.extensions.get("VRM"))
    meta = dict(_obj(root.get("meta")))
    exprs: dict[str, Expression] = {}
    groups = _list(_obj(root.get("blendShapeMaster")).get("blendShapeGroups"))
    _count_expressions(doc, len(groups), "VRM.blendShapeMaster.blendShapeGroups")
    by_mesh: dict[int, list[int]] = {}
    for i, m in enumerate(meshes):
        by_mesh.setdefault(m.mesh, []).append(i)
    for gi, g in enumerate(groups):
        if not isinstance(g, dict):
            continue
        where = f"VRM.blendShapeMaster.blendShapeGroups[{gi}]"
        preset_name = g.get("presetName", "unknown")
        mapped = VRM0_PRESETS.get(preset_name.lower()) if isinstance(preset_name, str) else None
        raw_name = g.get("name")
        name = mapped or (
            raw_name if isinstance(raw_name, str) and raw_name else f"expression_{gi}"
        )
        if name in exprs:
            warnings.append(f"blend shape group {gi} duplicates '{name}'; ignored")
            continue
        binds: list[MorphBind] = []
        for k, b in enumerate(_list(g.get("binds"))):
            b = _obj(b)
            mesh, idx = b.get("mesh"), b.get("index")
            targets = by_mesh.get(mesh, []) if _valid_node(mesh, 1 << 62) else []
            ok = [i for i in targets if _valid_node(idx, len(meshes[i].target_names))]
            if not ok or not isinstance(idx, int):
                warnings.append(
                    f"expression '{name}': bind to mesh {_shown(mesh)} target {_shown(idx)} "
                    "does not exist; ignored"
                )
                continue
            w = 0.01 * doc.number(b.get("weight", 100.0), f"{where}.binds[{k}].weight")
            binds.extend(MorphBind(i, idx, min(max(w, 0.0), 1.0)) for i in ok)
        exprs[name] = Expression(
            name=name,
            preset=mapped is not None,
            binds=tuple(binds),
            is_binary=g.get("isBinary", False) is True,
            material_binds=tuple(
                dict(x) for x in _list(g.get("materialValues")) if isinstance(x, dict)
            ),
        )
    fp = root.get("firstPerson")
    look_at = None
    if isinstance(fp, dict):
        where = "VRM.firstPerson"
        kind = "expression" if fp.get("lookAtTypeName", "Bone") == "BlendShape" else "bone"
        off = _obj(fp.get("firstPersonBoneOffset"))
        scale = 10.0 if kind == "bone" else 1.0
        look_at = LookAt(
            type=kind,
            offset_from_head=(
                -doc.number(off.get("x", 0.0), f"{where}.firstPersonBoneOffset.x"),
                doc.number(off.get("y", 0.06), f"{where}.firstPersonBoneOffset.y"),
                -doc.number(off.get("z", 0.0), f"{where}.firstPersonBoneOffset.z"),
            ),
            horizontal_inner=_v0_range(doc, fp.get("lookAtHorizontalInner"), scale, where),
            horizontal_outer=_v0_range(doc, fp.get("lookAtHorizontalOuter"), scale, where),
            vertical_down=_v0_range(doc, fp.get("lookAtVerticalDown"), scale, where),
            vertical_up=_v0_range(doc, fp.get("lookAtVerticalUp"), scale, where),
        )
    return meta, exprs, look_at
