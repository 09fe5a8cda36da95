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

from typing import Any

from woz_app.character.container import GltfDocument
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
        msg = f"humanoid bone '{bone}' refers to node {node}, but there are {n_nodes} nodes"
        if bone in REQUIRED_HUMANOID_BONES:
            raise CharacterError(f"{doc.path}: {msg}")
        warnings.append(msg + "; ignored")
    missing = sorted(REQUIRED_HUMANOID_BONES - found.keys())
    if missing:
        raise CharacterError(
            f"{doc.path}: VRM humanoid lacks required bone(s) {', '.join(missing)}"
        )
    return {b: found[b] for b in HUMANOID_BONES if b in found}


def _valid_node(node: Any, n_nodes: int) -> bool:
    return isinstance(node, int) and not isinstance(node, bool) and 0 <= node < n_nodes


def humanoid_v1(doc: GltfDocument, n_nodes: int, warnings: list[str]) -> dict[str, int]:
    """Return bone → node for ``VRMC_vrm.humanoid.humanBones`` (an object keyed by bone)."""
    bones = ((doc.extensions.get("VRMC_vrm") or {}).get("humanoid") or {}).get("humanBones")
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
    ext = doc.extensions.get("VRMC_vrm_animation") or {}
    bones = (ext.get("humanoid") or {}).get("humanBones") or {}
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
                f"humanoid bone '{bone}' refers to node {node}, "
                f"but there are {n_nodes} nodes; ignored"
            )
    return {b: found[b] for b in HUMANOID_BONES if b in found}


def humanoid_v0(doc: GltfDocument, n_nodes: int, warnings: list[str]) -> dict[str, int]:
    """Return bone → node (1.0 names) for the 0.x ``VRM.humanoid.humanBones`` array."""
    bones = ((doc.extensions.get("VRM") or {}).get("humanoid") or {}).get("humanBones")
    if not isinstance(bones, list):
        raise CharacterError(f"{doc.path}: VRM.humanoid.humanBones missing or not an array")
    found: dict[str, int] = {}
    bad: dict[str, Any] = {}
    for spec in bones:
        if not isinstance(spec, dict):
            continue
        bone = _V0_RENAME.get(str(spec.get("bone")), str(spec.get("bone")))
        node = spec.get("node")
        if bone not in _BONES:
            warnings.append(f"humanoid bone name {spec.get('bone')!r} is not a VRM bone; ignored")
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
    name: str,
    spec: dict[str, Any],
    preset: bool,
    meshes: list[MeshNode] | tuple[MeshNode, ...],
    warnings: list[str],
) -> Expression:
    by_node = {m.node: i for i, m in enumerate(meshes)}
    binds: list[MorphBind] = []
    for b in spec.get("morphTargetBinds", []) or []:
        mi = by_node.get(b.get("node"))
        idx = b.get("index")
        if mi is None or not isinstance(idx, int) or not 0 <= idx < len(meshes[mi].target_names):
            warnings.append(
                f"expression '{name}': bind to node {b.get('node')} "
                f"target {idx} does not exist; ignored"
            )
            continue
        binds.append(MorphBind(mi, idx, min(max(float(b.get("weight", 1.0)), 0.0), 1.0)))
    material = tuple(dict(x) for x in (spec.get("materialColorBinds") or [])) + tuple(
        dict(x) for x in (spec.get("textureTransformBinds") or [])
    )
    return Expression(
        name=name,
        preset=preset,
        binds=tuple(binds),
        is_binary=bool(spec.get("isBinary", False)),
        override_blink=_override(spec.get("overrideBlink")),
        override_look_at=_override(spec.get("overrideLookAt")),
        override_mouth=_override(spec.get("overrideMouth")),
        material_binds=material,
    )


def _range(spec: Any, default_scale: float) -> LookAtRange:
    if not isinstance(spec, dict):
        return LookAtRange(90.0, default_scale)
    return LookAtRange(
        float(spec.get("inputMaxValue", 90.0)), float(spec.get("outputScale", default_scale))
    )


