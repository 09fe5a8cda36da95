"""Turning world-space joint motion into Pose rotations of the rest-relative convention.

``docs/conventions.md``: a Pose joint rotation ``q_j`` is a rest-relative delta in the joint's
world-aligned rest frame, and the deltas compose down the chain: the world orientation of joint
``j`` in a posed skeleton is ``D_j · G_j`` with ``D_j = D_parent · q_j`` (``G_j`` the global rest
rotation).  So, given each joint's world delta ``D_j = W_j(t) · G_j⁻¹`` from any source (BVH
forward kinematics, glTF node animation), the Pose rotation is the *local world-aligned delta*

    q_j = D_p⁻¹ · D_j

with ``p`` the nearest **mapped** ancestor.  Using the nearest mapped ancestor (not the direct
parent) folds the rotation of unmapped intermediate joints (CMU ``LHipJoint``, ``Neck1``) into
their mapped descendants, so world orientations of mapped bones are reproduced exactly on any
skeleton that has the same mapped bones, whatever its local bone axes.

The hips' world delta is split into a **heading** (rotation about +Y, to ``root_rotation``) and
the remainder (``q_hips = heading⁻¹ · D_hips``).  Fitting a clip to a particular target (missing
bones, a different rest pose) is :mod:`woz_app.character.fitting`.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from woz_app.motion import quat
from woz_app.motion.arrays import FloatArray

__all__ = ["heading_split", "local_deltas"]


def heading_split(q: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Split rotations into a heading about +Y and the remainder: ``q = heading · rest``.

    The heading is the yaw of the rotated facing direction (+Z projected onto the floor);
    where that is nearly vertical (the body lies face up or down) the twist of ``q`` about +Y
    is used instead.

    Parameters
    ----------
    q
        ``(n, 4)`` unit quaternions (world deltas of the hips).

    Returns
    -------
    tuple
        ``(heading, remainder)``, both ``(n, 4)``, sign-continuous over time.
    """
    q = np.asarray(q, dtype=np.float64).reshape(-1, 4)
    forward = quat.rotate(q, np.array([0.0, 0.0, 1.0]))
    flat = np.hypot(forward[:, 0], forward[:, 2])
    yaw = np.arctan2(forward[:, 0], forward[:, 2])
    twist = 2.0 * np.arctan2(q[:, 1], q[:, 3])
    yaw = np.where(flat > 1e-3, yaw, twist)
    heading = quat.make_continuous(quat.from_yaw(yaw))
    rest = quat.make_continuous(quat.mul(quat.conj(heading), q))
    return heading, rest


def local_deltas(
    world: Mapping[str, FloatArray], parent: Mapping[str, str | None]
) -> dict[str, FloatArray]:
    """Pose rotations ``q_j = D_p⁻¹ · D_j`` from world deltas.

    Parameters
    ----------
    world
        Channel name → ``(n, 4)`` world delta ``D_j = W_j · G_j⁻¹``.
    parent
        Channel name → the channel of its nearest mapped ancestor, ``None`` at the top.

    Returns
    -------
    dict
        Channel name → ``(n, 4)`` rest-relative rotation, sign-continuous over time.
    """
    out: dict[str, FloatArray] = {}
    for name, d in world.items():
        p = parent.get(name)
        q = d if p is None else quat.mul(quat.conj(world[p]), d)
        out[name] = quat.make_continuous(q)
    return out
