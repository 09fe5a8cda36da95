"""Schema entries of the primitives, signals, transforms and combiners."""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from woz_app.motion import quat
from woz_app.motion.base import Motion
from woz_app.motion.combiners import Add, Blend, MultiBlend, Override, Subtract
from woz_app.motion.keyframes import Keyframes
from woz_app.motion.pose import ChannelLayout, Pose
from woz_app.motion.primitives import Procedural, ProceduralFn, Zero
from woz_app.motion.signals import Const, Curve, Signal, SignalValue, as_signal
from woz_app.motion.transforms import (
    Mask,
    Reposition,
    Scale,
    SubMotion,
    TimeOffset,
    TimeScale,
    TimeWarp,
)
from woz_app.motion.xmlfile.build import Builder
from woz_app.motion.xmlfile.schema import Attr, Children, Node, SpecError, TagSpec
from woz_app.motion.xmlfile.values import (
    BOOL,
    FLOAT_LIST,
    INTERPOLATION,
    NAME,
    NAMES,
    NONNEG,
    NUMBER,
    POSITIVE,
    POSITIVE_INT,
    QUAT,
    STRING,
    VEC3,
    enum_kind,
    shown,
)

__all__ = ["BASIC_SPECS"]

ONE_MOTION = Children(1, 1, doc="one motion")
MOTIONS = Children(1, None, doc="one or more motions")
TWO_MOTIONS = Children(2, 2, doc="two motions: first, second")


# ---------------------------------------------------------------------- keyframes
_KEY_CHANNELS = ("joint", "morph", "root", "root_euler")


def _check_key(node: Node) -> None:
    given = [c for c in _KEY_CHANNELS if c in node.values]
    if len(given) != 1:
        raise SpecError(
            "a <Key> sets exactly one channel: joint= (with quat= or euler=), morph= (with "
            "value=), root= or root_euler=",
            given[1] if len(given) > 1 else None,
        )
    kind = given[0]
    allowed = {"t", kind} | (
        {"quat", "euler"} if kind == "joint" else {"value"} if kind == "morph" else set()
    )
    for key in node.values:
        if key not in allowed:
            raise SpecError(f"{shown(key)} does not go with {kind}= in a <Key>", key)
    if kind == "joint" and ("quat" in node.values) == ("euler" in node.values):
        raise SpecError('a joint key needs exactly one of quat="x y z w" or euler="x y z"', "quat")
    if kind == "joint" and "quat" in node.values:
        if float(np.linalg.norm(node.values["quat"])) < 1e-9:
            raise SpecError("the quaternion is zero", "quat")
    if kind == "morph" and "value" not in node.values:
        raise SpecError("a morph key needs value=", "value")


def _key_channel(key: Node) -> tuple[str, str]:
    v = key.values
    if "joint" in v:
        return "joint", str(v["joint"])
    if "morph" in v:
        return "morph", str(v["morph"])
    return ("root", "") if "root" in v else ("root_euler", "")


def _check_keyframes(node: Node) -> None:
    has_src = "src" in node.values
    if has_src and node.children:
        raise SpecError("give either src= or <Key> children, not both", "src")
    if has_src and "duration" in node.values:
        raise SpecError("duration= is for inline keys (a clip file has its own)", "duration")
    if not has_src and not node.children:
        raise SpecError('a <Keyframes> needs <Key> children or src="clip file"')
    seen: dict[tuple[str, str, float], Node] = {}
    for key in node.children:
        channel = (*_key_channel(key), float(key.values["t"]))
        if channel in seen:
            raise SpecError(
                f"two keys at t={channel[2]:g} on the same channel (the other is on line "
                f"{seen[channel].line})",
                "t",
                key,
            )
        seen[channel] = key


