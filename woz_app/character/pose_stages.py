"""Character-specific work after the motion tree: :class:`PoseStage` and :class:`StagedMotion`.

Some of what a character does depends on its own skeleton, not on the behaviour: the relaxed
arms-down stance under a behaviour that leaves the arms alone, VRM lookAt range maps, VRM
spring bones and node constraints.  Each is a :class:`PoseStage`: a function of a pose and
its time to a pose, applied in order after the behaviour's motion tree is sampled.

:class:`StagedMotion` wraps a motion with its stages and is itself a motion, so the desk, the
participant window, ``woz-app render`` and a replay all see the same poses for the same time
and seed.  A stage may keep state (a spring bone's velocities), but it must advance that state
only from the times it is given, in fixed steps, so that sampling the same times gives the
same poses however often and at whatever frame rate they are sampled (a time earlier than
the last restarts the stage from its rest state: :meth:`PoseStage.reset`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from woz_app.motion.base import Motion, wrap
from woz_app.motion.errors import MotionError
from woz_app.motion.pose import ChannelLayout, Pose

__all__ = ["PoseStage", "StagedMotion", "with_joint_rotations"]


@runtime_checkable
class PoseStage(Protocol):
    """One step after the motion tree (see the module docstring)."""

    name: str
    """A short name for messages (``"spring bones"``)."""

    def channels(self) -> tuple[tuple[str, ...], tuple[str, ...]]:
        """Return the (joint names, morph names) this stage may write.

        :class:`StagedMotion` adds them to its layout, so the poses it returns can hold them.
        """
        ...

    def apply(self, pose: Pose, t: float) -> Pose:
        """Return the pose after this stage at time ``t`` seconds (``pose`` is not modified)."""
        ...

    def reset(self) -> None:
        """Forget any state (called when time runs backwards, and on restart)."""
        ...


class StagedMotion(Motion):
    """``motion`` followed by ``stages`` in order; events and layout pass to ``motion``.

    With no stages it returns ``motion``'s poses unchanged (the same objects).  Its name is
    ``motion``'s unless one is given.
    """

    def __init__(self, motion: Motion, stages: Sequence[PoseStage], *, name: str | None = None):
        if not isinstance(motion, Motion):
            raise MotionError(f"StagedMotion: {motion!r} is not a motion")
        self.stages = tuple(stages)
        self.name = name if name is not None else motion.name  # it stands for the motion
        joints: list[str] = []
        morphs: list[str] = []
        for stage in self.stages:
            stage_joints, stage_morphs = stage.channels()
            joints.extend(stage_joints)
            morphs.extend(stage_morphs)
        layout: ChannelLayout = motion.layout.extended(joints, morphs)
        self.layout = layout
        self._last_t: float | None = None
        # it stands for the motion (the desk plays clips on that): the motion moves onto the
        # stages' layout in place, so its poses already hold their channels; copied if owned
        self.child = wrap(motion, layout)

    @property
    def children(self) -> Sequence[Motion]:
        """The wrapped motion."""
        return (self.child,)

    @property
    def duration(self) -> float:
        """The wrapped motion's duration."""
        return self.child.duration

    def child_time(self, child: Motion, t: float) -> float:
        """Return ``t`` unchanged."""
        return t

    def on_restart(self) -> None:
        """Reset every stage."""
        self._reset()

    def _reset(self) -> None:
        for stage in self.stages:
            stage.reset()
        self._last_t = None

    def sample(self, t: float) -> Pose:
        """Return the stages applied in order to ``motion(t)``.

        A ``t`` earlier than the last one resets the stages first (a replay scrubbed back).
        """
        pose = self.child.sample(t)
        if not self.stages:
            return pose
        if self._last_t is not None and t < self._last_t:
            self._reset()
        self._last_t = t
        if pose.layout != self.layout:
            pose = pose.with_layout(self.layout)
        for stage in self.stages:
            pose = stage.apply(pose, t)
        return pose


def with_joint_rotations(
    pose: Pose, rotations: npt.NDArray[np.float64], joint_mask: npt.NDArray[np.bool_]
) -> Pose:
    """Return ``pose`` with its joint rotations and joint mask replaced (arrays not copied).

    ``rotations`` is ``(n_joints, 4)`` and ``joint_mask`` ``(n_joints,)`` in ``pose.layout``;
    the morphs and the root are ``pose``'s.  Stages copy ``pose.rotations`` and
    ``pose.joint_mask``, write the joints they set, and return this.
    """
    return Pose(
        pose.layout,
        rotations,
        joint_mask,
        pose.weights,
        pose.morph_mask,
        pose.defined_root_position,
        pose.defined_root_rotation,
        any_joint=bool(joint_mask.any()),
        any_morph=pose.any_morph,
    )
