"""Copies of a real .glb in other length units, for the units and framing tests.

* :func:`rescaled_copy` rewrites the file as an exporter in another unit would: node
  translations, inverse bind matrix translations, vertex positions and morph position deltas
  (and translation animation outputs) multiplied by ``factor``.
* :func:`root_scaled_copy` keeps the data and puts a uniform ``scale`` on the scene's roots.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pygltflib

ADA = Path(__file__).resolve().parents[2] / "characters" / "ada" / "ada.glb"


def _view(
    gltf: pygltflib.GLTF2, blob: bytearray, view: int, offset: int, count: int, comps: int
) -> np.ndarray:
    """Return a writable ``(count, comps)`` float32 view of buffer view data in ``blob``."""
    bv = gltf.bufferViews[view]
    stride = bv.byteStride or 4 * comps
    start = (bv.byteOffset or 0) + offset
    return np.ndarray(
        (count, comps), dtype=np.float32, buffer=blob, offset=start, strides=(stride, 4)
    )


def _scale_accessor(
    gltf: pygltflib.GLTF2, blob: bytearray, index: int, comps: int, cols: slice, factor: float
) -> None:
    acc = gltf.accessors[index]
    assert acc.componentType == pygltflib.FLOAT
    parts = []
    if acc.bufferView is not None:
        parts.append(_view(gltf, blob, acc.bufferView, acc.byteOffset or 0, acc.count, comps))
    if acc.sparse is not None:
        values = acc.sparse.values
        parts.append(
            _view(gltf, blob, values.bufferView, values.byteOffset or 0, acc.sparse.count, comps)
        )
    for data in parts:
        data[:, cols] *= factor
    if comps == 3 and acc.min is not None and acc.max is not None:
        lo = [v * factor for v in acc.min]
        hi = [v * factor for v in acc.max]
        acc.min = [min(a, b) for a, b in zip(lo, hi, strict=True)]
        acc.max = [max(a, b) for a, b in zip(lo, hi, strict=True)]


def rescaled_copy(src: Path, dst: Path, factor: float) -> Path:
    """Write ``src`` with every length multiplied by ``factor`` to ``dst`` (a .glb)."""
    gltf = pygltflib.GLTF2().load(str(src))
    blob = bytearray(gltf.binary_blob())
    for node in gltf.nodes:
        if node.matrix is not None:
            m = list(node.matrix)
            m[12:15] = [v * factor for v in m[12:15]]
            node.matrix = m
        elif node.translation is not None:
            node.translation = [v * factor for v in node.translation]
    done: set[int] = set()
    for mesh in gltf.meshes:
        for prim in mesh.primitives:
            positions = [prim.attributes.POSITION] + [t.get("POSITION") for t in prim.targets or []]
            for index in positions:
                if index is not None and index not in done:
                    done.add(index)
                    _scale_accessor(gltf, blob, index, 3, slice(0, 3), factor)
    for skin in gltf.skins:
        if skin.inverseBindMatrices is not None and skin.inverseBindMatrices not in done:
            done.add(skin.inverseBindMatrices)
            _scale_accessor(gltf, blob, skin.inverseBindMatrices, 16, slice(12, 15), factor)
    for anim in gltf.animations:
        for channel in anim.channels:
            if channel.target.path == "translation":
                out = anim.samplers[channel.sampler].output
                if out not in done:
                    done.add(out)
                    _scale_accessor(gltf, blob, out, 3, slice(0, 3), factor)
    gltf.set_binary_blob(bytes(blob))
    gltf.save_binary(str(dst))
    return dst


def root_scaled_copy(src: Path, dst: Path, factor: float) -> Path:
    """Write ``src`` with a uniform ``scale`` of ``factor`` on its scene's root nodes."""
    gltf = pygltflib.GLTF2().load(str(src))
    for index in gltf.scenes[gltf.scene or 0].nodes:
        node = gltf.nodes[index]
        assert node.matrix is None
        node.scale = [factor * s for s in (node.scale or [1.0, 1.0, 1.0])]
    gltf.save_binary(str(dst))
    return dst
