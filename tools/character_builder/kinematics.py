"""Forward and inverse kinematics on the bundled character's rig (world-aligned frames).

With identity rest rotations, a joint's world rotation is the product of the Pose rotations
down its chain, ``R_root · q_hips · … · q_j``, and its world position is the parent's position
plus the parent's world rotation applied to the rest offset.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from scipy.spatial.transform import Rotation as R

from tools.character_builder.rig import BONES, PARENT, REST
from woz_app.motion.pose import FloatArray

__all__ = ["forward", "leg_ik", "min_arc"]


def forward(
    rotations: Mapping[str, R],
    root_position: FloatArray | None = None,
    root_rotation: R | None = None,
) -> dict[str, tuple[FloatArray, R]]:
    """Return each bone's world ``(position, rotation)``."""
    rp = np.zeros(3) if root_position is None else np.asarray(root_position, dtype=np.float64)
    rr = R.identity() if root_rotation is None else root_rotation
    out: dict[str, tuple[FloatArray, R]] = {}
    for b in BONES:
        par = PARENT[b]
        q = rotations.get(b, R.identity())
        if par is None:
            out[b] = (rp + rr.apply(REST[b]), rr * q)
        else:
            pp, pr = out[par]
            out[b] = (pp + pr.apply(REST[b] - REST[par]), pr * q)
    return out


def min_arc(a: FloatArray, b: FloatArray) -> R:
    """Return the smallest rotation taking direction ``a`` to direction ``b``."""
    a = a / np.linalg.norm(a)
    b = b / np.linalg.norm(b)
    axis = np.cross(a, b)
    s = np.linalg.norm(axis)
    c = float(np.clip(a @ b, -1.0, 1.0))
    if s < 1e-12:
        return R.identity()
    return R.from_rotvec(axis / s * np.arctan2(s, c))


def leg_ik(
    side: str,
    hip_world: FloatArray,
    parent_rot: R,
    ankle_world: FloatArray,
    foot_rot_world: R,
    knee_dir_world: FloatArray,
) -> dict[str, R]:
    """Return ``{UpperLeg, LowerLeg, Foot}`` rotations (Pose convention) for a foot target.

    The ankle goes to ``ankle_world`` and the foot gets the world rotation ``foot_rot_world``.

    ``parent_rot`` is the hips' world rotation; the knee bends towards ``knee_dir_world``.
    Out-of-reach targets are clamped to 99.9 % of the leg length.
    """
    up, lo, ft = f"{side}UpperLeg", f"{side}LowerLeg", f"{side}Foot"
    u0 = parent_rot.apply(REST[lo] - REST[up])
    l0 = parent_rot.apply(REST[ft] - REST[lo])
    l1, l2 = np.linalg.norm(u0), np.linalg.norm(l0)
    v = ankle_world - hip_world
    d = float(np.linalg.norm(v))
    d = min(d, 0.999 * float(l1 + l2))
    dirv = v / np.linalg.norm(v)
    cos_a = np.clip((l1 * l1 + d * d - l2 * l2) / (2.0 * l1 * d), -1.0, 1.0)
    alpha = np.arccos(cos_a)
    perp = knee_dir_world - (knee_dir_world @ dirv) * dirv
    perp /= np.linalg.norm(perp)
    knee = hip_world + l1 * (np.cos(alpha) * dirv + np.sin(alpha) * perp)
    ankle = hip_world + dirv * d
    # world rotations of the thigh and shin (minimal arcs from their rest directions)
    w_up = min_arc(u0, knee - hip_world) * parent_rot
    w_lo = min_arc(w_up.apply(parent_rot.inv().apply(l0)), ankle - knee) * w_up
    q_up = parent_rot.inv() * w_up
    q_lo = w_up.inv() * w_lo
    q_ft = w_lo.inv() * foot_rot_world
    return {up: q_up, lo: q_lo, ft: q_ft}
