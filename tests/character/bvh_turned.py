"""Rotated copies of real BVH files: the whole performance turned about the file's up axis.

:func:`write_turned_bvh` rewrites the root joint's channels so that every joint's world
position becomes ``Y(θ) · p`` (the root's rotation pre-multiplied by the turn, its position
rotated); the hierarchy, the other joints' channels and the zero pose are unchanged, so the
copy is the same motion performed facing θ degrees further round (+Z towards +X).  The root's
OFFSET is written as zero and its position channels carry the whole position, so no
offset-or-absolute guess of the reader can change the result.  :func:`hip_line_facing` is an
independent reading of a performer's facing from the file's own forward kinematics.
"""

from __future__ import annotations

import math
import re
import warnings
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from woz_app.character.bvh import BvhFile, load_bvh

__all__ = ["hip_line_facing", "write_turned_bvh", "yaw_matrix"]


def yaw_matrix(degrees: float) -> np.ndarray:
    """Rotation matrix about +Y by ``degrees`` (+Z towards +X)."""
    return Rotation.from_euler("y", degrees, degrees=True).as_matrix()


def write_turned_bvh(src: Path, dst: Path, degrees: float) -> Path:
    """Write ``src`` turned by ``degrees`` about +Y (a Y-up file) to ``dst``; return ``dst``."""
    bvh = load_bvh(src)
    root = bvh.joints[0]
    order = root.rotation_order
    assert len(order) == 3 and all(f"{a}position" in root.channels for a in "XYZ"), root.channels
    turn = Rotation.from_euler("y", degrees, degrees=True)
    rot = Rotation.from_quat(bvh.local_rotations()[:, 0])
    pos = bvh.local_translations()[:, 0]
    with warnings.catch_warnings():  # gimbal lock: another angle triple, the same rotation
        warnings.simplefilter("ignore", UserWarning)
        new_rot = (turn * rot).as_euler(order, degrees=True)  # upper case: intrinsic
    new_pos = turn.apply(pos)
    frames = np.array(bvh.frames, dtype=np.float64)
    start = bvh.channel_start[0]
    for k, chan in enumerate(root.channels):
        axis = "XYZ".index(chan[0])
        if chan.endswith("rotation"):
            frames[:, start + k] = new_rot[:, order.index(chan[0])]
        else:
            frames[:, start + k] = new_pos[:, axis]
    text = src.read_text(encoding="utf-8", errors="strict")
    head = text[: text.index("MOTION")]
    head = re.sub(r"(ROOT[^{]*\{\s*OFFSET)[^\n]*", r"\1 0.0 0.0 0.0", head, count=1)
    rows = "\n".join(" ".join(f"{v:.6f}" for v in row) for row in frames)
    dst.write_text(
        f"{head}MOTION\nFrames: {bvh.n_frames}\nFrame Time: {bvh.frame_time!r}\n{rows}\n",
        encoding="utf-8",
    )
    return dst


def hip_line_facing(bvh: BvhFile, left: str, right: str, frames: list[int]) -> float:
    """Facing in degrees (``atan2(x, z)``) of ``(left − right) × up``, averaged over frames."""
    _, g_pos = bvh.forward_kinematics()
    total = np.zeros(3)
    for k in frames:
        line = g_pos[k, bvh.index(left)] - g_pos[k, bvh.index(right)]
        f = np.cross(line, [0.0, 1.0, 0.0])
        f[1] = 0.0
        total += f / np.linalg.norm(f)
    return math.degrees(math.atan2(total[0], total[2]))