def _build_keyframes(b: Builder, node: Node) -> Motion:
    interp = node.get("interpolation")
    if "src" in node.values:
        clip = b.clip_source(node)
        return Keyframes(clip, interpolation=interp, layout=b.layout, name=node.name)
    rotations: dict[str, list[tuple[float, Any]]] = {}
    weights: dict[str, list[tuple[float, float]]] = {}
    root_pos: list[tuple[float, Any]] = []
    root_rot: list[tuple[float, Any]] = []
    for key in node.children:
        v = key.values
        t = float(v["t"])
        if "joint" in v:
            q = np.asarray(v["quat"]) if "quat" in v else quat.from_euler(v["euler"])
            rotations.setdefault(str(v["joint"]), []).append((t, q))
        elif "morph" in v:
            weights.setdefault(str(v["morph"]), []).append((t, float(v["value"])))
        elif "root" in v:
            root_pos.append((t, np.asarray(v["root"])))
        else:
            root_rot.append((t, quat.from_euler(v["root_euler"])))
    duration = node.get("duration")
    return Keyframes.from_keys(
        rotations,
        weights,
        root_pos or None,
        root_rot or None,
        interpolation=interp or "cubic",
        duration=None if duration is None else float(duration),
        name=node.name,
        layout=b.layout,
    )


KEY = TagSpec(
    "Key",
    "part",
    "primitive",
    "One key of a `Keyframes` clip: a time and one channel value.  Rotations are "
    '`quat="x y z w"` or `euler="x y z"` (degrees, intrinsic XYZ), rest-relative.',
    attrs=(
        Attr("t", NONNEG, "key time", required=True, units="s"),
        Attr("joint", NAME, "VRM humanoid bone the key rotates", channels="joints"),
        Attr("quat", QUAT, "rotation as a unit quaternion (x y z w)"),
        Attr("euler", VEC3, "rotation as intrinsic XYZ Euler angles", units="deg"),
        Attr("morph", NAME, "morph/expression the key sets", channels="morphs"),
        Attr("value", NUMBER, "morph weight (usually 0..1)"),
        Attr("root", VEC3, "root position x y z", units="m"),
        Attr("root_euler", VEC3, "root rotation (heading) as XYZ Euler angles", units="deg"),
    ),
    check=_check_key,
)

KEYFRAMES = TagSpec(
    "Keyframes",
    "motion",
    "primitive",
    "A keyframed clip, from inline `<Key>` children or from a clip file (`src=`: woz clip "
    "JSON; `.bvh` and `file.glb#clip` when the application registers those loaders).  "
    "Before the first key the first value holds, after the last the last value holds.",
    attrs=(
        Attr(
            "interpolation",
            INTERPOLATION,
            "cubic (C1, through the keys), linear (slerp/lerp) or step; default cubic for "
            "inline keys, each track's own for src= clips",
        ),
        Attr("src", STRING, "clip file, relative to the behaviour file (`file.glb#clip`)"),
        Attr("duration", NONNEG, "length when longer than the last key", units="s"),
    ),
    children=Children(0, None, frozenset({"Key"}), "<Key> elements"),
    example="""<Keyframes name="nod" interpolation="cubic">
  <Key t="0"   joint="head" euler="0 0 0"/>
  <Key t="0.3" joint="head" euler="12 0 0"/>
  <Key t="0.7" joint="head" euler="0 0 0"/>
</Keyframes>""",
    build=_build_keyframes,
    check=_check_keyframes,
)


# ---------------------------------------------------------------------- primitives
def _look(joints: tuple[str, ...], layout: ChannelLayout) -> ProceduralFn:
    """``fn(t, {yaw, pitch})``: rotate ``joints`` by ``Rx(pitch/n) · Ry(yaw/n)`` (degrees)."""
    share = 0.5 * math.pi / 180.0 / max(1, len(joints))  # half-angle radians per degree
    idx = np.array([layout.joint_index[j] for j in joints], dtype=np.intp)
    mask = np.zeros(layout.n_joints, dtype=bool)
    mask[idx] = True
    mask.setflags(write=False)
    no_morphs = np.zeros(layout.n_morphs, dtype=bool)
    no_morphs.setflags(write=False)
    weights = np.zeros(layout.n_morphs)
    weights.setflags(write=False)
    template = np.zeros((layout.n_joints, 4))
    template[:, 3] = 1.0

    def fn(t: float, values: Mapping[str, SignalValue]) -> Pose:
        del t
        hy = _scalar(values.get("yaw", 0.0)) * share
        hp = _scalar(values.get("pitch", 0.0)) * share
        sy, cy, sp, cp = math.sin(hy), math.cos(hy), math.sin(hp), math.cos(hp)
        rot = template.copy()
        rot[idx] = (sp * cy, cp * sy, sp * sy, cp * cy)  # Rx(pitch) · Ry(yaw), xyzw
        return Pose(layout, rot, mask, weights, no_morphs)

    return fn


