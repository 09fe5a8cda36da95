"""Smooth skin weights from labelled primitives and distances to bone segments.

Each vertex follows the bone of the primitive it lies on, blended with that bone's parent and
children by distance to their segments.

Blending uses a gaussian of the *excess* distance to a neighbour's segment, with a width that
grows with the local flesh radius, so joints bend over a region about one limb radius long
(no candy-wrapper twist and no hard seam).  At most four influences, normalised.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from tools.character_builder.rig import BONES, PARENT, children, segment
from tools.character_builder.sdf import SDF
from woz_app.motion.pose import FloatArray

__all__ = ["BONE_INDEX", "finalise", "labelled_weights", "segment_distance"]

IntArray = npt.NDArray[np.int64]

BONE_INDEX: dict[str, int] = {b: i for i, b in enumerate(BONES)}


def segment_distance(p: FloatArray, bone: str) -> FloatArray:
    """Return the distance (m) from points ``p`` to the bone's segment."""
    a, b = segment(bone)
    ab = b - a
    t = np.clip(((p - a) @ ab) / max(float(ab @ ab), 1e-12), 0.0, 1.0)
    return np.asarray(np.linalg.norm(p - (a + t[:, None] * ab), axis=1))


def labelled_weights(
    p: FloatArray,
    labels: Sequence[tuple[str, SDF]],
    allowed: set[str] | None = None,
    width: float = 0.45,
) -> FloatArray:
    """Return dense weights ``(n, n_bones)`` for points on a part built from ``labels``."""
    n = p.shape[0]
    dist = np.stack([f(p) for _, f in labels], axis=1)
    primary_idx = np.argmin(dist, axis=1)
    primary = np.array([BONE_INDEX[labels[i][0]] for i in range(len(labels))])[primary_idx]
    dense = np.zeros((n, len(BONES)))
    seg_cache: dict[str, FloatArray] = {}

    def seg(b: str) -> FloatArray:
        if b not in seg_cache:
            seg_cache[b] = segment_distance(p, b)
        return seg_cache[b]

    for bi in np.unique(primary):
        bone = BONES[bi]
        rows = np.flatnonzero(primary == bi)
        family = [bone]
        par = PARENT[bone]
        if par is not None:
            family.append(par)
        family += children(bone)
        if allowed is not None:
            family = [f for f in family if f in allowed or f == bone]
        d = np.stack([seg(f)[rows] for f in family], axis=1)
        dmin = d.min(axis=1, keepdims=True)
        sigma = width * np.maximum(d[:, :1], 0.006)
        w = np.exp(-(((d - dmin) / sigma) ** 2))
        w[:, 0] = np.maximum(w[:, 0], 1e-3)
        for k, f in enumerate(family):
            dense[rows, BONE_INDEX[f]] += w[:, k]
    return dense


def finalise(dense: FloatArray) -> tuple[IntArray, FloatArray]:
    """Keep the four largest weights per vertex, normalised: ``(joints, weights)``."""
    order = np.argsort(-dense, axis=1, kind="stable")[:, :4]
    w = np.take_along_axis(dense, order, axis=1)
    w = np.where(w < 1e-3 * w[:, :1], 0.0, w)
    w /= w.sum(axis=1, keepdims=True)
    joints = np.where(w > 0, order, 0)
    # round to float32 and renormalise so the sums are exact in the file
    w32 = w.astype(np.float32)
    w32[:, 0] += np.float32(1.0) - w32.sum(axis=1)
    return joints.astype(np.int64), w32.astype(np.float64)
