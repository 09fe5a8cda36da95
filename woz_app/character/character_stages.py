"""The pose stages a character brings (:mod:`woz_app.character.pose_stages`), in their order.

Two places in the pipeline (DESIGN §3): **base stages** sit directly on the behaviour's motion,
under clips and utterances (the relaxed arms-down stance fills the channels the behaviour
leaves alone, so no character shows its T-pose rest); **secondary stages** sit on top of
everything, on the pose the participant sees (VRM lookAt range maps, node constraints, then
spring bones, the order the VRM 1.0 specification gives).

A character without the data a stage needs (no arms to relax, no spring bones) simply has no
such stage; with no stages the wrapped motion is returned unchanged.
"""

from __future__ import annotations

from collections.abc import Sequence

from woz_app.character.model import Character
from woz_app.character.node_constraints import node_constraint_stages
from woz_app.character.pose_stages import PoseStage, StagedMotion
from woz_app.character.relaxed_stance import relaxed_stance_stages
from woz_app.character.spring_stage import spring_bone_stages
from woz_app.character.vrm_look_at import vrm_look_at_stages
from woz_app.motion.base import Motion
from woz_app.motion.pose import Pose

__all__ = [
    "apply_stages",
    "base_stages",
    "secondary_stages",
    "with_base_stages",
    "with_secondary_stages",
]


def base_stages(character: Character | None) -> list[PoseStage]:
    """Return the stages under the behaviour for ``character`` (``None``: none)."""
    if character is None:
        return []
    stages: list[PoseStage] = []
    stages.extend(relaxed_stance_stages(character))
    return stages


def secondary_stages(character: Character | None) -> list[PoseStage]:
    """Return the stages over everything for ``character`` (``None``: none)."""
    if character is None:
        return []
    stages: list[PoseStage] = []
    stages.extend(vrm_look_at_stages(character))
    stages.extend(node_constraint_stages(character))
    stages.extend(spring_bone_stages(character))
    return stages


def with_base_stages(motion: Motion, character: Character | None) -> Motion:
    """Return ``motion`` with ``character``'s base stages (``motion`` itself without any)."""
    stages = base_stages(character)
    return StagedMotion(motion, stages) if stages else motion


def with_secondary_stages(motion: Motion, character: Character | None) -> Motion:
    """Return ``motion`` with ``character``'s secondary stages (``motion`` itself without any)."""
    stages = secondary_stages(character)
    return StagedMotion(motion, stages) if stages else motion


def apply_stages(pose: Pose, t: float, stages: Sequence[PoseStage]) -> Pose:
    """Return ``pose`` after ``stages`` at time ``t`` (one-off poses: ``woz-app render``)."""
    for stage in stages:
        joints, morphs = stage.channels()
        layout = pose.layout.extended(joints, morphs)
        if layout != pose.layout:
            pose = pose.with_layout(layout)
        pose = stage.apply(pose, t)
    return pose