def _scalar(v: SignalValue | float) -> float:
    return float(v) if isinstance(v, float | int) else float(np.asarray(v).reshape(-1)[0])


def _build_procedural(b: Builder, node: Node) -> Motion:
    joints = tuple(node.get("joints") or ("head",))
    inputs = {k: as_signal(b.signal_like(node, k)) for k in ("yaw", "pitch")}
    duration = node.get("duration")
    return Procedural(
        _look(joints, b.layout),
        inputs=inputs,
        duration=math.inf if duration is None else float(duration),
        layout=b.layout,
        name=node.name,
    )


PROCEDURAL = TagSpec(
    "Procedural",
    "motion",
    "primitive",
    'A motion computed by a built-in function.  `function="look"` turns the listed joints '
    "by `yaw` (about +Y, positive to the character's left) and `pitch` (about +X, positive "
    "down), shared equally among them; feed both from inputs for a live gaze layer.  "
    "Python code can use any function (`woz_app.motion.Procedural`).",
    attrs=(
        Attr("function", enum_kind(("look",)), "which built-in function", required=True),
        Attr("joints", NAMES, "joints it turns (default head)", channels="joints"),
        Attr("yaw", NUMBER, "total yaw", default=0.0, signal=True, random=True, units="deg"),
        Attr("pitch", NUMBER, "total pitch", default=0.0, signal=True, random=True, units="deg"),
        Attr("duration", NONNEG, "length (default unbounded)", units="s"),
    ),
    example='<Procedural name="gaze" function="look" joints="neck head" yaw="$gaze_yaw" '
    'pitch="$gaze_pitch"/>',
    build=_build_procedural,
)


ZERO = TagSpec(
    "Zero",
    "motion",
    "primitive",
    "The rest pose on every channel (identity rotations, zero weights, root at the origin) "
    "for `duration` seconds: blending with it fades towards rest, sequencing into it rests.",
    attrs=(Attr("duration", NONNEG, "length", default=0.0, random=True, units="s"),),
    example='<Zero name="rest" duration="uniform(2, 6)"/>',
    build=lambda b, n: Zero(b.number(n, "duration"), layout=b.layout, name=n.name),
)


# ---------------------------------------------------------------------- signals
def _vector(values: tuple[float, ...]) -> float | np.ndarray[Any, Any]:
    return float(values[0]) if len(values) == 1 else np.asarray(values)


def _check_curve(node: Node) -> None:
    times = node.values["times"]
    values = node.values["values"]
    width = int(node.get("width"))
    if len(values) != len(times) * width:
        raise SpecError(
            f"{len(times)} times with width {width} need {len(times) * width} values, "
            f"got {len(values)}",
            "values",
        )
    if times[0] < 0 or any(b <= a for a, b in itertools.pairwise(times)):
        raise SpecError("times must be >= 0 and strictly increasing", "times")


def _build_curve(b: Builder, node: Node) -> Signal:
    del b
    width = int(node.get("width"))
    values = np.asarray(node.values["values"], dtype=np.float64)
    vals = values if width == 1 else values.reshape(-1, width)
    return Curve(node.values["times"], vals, node.get("interpolation"), name=node.name)


def _build_const(b: Builder, node: Node) -> Signal:
    value = node.get("value")
    if isinstance(value, tuple):
        return Const(_vector(value), name=node.name)
    return Const(b.number(node, "value"), name=node.name)


def _build_input(b: Builder, node: Node) -> Signal:
    return b.input(str(node.values["name"]), _vector(node.get("default")))


CURVE = TagSpec(
    "Curve",
    "signal",
    "signal",
    "A keyed curve of time: `values` at `times`, held before the first and after the last "
    "time.  With `width` > 1 each time has that many values (a vector curve).",
    attrs=(
        Attr("times", FLOAT_LIST, "key times, increasing", required=True, units="s"),
        Attr("values", FLOAT_LIST, "values, `width` per time", required=True),
        Attr("interpolation", INTERPOLATION, "linear, cubic or step", default="linear"),
        Attr("width", POSITIVE_INT, "numbers per key", default=1),
    ),
    example='<Curve name="ramp" times="0 2" values="0 1"/>',
    build=_build_curve,
    check=_check_curve,
)

