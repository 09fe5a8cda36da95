"""VRM animation files (``.vrma``, ``VRMC_vrm_animation`` 1.0) → :class:`ClipData`.

A ``.vrma`` is an animation-only glTF (formats.md §2.1).  Its extension maps nodes to humanoid
bones (``humanoid.humanBones.<bone>.node``) and to expressions
(``expressions.preset|custom.<name>.node``).  The humanoid rotations are converted like any
glTF clip (:mod:`woz_app.character.gltf_clips`: rest-relative in the world-aligned rest frame,
which is how three-vrm retargets VRMA too; hips heading and translation to the root channels).
An expression's weight is the **X component of its node's animated translation**, clamped to
``[0, 1]``, and becomes a morph track named by the expression (VRM 1.0 preset or custom name).
``lookAt`` (a gaze target node) is not converted: gaze is procedural in this program.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import numpy as np

from woz_app.character.container import GltfDocument
from woz_app.character.gltf import load_model
from woz_app.character.gltf_clips import animation_clip
from woz_app.character.model import AnimationChannel
from woz_app.motion.arrays import FloatArray
from woz_app.motion.clip import ClipData, Interpolation, Track
from woz_app.motion.errors import ClipError
from woz_app.motion.names import HUMANOID_BONES

__all__ = ["load_vrma", "read_vrma"]

_log = logging.getLogger(__name__)

_INTERP = {
    "STEP": Interpolation.STEP,
    "LINEAR": Interpolation.LINEAR,
    "CUBICSPLINE": Interpolation.CUBIC,
}


def load_vrma(path: str | Path, clip: str | None = None, *, rate: float = 60.0) -> ClipData:
    """Read a ``.vrma`` file as a clip named after the file (or ``clip``'s animation).

    See :func:`read_vrma` for the parameters.
    """
    return read_vrma(path, clip, rate=rate)[0]


def read_vrma(
    path: str | Path, clip: str | None = None, *, rate: float = 60.0
) -> tuple[ClipData, dict[str, FloatArray]]:
    """Read a ``.vrma`` file: the clip and the bone → rest position map of its humanoid.

    Parameters
    ----------
    path
        The file.
    clip
        Animation name inside the file; default the first animation.
    rate
        Resampling rate (Hz) where exact conversion is impossible.

    Raises
    ------
    ClipError
        Not a VRMA file, no animation, or an unknown animation name.
    CharacterError
        The glTF container itself is broken.
    """
    p = Path(path)
    doc = GltfDocument(p)
    ext = doc.extensions.get("VRMC_vrm_animation")
    if not isinstance(ext, dict):
        raise ClipError(f"{p}: not a VRM animation (no VRMC_vrm_animation extension)")
    character = load_model(p)
    n_nodes = character.skeleton.n_nodes
    humanoid = _humanoid(ext, n_nodes, str(p))
    if not character.animations:
        raise ClipError(f"{p}: the file has no animation")
    anim = character.animations[0] if clip is None else character.animation(clip)
    if anim is None:
        known = ", ".join(a.name for a in character.animations)
        raise ClipError(f"{p}: no animation '{clip}' (known: {known})")
    if clip is None and len(character.animations) > 1:
        _log.warning("%s: %d animations; using the first", p, len(character.animations))
    base = animation_clip(character, anim, humanoid=humanoid, name=clip or p.stem, rate=rate)
    translations = {c.node: c for c in anim.channels if c.path == "translation"}
    weights = dict(base.weights)
    for name, node in _expressions(ext, n_nodes, str(p)).items():
        ch = translations.get(node)
        if ch is not None:
            weights[name] = _expression_track(ch)
    rest = {b: character.skeleton.rest_global[n, :3, 3].copy() for b, n in humanoid.items()}
    return ClipData(
        name=base.name,
        rotations=base.rotations,
        weights=weights,
        root_position=base.root_position,
        root_rotation=base.root_rotation,
        duration=base.duration,
    ), rest


def _node(spec: Any, n_nodes: int) -> int | None:
    node = spec.get("node") if isinstance(spec, dict) else None
    if isinstance(node, int) and not isinstance(node, bool) and 0 <= node < n_nodes:
        return node
    return None


def _humanoid(ext: dict[str, Any], n_nodes: int, where: str) -> dict[str, int]:
    humanoid = ext.get("humanoid")
    bones = (humanoid.get("humanBones") if isinstance(humanoid, dict) else None) or {}
    out: dict[str, int] = {}
    if not isinstance(bones, dict):
        raise ClipError(f"{where}: VRMC_vrm_animation.humanoid.humanBones must be an object")
    for bone, spec in bones.items():
        node = _node(spec, n_nodes)
        if bone not in HUMANOID_BONES:
            _log.warning("%s: unknown humanoid bone '%s' ignored", where, bone)
        elif node is None:
            _log.warning("%s: humanoid bone '%s' has no valid node; ignored", where, bone)
        else:
            out[bone] = node
    return out


def _expressions(ext: dict[str, Any], n_nodes: int, where: str) -> dict[str, int]:
    out: dict[str, int] = {}
    groups = ext.get("expressions") or {}
    for group in ("preset", "custom"):
        entries = groups.get(group) or {} if isinstance(groups, dict) else {}
        if not isinstance(entries, dict):
            continue
        for name, spec in entries.items():
            node = _node(spec, n_nodes)
            if node is None:
                _log.warning("%s: expression '%s' has no valid node; ignored", where, name)
            else:
                out.setdefault(str(name), node)
    return out


def _expression_track(ch: AnimationChannel) -> Track:
    """Weight track from the X of a translation channel (clamped to [0, 1])."""
    times = ch.times
    keep = np.flatnonzero(np.append(np.diff(times) > 0, True)) if times.size > 1 else [0]
    interp = _INTERP[ch.interpolation]
    if ch.interpolation == "CUBICSPLINE":
        vals = ch.values[keep]
        return Track(
            times[keep], np.clip(vals[:, 1, 0], 0.0, 1.0), interp, vals[:, 0, :1], vals[:, 2, :1]
        )
    return Track(times[keep], np.clip(ch.values[keep, 0], 0.0, 1.0), interp)
