"""Schema entry of the built-in gaze motion ``<LookAt>`` (:mod:`woz_app.motion.lookat`)."""

from __future__ import annotations

from typing import Any

import numpy as np

from woz_app.motion.base import Motion
from woz_app.motion.lookat import LookAt
from woz_app.motion.xmlfile.build import Builder
from woz_app.motion.xmlfile.schema import Attr, Node, SpecError, TagSpec
from woz_app.motion.xmlfile.values import NAMES, NUMBER, POSITIVE, VEC3, enum_kind, shown

__all__ = ["LOOKAT_SPECS"]


def _vector(b: Builder, node: Node, attr: str) -> Any:
    value = b.signal_like(node, attr) if node.has(attr) else None
    if isinstance(value, tuple):
        return np.asarray(value, dtype=np.float64)
    return value


def _check(node: Node) -> None:
    if node.has("eye_height") and node.has("eye_position"):
        raise SpecError("give eye_height or eye_position, not both", "eye_position")
    share = node.values.get("head_share")
    if share is not None and not 0.0 <= float(share) <= 1.0:
        raise SpecError(f"{shown(share)} must be between 0 and 1", "head_share")


def _build(b: Builder, node: Node) -> Motion:
    eye_position = node.get("eye_position")
    joints = node.get("head_joints")
    return LookAt(
        _vector(b, node, "target"),
        eye_height=float(node.get("eye_height")),
        eye_position=None if eye_position is None else np.asarray(eye_position),
        head_share=float(node.get("head_share")),
        eye_yaw_limit=float(node.get("eye_yaw_limit")),
        eye_pitch_limit=float(node.get("eye_pitch_limit")),
        head_yaw_limit=float(node.get("head_yaw_limit")),
        head_pitch_limit=float(node.get("head_pitch_limit")),
        head_time=float(node.get("head_time")),
        eye_time=float(node.get("eye_time")),
        snap_after=float(node.get("snap_after")),
        weight=b.signal_like(node, "weight"),  # type: ignore[arg-type]
        root_position=_vector(b, node, "root_position"),
        heading=b.signal_like(node, "heading"),  # type: ignore[arg-type]
        head_joints=("neck", "head") if joints is None else tuple(joints),
        mode=str(node.get("mode")),
        layout=b.layout,
        name=node.name,
    )


LOOKAT = TagSpec(
    "LookAt",
    "motion",
    "primitive",
    "Built-in gaze: the eyes (`leftEye`/`rightEye`, or the `lookLeft/Right/Up/Down` "
    'expressions with `mode="expression"`) and the head chain turn towards `target`, a point '
    "(x y z metres) in scene space, usually an input such as `$participant_head` (fed with "
    "`behaviour.feed`; the behaviour package's `<Gaze>` drives it from the tracker).  The head "
    "takes `head_share` of the turn and whatever lies beyond the eye limits; the eyes lead "
    "(`eye_time`) and the head follows (`head_time`).  The target is moved into the "
    "character's frame with `root_position` and `heading` (feed `$character_root` and "
    "`$character_heading_deg`).  It defines only the joints it drives, so layer it with "
    "`Override` or `Add` over idle motion.  Live: it integrates forward in time (a backwards "
    "jump resets and snaps to the target).",
    attrs=(
        Attr(
            "target", VEC3, "point to look at, scene space", required=True, signal=True, units="m"
        ),
        Attr(
            "eye_height",
            NUMBER,
            "eye height when eye_position is not given",
            default=1.6,
            units="m",
        ),
        Attr(
            "eye_position",
            VEC3,
            "eyes in the character's frame (default 0 eye_height 0)",
            units="m",
        ),
        Attr("head_share", NUMBER, "fraction of the turn the head takes (0..1)", default=0.4),
        Attr("eye_yaw_limit", POSITIVE, "eyes' yaw range ±", default=30.0, units="deg"),
        Attr("eye_pitch_limit", POSITIVE, "eyes' pitch range ±", default=20.0, units="deg"),
        Attr("head_yaw_limit", POSITIVE, "head chain's yaw range ±", default=60.0, units="deg"),
        Attr("head_pitch_limit", POSITIVE, "head chain's pitch range ±", default=40.0, units="deg"),
        Attr("head_time", POSITIVE, "head follow time constant", default=0.25, units="s"),
        Attr("eye_time", POSITIVE, "eye follow time constant", default=0.05, units="s"),
        Attr(
            "snap_after", POSITIVE, "a longer time jump snaps to the target", default=1.0, units="s"
        ),
        Attr("weight", NUMBER, "fades the whole gaze (0..1)", default=1.0, signal=True),
        Attr(
            "root_position",
            VEC3,
            "character's root, scene space (default origin)",
            signal=True,
            units="m",
        ),
        Attr(
            "heading", NUMBER, "character's heading about +Y", default=0.0, signal=True, units="deg"
        ),
        Attr(
            "head_joints",
            NAMES,
            "head chain, from upperChest neck head (default neck head)",
            channels="joints",
        ),
        Attr(
            "mode",
            enum_kind(("bone", "expression")),
            "eyes as bones or look expressions",
            default="bone",
        ),
    ),
    example='<LookAt name="gaze" target="$participant_head" root_position="$character_root" '
    'heading="$character_heading_deg"/>',
    build=_build,
    check=_check,
)

LOOKAT_SPECS: tuple[TagSpec, ...] = (LOOKAT,)
