"""Guess a VRM humanoid mapping from joint names (rigs that are not VRM).

:func:`guess_humanoid` maps joint names of the common rig families onto the VRM 1.0 bone names
(``woz_app.motion.names.HUMANOID_BONES``):

* VRM-style names (``leftUpperArm``, VRoid ``J_Bip_L_UpperArm``);
* Mixamo (``mixamorig:Hips``, ``mixamorig:LeftUpLeg``, ``…:LeftHandThumb1``; any namespace
  before the last ``:`` or ``|`` is ignored for matching, the returned names are unchanged);
* CMU/cgspeed BVH (``Hips, LHipJoint, LeftUpLeg, LeftLeg, LeftFoot, LeftToeBase, LowerBack,
  Spine, Spine1, Neck, Neck1, Head, LeftShoulder, LeftArm, LeftForeArm, LeftHand, LThumb``);
* Biovision BVH (``Hips, Chest…Chest4, LeftCollar, LeftShoulder`` (= upper arm),
  ``LeftElbow, LeftWrist, LeftHip`` (= upper leg), ``LeftKnee, LeftAnkle, LeftToe``), detected
  by the presence of a ``Collar``/``Elbow``/``Wrist``/``Knee``/``Ankle`` joint;
* Unreal/Blender/3ds Max style (``pelvis, spine_01, thigh_l, calf_l, clavicle_l, upperarm_l,
  lowerarm_l, hand_l, ball_l, Bip01 L Thigh, thumb.01.L``).

Sides are read from ``Left``/``Right`` prefixes, ``L``/``R`` tokens (``l_arm``, ``arm.L``,
``Bip01 L Arm``) or a single capital ``L``/``R`` before a capitalised part (``LThumb``).  The
trunk is mapped by order: the spine-like joints (``Spine*``, ``Chest*``, ``LowerBack``,
``spine_0*`` …) in hierarchy order become ``spine``, ``chest``, …, ``upperChest`` (the last);
middle extras stay unmapped, as do extra neck joints (``Neck1``) and helper joints
(``LHipJoint``, ``*_End``, ``*Nub``).  A clip converter folds the rotation of an unmapped joint
into its nearest mapped descendant, so nothing is lost.  If two joints claim one bone, the
first in hierarchy order wins.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

from woz_app.motion.names import HUMANOID_BONES

__all__ = ["guess_humanoid", "split_side"]

_LOWER_BONES = {b.lower(): b for b in HUMANOID_BONES}

_STANDARD_LIMBS = {
    "upleg": "UpperLeg", "upperleg": "UpperLeg", "thigh": "UpperLeg", "legupper": "UpperLeg",
    "leg": "LowerLeg", "lowerleg": "LowerLeg", "calf": "LowerLeg", "shin": "LowerLeg",
    "leglower": "LowerLeg", "knee": "LowerLeg",
    "foot": "Foot", "ankle": "Foot",
    "toebase": "Toes", "toe": "Toes", "toes": "Toes", "toe0": "Toes", "ball": "Toes",
    "shoulder": "Shoulder", "clavicle": "Shoulder", "collar": "Shoulder",
    "arm": "UpperArm", "upperarm": "UpperArm", "armupper": "UpperArm",
    "forearm": "LowerArm", "lowerarm": "LowerArm", "armlower": "LowerArm", "elbow": "LowerArm",
    "hand": "Hand", "wrist": "Hand",
}  # fmt: skip
_BIOVISION_LIMBS = {
    **_STANDARD_LIMBS,
    "hip": "UpperLeg", "shoulder": "UpperArm", "collar": "Shoulder",
}  # fmt: skip
_BIOVISION_MARKERS = ("collar", "elbow", "wrist", "knee", "ankle")

_FINGERS = {
    "thumb": "Thumb", "index": "Index", "middle": "Middle", "ring": "Ring",
    "pinky": "Little", "little": "Little",
    "finger0": "Thumb", "finger1": "Index", "finger2": "Middle", "finger3": "Ring",
    "finger4": "Little",
}  # fmt: skip
_SEGMENTS = {
    "Thumb": ("Metacarpal", "Proximal", "Distal"),
    "Index": ("Proximal", "Intermediate", "Distal"),
}
_SEGMENT_WORDS = ("metacarpal", "proximal", "intermediate", "distal")
_FINGER_RE = re.compile(
    r"^(?:hand)?(thumb|index|middle|ring|pinky|little|finger[0-4])"
    r"(?:finger)?(0?[0-4]|metacarpal|proximal|intermediate|distal)?$"
)
_SPINE_RE = re.compile(
    r"^(?:lowerback|spine\d*|chest\d*|upperchest|abdomen|ab|torso|waist|back|thorax|spine0\d)$"
)
_NECK_RE = re.compile(r"^neck\d*$")
_HELPER_RE = re.compile(r"(?:end|nub|tip|top|site|hipjoint|twist|roll|ik|pole|target)\d*$")
_NAMESPACE_RE = re.compile(r"[:|]")
_SEPARATOR_RE = re.compile(r"[\s_.\-]+")
_SIDE_WORD_RE = re.compile(r"^(Left|Right|left|right|LEFT|RIGHT)(?=[A-Z_0-9]|$)")
_SIDE_ANY_CASE_RE = re.compile(r"^(left|right)", re.IGNORECASE)
_SIDE_LETTER_RE = re.compile(r"^[LR][A-Z]")
_SIDE_END_RE = re.compile(r"(Left|Right|_L|_R)$")
_PREFIX_RE = re.compile(r"^(?:j_bip_|j_adj_|bip\d*|biped\d*|def[-_]|orgs?[-_])", re.IGNORECASE)


def split_side(name: str) -> tuple[str, str]:
    """Split a joint name into side (``"left"``, ``"right"`` or ``""``) and a normalised part.

    The part is lower case without separators, namespace (``mixamorig:``) or rig prefix.

    Examples
    --------
    >>> split_side("mixamorig:LeftUpLeg")
    ('left', 'upleg')
    >>> split_side("upperarm_r")
    ('right', 'upperarm')
    >>> split_side("LThumb")
    ('left', 'thumb')
    """
    base = _NAMESPACE_RE.split(name)[-1].strip()
    base = _PREFIX_RE.sub("", base).strip(" _.-")
    tokens = [t for t in _SEPARATOR_RE.split(base) if t]
    side = ""
    low = [t.lower() for t in tokens]
    for i, tok in enumerate(low):
        if tok in ("l", "left", "r", "right"):
            side = "left" if tok[0] == "l" else "right"
            del tokens[i]
            break
    if tokens and not side:
        first = tokens[0]
        m = _SIDE_WORD_RE.match(first)
        if m is None and first.lower().startswith(("left", "right")):
            m = _SIDE_ANY_CASE_RE.match(first)
        if m is not None:
            side = m.group(1).lower()
            tokens[0] = first[m.end() :]
        elif _SIDE_LETTER_RE.match(first):
            side = "left" if first[0] == "L" else "right"
            tokens[0] = first[1:]
        else:
            last = tokens[-1]
            m = _SIDE_END_RE.search(last)
            if m is not None and len(last) > len(m.group(1)):
                side = "left" if m.group(1).lstrip("_")[0] == "L" else "right"
                tokens[-1] = last[: m.start()]
    part = "".join(tokens).lower()
    if not side and len(tokens) > 1 and tokens[0].lower() == "c":
        part = part[1:]  # VRoid J_Bip_C_Hips: "C" marks the centre line
    return side, part


def guess_humanoid(
    joint_names: Sequence[str], parents: Sequence[int] | None = None
) -> dict[str, str]:
    """Guess the VRM humanoid bone → joint name map of a rig from its joint names.

    Parameters
    ----------
    joint_names
        Joint names in hierarchy order (parents before children, as BVH and most glTF files
        list them).
    parents
        Optional parent index per joint (``-1`` for roots); when given, a mapped bone whose
        humanoid parent is mapped must descend from it, else it is dropped.

    Returns
    -------
    dict
        Bone name → joint name; bones without a plausible joint are absent.
    """
    lowered = [split_side(n) for n in joint_names]
    biovision = any(part in _BIOVISION_MARKERS for _, part in lowered)
    limbs = _BIOVISION_LIMBS if biovision else _STANDARD_LIMBS
    out: dict[str, str] = {}
    spine: list[str] = []
    necks: list[str] = []

    def claim(bone: str, name: str) -> None:
        out.setdefault(bone, name)

    for name, (side, part) in zip(joint_names, lowered, strict=True):
        exact = _LOWER_BONES.get(side + part)
        if _SPINE_RE.match(part) or (biovision and part == "shoulder"):
            exact = None  # trunk by order; Biovision "Shoulder" is the upper arm
        if exact is not None:
            claim(exact, name)
            continue
        if not part or (_HELPER_RE.search(part) and part not in limbs):
            continue
        if side:
            if part in limbs:
                claim(side + limbs[part], name)
                continue
            finger = _finger(part)
            if finger is not None:
                claim(side + finger, name)
                continue
            if part == "eye":
                claim(side + "Eye", name)
            continue
        if part in ("hips", "pelvis") or (part == "hip" and not biovision):
            claim("hips", name)
        elif _SPINE_RE.match(part):
            spine.append(name)
        elif _NECK_RE.match(part):
            necks.append(name)
        elif part in ("head", "jaw"):
            claim(part, name)
    trunk = ("spine", "chest", "upperChest")
    free = [b for b in trunk if b not in out]
    if spine and free:
        chosen = [*spine[: len(free) - 1], spine[-1]] if len(spine) >= len(free) else spine
        for bone, name in zip(free, chosen, strict=False):
            out[bone] = name
    if necks:
        out.setdefault("neck", necks[0])
    if parents is not None:
        _drop_inconsistent(out, list(joint_names), list(parents))
    return {b: out[b] for b in HUMANOID_BONES if b in out}


def _finger(part: str) -> str | None:
    m = _FINGER_RE.match(part)
    if m is None:
        return None
    finger = _FINGERS[m.group(1)]
    segs = _SEGMENTS.get(finger, _SEGMENTS["Index"])
    seg = m.group(2)
    if seg is None:
        return finger + segs[0]
    if seg in _SEGMENT_WORDS:
        word = seg.capitalize()
        return finger + word if word in segs or finger == "Thumb" else None
    number = int(seg)
    if number == 0:
        return None
    return finger + segs[number - 1] if number <= 3 else None


def _drop_inconsistent(out: dict[str, str], names: list[str], parents: list[int]) -> None:
    from woz_app.motion.names import HUMANOID_PARENT

    index = {n: i for i, n in enumerate(names)}
    mapped = {index[joint] for joint in out.values()}
    above = _mapped_ancestors(parents, mapped)
    for bone in [b for b in HUMANOID_BONES if b in out]:
        up = HUMANOID_PARENT.get(bone)
        while up is not None and up not in out:
            up = HUMANOID_PARENT.get(up)
        if up is None or bone not in out:
            continue
        if index[out[up]] not in above.get(index[out[bone]], ()):
            del out[bone]


def _mapped_ancestors(parents: list[int], mapped: set[int]) -> dict[int, frozenset[int]]:
    """Return, for each node in ``mapped``, the set of its ancestors that are in ``mapped``.

    Linear in the number of joints: each joint's nearest mapped ancestor is found in one pass
    over the joints in hierarchy order (roots first, whatever order ``parents`` lists them in;
    a parent index out of range or a cycle ends a chain).
    """
    n = len(parents)
    children: list[list[int]] = [[] for _ in range(n)]
    roots: list[int] = []
    for i, p in enumerate(parents):
        if 0 <= p < n and p != i:
            children[p].append(i)
        else:
            roots.append(i)
    nearest = [-1] * n  # nearest mapped proper ancestor
    visited = [False] * n
    stack = list(roots)
    for r in roots:
        visited[r] = True
    while stack:
        node = stack.pop()
        up = node if node in mapped else nearest[node]
        for c in children[node]:
            if not visited[c]:
                visited[c] = True
                nearest[c] = up
                stack.append(c)
    out: dict[int, frozenset[int]] = {}
    for node in mapped:  # at most the ~55 humanoid bones: chains of mapped nodes only
        chain: set[int] = set()
        a = nearest[node]
        while a >= 0 and a not in chain:
            chain.add(a)
            a = nearest[a]
        out[node] = frozenset(chain)
    return out
