"""What a plan step produces: :class:`PoseBatch` arrays over a fixed :class:`Channels` set.

A plan evaluates ``B`` characters at once.  Every pose-valued register holds a
:class:`PoseBatch`: rotations ``(B, J, 4)``, weights ``(B, M)`` and optional root arrays
``(B, 3)`` / ``(B, 4)``, all in the layout order of the plan.  Which channels are defined is
decided when the plan is compiled (:class:`Channels`), never per frame; undefined channels hold
the neutral value (identity rotation, weight 0), the invariant :mod:`woz_app.motion.ops` keeps.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from woz_app.motion.arrays import BoolArray, FloatArray
from woz_app.motion.pose import ChannelLayout, Pose

__all__ = ["Channels", "PoseBatch", "neutral_rotations"]


@dataclass(frozen=True, eq=False)
class Channels:
    """The channels a step's poses define: the same for every character and every frame.

    Attributes
    ----------
    joints, morphs
        Read-only ``(J,)`` / ``(M,)`` masks in layout order.
    root_position, root_rotation
        Whether the root position / rotation is defined.
    any_joints, any_morphs
        Whether any joint / morph is defined (kept, for the per-frame paths).
    """

    joints: BoolArray
    morphs: BoolArray
    root_position: bool
    root_rotation: bool
    any_joints: bool
    any_morphs: bool

    @property
    def any_joint(self) -> bool:
        """Whether at least one joint is defined."""
        return self.any_joints

    @property
    def any_morph(self) -> bool:
        """Whether at least one morph is defined."""
        return self.any_morphs

    def same_joints(self, other: Channels) -> bool:
        """Whether both define exactly the same joints."""
        return self.joints is other.joints or bool(np.array_equal(self.joints, other.joints))

    def same_morphs(self, other: Channels) -> bool:
        """Whether both define exactly the same morphs."""
        return self.morphs is other.morphs or bool(np.array_equal(self.morphs, other.morphs))

    @classmethod
    def of(
        cls, joints: BoolArray, morphs: BoolArray, root_position: bool, root_rotation: bool
    ) -> Channels:
        """Build from masks (copied and frozen)."""
        jm = np.array(joints, dtype=bool)
        mm = np.array(morphs, dtype=bool)
        jm.setflags(write=False)
        mm.setflags(write=False)
        return cls(jm, mm, bool(root_position), bool(root_rotation), bool(jm.any()), bool(mm.any()))

    def signature(self) -> tuple[bytes, bytes, bool, bool]:
        """Return a hashable summary (the same for plans of the same structure)."""
        return (
            self.joints.tobytes(),
            self.morphs.tobytes(),
            self.root_position,
            self.root_rotation,
        )


class PoseBatch:
    """The poses of ``B`` characters at one instant (arrays in layout order; see module).

    Attributes
    ----------
    rotations
        ``(B, J, 4)`` rest-relative unit quaternions.
    weights
        ``(B, M)`` morph weights.
    root_position, root_rotation
        ``(B, 3)`` / ``(B, 4)``, or ``None`` when the channels leave the root undefined.
    """

    __slots__ = ("root_position", "root_rotation", "rotations", "weights")

    def __init__(
        self,
        rotations: FloatArray,
        weights: FloatArray,
        root_position: FloatArray | None,
        root_rotation: FloatArray | None,
    ) -> None:
        self.rotations = rotations
        self.weights = weights
        self.root_position = root_position
        self.root_rotation = root_rotation

    def pose(self, b: int, layout: ChannelLayout, channels: Channels) -> Pose:
        """Character ``b``'s pose; its arrays are views of this batch's arrays."""
        rp = self.root_position
        rr = self.root_rotation
        return Pose(
            layout,
            self.rotations[b],
            channels.joints,
            self.weights[b],
            channels.morphs,
            None if rp is None else rp[b],
            None if rr is None else rr[b],
            any_joint=channels.any_joint,
            any_morph=channels.any_morph,
        )


def neutral_rotations(batch: int, joints: int) -> FloatArray:
    """Return ``(batch, joints, 4)`` identity quaternions (a new array)."""
    out = np.zeros((batch, joints, 4))
    out[..., 3] = 1.0
    return out