def _v0_range(spec: Any, default_scale: float) -> LookAtRange:
    if not isinstance(spec, dict):
        return LookAtRange(90.0, default_scale)
    return LookAtRange(float(spec.get("xRange", 90.0)), float(spec.get("yRange", default_scale)))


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
    root = doc.extensions.get("VRMC_vrm") or {}
    meta = dict(root.get("meta") or {})
    exprs: dict[str, Expression] = {}
    spec = root.get("expressions") or {}
    for name, e in (spec.get("preset") or {}).items():
        if name not in EXPRESSION_PRESETS:
            warnings.append(f"expression preset {name!r} is not a VRM 1.0 preset; kept as custom")
        if isinstance(e, dict):
            exprs[name] = _v1_expression(name, e, name in EXPRESSION_PRESETS, meshes, warnings)
    for name, e in (spec.get("custom") or {}).items():
        if name in exprs:
            warnings.append(f"custom expression {name!r} collides with a preset; ignored")
        elif isinstance(e, dict):
            exprs[name] = _v1_expression(name, e, False, meshes, warnings)
    look = root.get("lookAt")
    look_at = None
    if isinstance(look, dict):
        off = [float(x) for x in (look.get("offsetFromHeadBone") or [0.0, 0.06, 0.0])][:3]
        kind = str(look.get("type", "bone"))
        scale = 10.0 if kind == "bone" else 1.0
        look_at = LookAt(
            type=kind,
            offset_from_head=(off[0], off[1], off[2]),
            horizontal_inner=_range(look.get("rangeMapHorizontalInner"), scale),
            horizontal_outer=_range(look.get("rangeMapHorizontalOuter"), scale),
            vertical_down=_range(look.get("rangeMapVerticalDown"), scale),
            vertical_up=_range(look.get("rangeMapVerticalUp"), scale),
        )
    return meta, exprs, look_at


def _read_v0(
    doc: GltfDocument, meshes: list[MeshNode] | tuple[MeshNode, ...], warnings: list[str]
) -> tuple[dict[str, Any], dict[str, Expression], LookAt | None]:
    root = doc.extensions.get("VRM") or {}
    meta = dict(root.get("meta") or {})
    exprs: dict[str, Expression] = {}
    groups = (root.get("blendShapeMaster") or {}).get("blendShapeGroups") or []
    for gi, g in enumerate(groups):
        if not isinstance(g, dict):
            continue
        preset = str(g.get("presetName", "unknown")).lower()
        mapped = VRM0_PRESETS.get(preset)
        name = mapped or str(g.get("name") or f"expression_{gi}")
        if name in exprs:
            warnings.append(f"blend shape group {g.get('name')!r} duplicates '{name}'; ignored")
            continue
        binds: list[MorphBind] = []
        for b in g.get("binds", []) or []:
            mesh, idx = b.get("mesh"), b.get("index")
            targets = [i for i, m in enumerate(meshes) if m.mesh == mesh]
            ok = [
                i
                for i in targets
                if isinstance(idx, int) and 0 <= idx < len(meshes[i].target_names)
            ]
            if not ok:
                warnings.append(
                    f"expression '{name}': bind to mesh {mesh} target {idx} does not exist; ignored"
                )
            w = 0.01 * float(b.get("weight", 100.0))
            binds.extend(MorphBind(i, int(idx), min(max(w, 0.0), 1.0)) for i in ok)
        exprs[name] = Expression(
            name=name,
            preset=mapped is not None,
            binds=tuple(binds),
            is_binary=bool(g.get("isBinary", False)),
            material_binds=tuple(dict(x) for x in (g.get("materialValues") or [])),
        )
    fp = root.get("firstPerson")
    look_at = None
    if isinstance(fp, dict):
        kind = "expression" if str(fp.get("lookAtTypeName", "Bone")) == "BlendShape" else "bone"
        off = fp.get("firstPersonBoneOffset") or {}
        scale = 10.0 if kind == "bone" else 1.0
        look_at = LookAt(
            type=kind,
            offset_from_head=(
                -float(off.get("x", 0.0)),
                float(off.get("y", 0.06)),
                -float(off.get("z", 0.0)),
            ),
            horizontal_inner=_v0_range(fp.get("lookAtHorizontalInner"), scale),
            horizontal_outer=_v0_range(fp.get("lookAtHorizontalOuter"), scale),
            vertical_down=_v0_range(fp.get("lookAtVerticalDown"), scale),
            vertical_up=_v0_range(fp.get("lookAtVerticalUp"), scale),
        )
    return meta, exprs, look_at