CONST = TagSpec(
    "Const",
    "signal",
    "signal",
    "A constant signal (one number, a random number re-drawn at each restart, or a vector).",
    attrs=(Attr("value", FLOAT_LIST, "the value", default=(0.0,), random=True),),
    example='<Const name="half" value="0.5"/>',
    build=_build_const,
)

INPUT = TagSpec(
    "Input",
    "signal",
    "signal",
    "A live input by name, fed from Python (`behaviour.feed(name, t, value)`) in the "
    "behaviour's own time (the desk feeds no inputs yet); it holds the last value fed and reads "
    "`default` before the first.  "
    "`$name` anywhere refers to it (and to an input not declared at all, which reads 0).",
    attrs=(
        Attr("name", NAME, "the input's name", required=True),
        Attr(
            "default",
            FLOAT_LIST,
            "value before the first sample (one or more numbers)",
            default=(0.0,),
        ),
    ),
    example='<Input name="gaze_yaw" default="0"/>',
    build=_build_input,
)


# ---------------------------------------------------------------------- transforms
def _one(b: Builder, n: Node) -> Motion:
    return b.children(n)[0]


TRANSFORMS = (
    TagSpec(
        "TimeScale",
        "motion",
        "transform",
        "Plays its child `factor` times faster: g(factor·t); duration d / factor.",
        attrs=(Attr("factor", POSITIVE, "speed factor", default=1.0, random=True),),
        children=ONE_MOTION,
        example='<TimeScale name="slow_nod" factor="0.5"><Use name="nod"/></TimeScale>',
        build=lambda b, n: TimeScale(_one(b, n), b.number(n, "factor"), name=n.name),
    ),
    TagSpec(
        "TimeWarp",
        "motion",
        "transform",
        "Samples its first child at h(t), the second child a signal; duration = h's.",
        children=Children(
            2, 2, frozenset({"motion", "signal"}), "a motion, then a signal h", signal_last=True
        ),
        example="""<TimeWarp name="warped">
  <Use name="nod"/>
  <Curve times="0 2" values="0 0.7" interpolation="cubic"/>
</TimeWarp>""",
        build=lambda b, n: TimeWarp(b.motion(n.children[0]), b.signal(n.children[1]), name=n.name),
    ),
    TagSpec(
        "TimeOffset",
        "motion",
        "transform",
        "Starts its child `offset` seconds later: g(t − offset); the first pose holds before.",
        attrs=(Attr("offset", NUMBER, "delay", default=0.0, random=True, units="s"),),
        children=ONE_MOTION,
        example='<TimeOffset name="late_nod" offset="0.5"><Use name="nod"/></TimeOffset>',
        build=lambda b, n: TimeOffset(_one(b, n), b.number(n, "offset"), name=n.name),
    ),
    TagSpec(
        "SubMotion",
        "motion",
        "transform",
        "The window [start, end] of its child, re-based to start at 0; duration end − start.",
        attrs=(
            Attr("start", NONNEG, "window start", default=0.0, random=True, units="s"),
            Attr("end", NONNEG, "window end (default: the child's end)", random=True, units="s"),
        ),
        children=ONE_MOTION,
        example='<SubMotion name="nod_part" start="0.1" end="0.5"><Use name="nod"/></SubMotion>',
        build=lambda b, n: SubMotion(
            _one(b, n), b.number(n, "start"), b.optional_number(n, "end"), name=n.name
        ),
    ),
    TagSpec(
        "Scale",
        "motion",
        "transform",
        "Scales its child: rotation angles × factor, morph weights and root position × factor.",
        attrs=(Attr("factor", NUMBER, "scale factor", default=1.0, random=True),),
        children=ONE_MOTION,
        example='<Scale name="small_nod" factor="0.5"><Use name="nod"/></Scale>',
        build=lambda b, n: Scale(_one(b, n), b.number(n, "factor"), name=n.name),
    ),
    TagSpec(
        "Mask",
        "motion",
        "transform",
        "Without exclude only the named channels of its child survive (the root only with "
        'root="true"); with exclude="true" the named ones are dropped.  Dropped channels are '
        "undefined, so they fall through in combiners.",
        attrs=(
            Attr("joints", NAMES, "joint names", default=(), channels="joints"),
            Attr("morphs", NAMES, "morph names", default=(), channels="morphs"),
            Attr("root", BOOL, "include the root channels", default=False),
            Attr("exclude", BOOL, "drop the named channels instead of keeping them", default=False),
        ),
        children=ONE_MOTION,
        example='<Mask name="head_only" joints="neck head"><Use name="idle"/></Mask>',
        build=lambda b, n: Mask(
            _one(b, n),
            n.get("joints"),
            n.get("morphs"),
            n.get("root"),
            n.get("exclude"),
            name=n.name,
        ),
    ),
    TagSpec(
        "Reposition",
        "motion",
        "transform",
        "Moves its child's root path to start at `position` facing `heading` (about +Y).",
        attrs=(
            Attr("position", VEC3, "start position", default=(0.0, 0.0, 0.0), units="m"),
            Attr("heading", NUMBER, "start heading about +Y", default=0.0, units="deg"),
            Attr("maintain_up", BOOL, "keep the child's own height", default=True),
        ),
        children=ONE_MOTION,
        example='<Reposition name="step_here" position="0 0 1" heading="90"><Use name="step"/>'
        "</Reposition>",
        build=lambda b, n: Reposition(
            _one(b, n),
            n.get("position"),
            float(n.get("heading")),
            maintain_up=n.get("maintain_up"),
            name=n.name,
        ),
    ),
)


