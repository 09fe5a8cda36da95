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

Names the patterns above miss go through a **token** pass (:func:`name_tokens`,
:func:`token_side`): a name is split at ``_ . - : |`` and spaces, at camelCase humps and at
digits, lower-cased, and a side marker (``l``/``r``, ``left``/``right``, ``lf``/``rt``,
``lft``/``rgt``) is taken from any token; rig prefixes (``jnt``, ``bone``, ``def``, ``bip01``
…) and bare numbers are dropped and the rest is looked up in the same synonym tables
(``jnt_upper_arm_L``, ``Rt_Fore_Arm``, ``arm-lower.r``).  A token match claims a bone only
when it is still free and exactly one unused joint asks for it (``jnt_arm_L_01``,
``jnt_arm_L_02`` both asking for ``leftUpperArm`` claim nothing); trunk tokens
(``torso_joint_2``) fill spine/chest/upperChest by order only once the hips are known.

:func:`match_humanoid` then fills the bones names did not find from the skeleton's shape
(:mod:`woz_app.character.humanoid_structure`) and records how each bone was found
(:class:`HumanoidMatch`: ``"vrm"`` from the file, ``"name"``, ``"structure"``).
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from woz_app.character.humanoid_structure import infer_structure
from woz_app.motion.names import HUMANOID_BONES

if TYPE_CHECKING:
    from woz_app.character.skeleton import Skeleton

__all__ = [
    "HumanoidMatch",
    "complete_humanoid",
    "guess_humanoid",
    "match_humanoid",
    "name_tokens",
    "split_side",
    "token_side",
]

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
    _token_pass(joint_names, out, limbs, biovision)
    if parents is not None:
        _drop_inconsistent(out, list(joint_names), list(parents))
    return {b: out[b] for b in HUMANOID_BONES if b in out}


# ---------------------------------------------------------------------- tokens
_TOKEN_SPLIT_RE = re.compile(r"[\s_.\-:|]+")
_TOKEN_RE = re.compile(r"[A-Z]+(?=[A-Z][a-z])|[A-Z]?[a-z]+|[A-Z]+|\d+")
_LEFT_TOKENS = frozenset({"l", "left", "lf", "lft"})
_RIGHT_TOKENS = frozenset({"r", "right", "rt", "rgt"})
_RIG_TOKENS = frozenset({
    "j", "jnt", "joint", "jt", "bn", "bone", "b", "def", "org", "mch", "bip", "biped", "sk",
    "rig", "mixamorig", "armature", "c", "m", "skel", "deform",
})  # fmt: skip
_HELPER_TOKENS = frozenset({
    "end", "nub", "tip", "top", "site", "twist", "roll", "ik", "fk", "pole", "target", "ctrl",
    "helper", "null", "socket", "attach", "prop", "weapon", "offset", "ref", "base",
})  # fmt: skip
_TRUNK_WORDS = frozenset({"spine", "chest", "upperchest", "torso", "abdomen", "waist", "back"})


def name_tokens(name: str) -> list[str]:
    """Split a joint name into lower-case tokens.

    The namespace (anything up to the last ``:`` or ``|``) is dropped; the rest splits at
    ``_ . - :`` and white space, at camelCase humps (``LThumb`` → ``l, thumb``) and between
    letters and digits.

    Examples
    --------
    >>> name_tokens("mixamorig:LeftUpLeg")
    ['left', 'up', 'leg']
    >>> name_tokens("jnt_arm_L_02")
    ['jnt', 'arm', 'l', '02']
    """
    base = _NAMESPACE_RE.split(name)[-1]
    return [t.lower() for piece in _TOKEN_SPLIT_RE.split(base) for t in _TOKEN_RE.findall(piece)]


def token_side(tokens: Sequence[str]) -> tuple[str, list[str]]:
    """Return (side, other tokens): the first side marker (any position) and the rest.

    ``l``/``left``/``lf``/``lft`` give ``"left"``, ``r``/``right``/``rt``/``rgt``
    ``"right"``; a fused first token (``leftarm``) is split; ``""`` when there is none.
    """
    rest = list(tokens)
    for i, tok in enumerate(rest):
        if tok in _LEFT_TOKENS or tok in _RIGHT_TOKENS:
            del rest[i]
            return ("left" if tok in _LEFT_TOKENS else "right"), rest
    if rest:
        for word in ("left", "right"):
            if rest[0].startswith(word) and len(rest[0]) > len(word):
                rest[0] = rest[0][len(word) :]
                return word, rest
    return "", rest


def _token_bone(name: str, limbs: Mapping[str, str]) -> str | None:
    """Return the bone (or ``"<trunk>"``/``"<neck>"``) a name's tokens ask for, or ``None``."""
    tokens = name_tokens(name)
    if any(t in _HELPER_TOKENS for t in tokens):
        return None
    side, rest = token_side(tokens)
    words = [t for t in rest if not t.isdigit() and t not in _RIG_TOKENS]
    digits = [t for t in rest if t.isdigit()]
    part = "".join(words)
    if not part:
        return None
    if side:
        if part in limbs:
            return side + limbs[part]
        finger = _finger(part + (str(int(digits[-1])) if digits else ""))
        if finger is not None:
            return side + finger
        return side + "Eye" if part == "eye" else None
    if part in ("hips", "pelvis", "hip"):
        return "hips"
    if part in _TRUNK_WORDS:
        return "<trunk>"
    if part == "neck":
        return "<neck>"
    if part in ("head", "jaw"):
        return part
    return None