# ---------------------------------------------------------------------- combiners
def _blend(b: Builder, n: Node) -> Motion:
    first, second = b.children(n)
    return Blend(first, second, b.signal_like(n, "weight"), name=n.name)


COMBINERS = (
    TagSpec(
        "Add",
        "motion",
        "combiner",
        "Layers its children: rotations compose (q₁·q₂·…), positions and weights add.",
        children=MOTIONS,
        example='<Add name="idle_and_nod"><Use name="idle"/><Use name="nod"/></Add>',
        build=lambda b, n: Add(*b.children(n), name=n.name),
    ),
    TagSpec(
        "Subtract",
        "motion",
        "combiner",
        "first − second (rotations q₁·q₂⁻¹), for offset layers.",
        children=TWO_MOTIONS,
        example='<Subtract name="nod_offset"><Use name="nod"/><Zero/></Subtract>',
        build=lambda b, n: Subtract(*b.children(n), name=n.name),
    ),
    TagSpec(
        "Blend",
        "motion",
        "combiner",
        "Blends two children; `weight` (0..1) is the weight of the SECOND child for every "
        "channel kind (rotations slerp, the rest lerp).",
        attrs=(
            Attr(
                "weight",
                NUMBER,
                "weight of the second child",
                default=0.5,
                random=True,
                signal=True,
            ),
        ),
        children=TWO_MOTIONS,
        example="""<Blend name="fade_in_nod">
  <weight><Curve times="0 2" values="0 1"/></weight>
  <Zero duration="2"/>
  <Use name="nod"/>
</Blend>""",
        build=lambda b, n: _blend(b, n),
    ),
    TagSpec(
        "MultiBlend",
        "motion",
        "combiner",
        "A weighted blend of its children, each with a per-child `weight` attribute (number, "
        "random number or $signal), normalised among the children defining a channel.",
        children=MOTIONS,
        child_attrs=(
            Attr("weight", NUMBER, "this child's weight", default=1.0, random=True, signal=True),
        ),
        example="""<MultiBlend name="mood">
  <Use name="happy_face" weight="$happiness"/>
  <Use name="sad_face" weight="0.2"/>
</MultiBlend>""",
        build=lambda b, n: MultiBlend(b.children(n), b.per_child(n, "weight"), name=n.name),
    ),
    TagSpec(
        "Override",
        "motion",
        "combiner",
        "The first child wins on every channel it defines; the next fills the rest, and so on.",
        children=MOTIONS,
        example='<Override name="nod_over_idle"><Use name="nod"/><Use name="idle"/></Override>',
        build=lambda b, n: Override(*b.children(n), name=n.name),
    ),
)

BASIC_SPECS: tuple[TagSpec, ...] = (
    KEYFRAMES,
    KEY,
    ZERO,
    PROCEDURAL,
    CURVE,
    CONST,
    INPUT,
    *TRANSFORMS,
    *COMBINERS,
)