def _token_pass(
    joint_names: Sequence[str], out: dict[str, str], limbs: Mapping[str, str], biovision: bool
) -> None:
    """Claim free bones from token matches of unused joints (unique claims only)."""
    used = set(out.values())
    wants: dict[str, list[str]] = {}
    for name in joint_names:
        if name in used:
            continue
        bone = _token_bone(name, limbs)
        if bone is not None and not (biovision and bone == "hips" and "hip" in name.lower()):
            wants.setdefault(bone, []).append(name)
    trunk = wants.pop("<trunk>", [])
    necks = wants.pop("<neck>", [])
    for bone, names in wants.items():
        if bone not in out and len(names) == 1:
            out[bone] = names[0]
    free = [b for b in ("spine", "chest", "upperChest") if b not in out]
    if trunk and len(free) == 3 and "hips" in out:  # else the first "torso" may be the hips
        chosen = [*trunk[:2], trunk[-1]] if len(trunk) >= 3 else trunk
        for bone, name in zip(free, chosen, strict=False):
            out[bone] = name
    if necks and "neck" not in out:
        out["neck"] = necks[0]


# ---------------------------------------------------------------------- with structure
@dataclass(frozen=True)
class HumanoidMatch:
    """A humanoid mapping with how each bone was found.

    Attributes
    ----------
    bones
        VRM bone → joint name, in ``HUMANOID_BONES`` order.
    methods
        VRM bone → ``"vrm"`` (the file's own humanoid), ``"name"`` (joint name matching) or
        ``"structure"`` (inferred from the hierarchy and rest positions).
    """

    bones: dict[str, str] = field(default_factory=dict)
    methods: dict[str, str] = field(default_factory=dict)


def match_humanoid(
    joint_names: Sequence[str],
    parents: Sequence[int] | None = None,
    positions: npt.ArrayLike | None = None,
    *,
    known: Mapping[str, str] | None = None,
    known_method: str = "name",
) -> HumanoidMatch:
    """Map joints onto VRM bones by name, then by structure for the bones still missing.

    Parameters
    ----------
    joint_names
        Joint names in hierarchy order (as for :func:`guess_humanoid`).
    parents
        Parent index per joint (``-1`` for roots); needed for the structural pass.
    positions
        ``(n, 3)`` rest positions, Y up, any unit; without them (or ``parents``) only names
        are used.
    known
        A mapping already found (bone → joint name, e.g. the loader's name guess or a VRM
        file's humanoid); when given, the name pass is skipped and these bones are kept as
        they are, recorded with ``known_method``.
    known_method
        The method recorded for ``known`` bones (``"name"`` or ``"vrm"``).

    Returns
    -------
    HumanoidMatch
        Structural bones never replace a bone already found, nor reuse its joint.
    """
    names = list(joint_names)
    if known is None:
        found = guess_humanoid(names, parents)
        known_method = "name"
    else:
        found = dict(known)
    methods = dict.fromkeys(found, known_method)
    pos = None if positions is None else np.asarray(positions, dtype=np.float64)
    if (
        parents is not None
        and pos is not None
        and pos.shape
        == (len(names), 3)
        == (
            len(parents),
            3,
        )
    ):
        used = set(found.values())
        for bone, joint in infer_structure(parents, pos).items():
            if bone not in found and 0 <= joint < len(names) and names[joint] not in used:
                found[bone] = names[joint]
                methods[bone] = "structure"
                used.add(names[joint])
    order = [b for b in HUMANOID_BONES if b in found]
    return HumanoidMatch({b: found[b] for b in order}, {b: methods[b] for b in order})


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


def complete_humanoid(skeleton: Skeleton, file_format: str) -> dict[str, str]:
    """Fill a loaded skeleton's missing humanoid bones from its shape; return the methods.

    A VRM file's own humanoid (``file_format`` ``"vrm1"``, ``"vrm0"``, ``"vrma"``) is kept as
    it is and every bone is reported as ``"vrm"``.  For a plain glTF (``"gltf"``) the bones
    already in ``skeleton.humanoid`` (the loader's name guess) are ``"name"``, and the bones
    :func:`~woz_app.character.humanoid_structure.infer_structure` finds among the skin joints
    (every node when there is no skin) are added to ``skeleton.humanoid`` (mutated in place)
    as ``"structure"``.  Rest positions are the character-space rest globals (Y up).

    Returns
    -------
    dict
        Bone → method for every bone of ``skeleton.humanoid`` afterwards.
    """
    if file_format != "gltf":
        return {b: "vrm" for b in HUMANOID_BONES if b in skeleton.humanoid}
    n = skeleton.n_nodes
    pool = sorted(set(skeleton.joints)) if skeleton.joints else list(range(n))
    in_pool = set(pool)
    local = {node: i for i, node in enumerate(pool)}
    sub_parents: list[int] = []
    for node in pool:
        p = int(skeleton.parents[node])
        hops = 0
        while p >= 0 and p not in in_pool and hops < n:
            p = int(skeleton.parents[p])
            hops += 1
        sub_parents.append(local[p] if p in in_pool else -1)
    names = [skeleton.names[i] for i in pool]
    known = {b: skeleton.names[i] for b, i in skeleton.humanoid.items()}
    positions = skeleton.rest_global[pool, :3, 3]
    match = match_humanoid(names, sub_parents, positions, known=known)
    for bone, joint in match.bones.items():
        skeleton.humanoid.setdefault(bone, skeleton.index[joint])
    return match.methods
