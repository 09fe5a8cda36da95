"""Which automatic behaviours a character cannot show, for lack of bones or morphs.

The automatic behaviours write channels by humanoid bone and morph name; on a character
without them (a quadruped, a robot whose head was not recognised, a model without a blink
morph) the channels land nowhere and the behaviour silently does nothing.
:func:`missing_for` names each such behaviour of a behaviour tree with one line the desk and
``woz-app check`` show:

* ``Gaze`` needs its head chain (``head_joints``, default ``neck head``) and the eyes
  (``leftEye``/``rightEye`` bones, or the ``look*`` expressions in ``mode="expression"``):
  off without either, "head only" / "eyes only" without one of them;
* ``Nod`` needs one of its ``joints`` (default ``neck head``);
* ``Posture`` needs some bone its posture clips move (hips, spine …);
* ``Blink`` needs its ``morphs`` (or its clip's), ``Smile`` its ``morph`` (morph targets or
  expressions).

``Proxemics`` moves the root only and needs nothing.  A joint exists when the character's
skeleton drives a channel of that name (:meth:`~woz_app.character.skeleton.Skeleton.node`:
a humanoid bone, else a node name); a morph when it is in ``character.morph_names``.
Pure: no Qt, GL or clock.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence

from woz_app.behaviour.automatic import AutomaticBehaviour
from woz_app.behaviour.blink import Blink
from woz_app.behaviour.gaze import Gaze
from woz_app.behaviour.nod import Nod
from woz_app.behaviour.posture import Posture
from woz_app.behaviour.smile import Smile
from woz_app.character.model import Character
from woz_app.motion import Behaviour, Motion
from woz_app.motion.lookat import EYE_JOINTS, LOOK_EXPRESSIONS

__all__ = ["behaviours_in", "missing_for"]


def behaviours_in(tree: Motion | Behaviour) -> Iterator[AutomaticBehaviour]:
    """Yield the automatic behaviours of a motion tree (a loaded behaviour: its ``main``).

    Depth first in child order; a motion reached twice is visited once.
    """
    root = tree.main if isinstance(tree, Behaviour) else tree
    seen: set[int] = set()
    stack: list[Motion] = [root]
    while stack:
        motion = stack.pop()
        if id(motion) in seen:
            continue
        seen.add(id(motion))
        if isinstance(motion, AutomaticBehaviour):
            yield motion
        stack.extend(reversed(tuple(motion.children)))


def missing_for(tree: Motion | Behaviour, character: Character) -> list[str]:
    """Return one line per behaviour of ``tree`` that ``character`` cannot show (fully or partly).

    Examples: ``"Gaze is off: the character has no head or eye bones (neck, head, leftEye,
    rightEye)"``, ``"Blink is off: the character has no morph or expression named 'blink'"``.
    The same line is given once however many behaviours produce it; an empty list when
    everything can be shown.
    """
    lines: list[str] = []
    for behaviour in behaviours_in(tree):
        line = _missing(behaviour, character)
        if line is not None and line not in lines:
            lines.append(line)
    return lines


def _label(behaviour: AutomaticBehaviour) -> str:
    kind = type(behaviour).__name__
    name = behaviour.name
    return kind if not name or name == behaviour.kind else f"{kind} {name!r}"


def _has_joint(character: Character, name: str) -> bool:
    return character.skeleton.node(name) is not None


def _lacking_joints(character: Character, names: Sequence[str]) -> list[str]:
    return [n for n in names if not _has_joint(character, n)]


def _lacking_morphs(character: Character, names: Sequence[str]) -> list[str]:
    known = set(character.morph_names)
    return [n for n in names if n not in known]


def _listed(names: Sequence[str]) -> str:
    return ", ".join(names)


def _missing(behaviour: AutomaticBehaviour, character: Character) -> str | None:
    label = _label(behaviour)
    if isinstance(behaviour, Gaze):
        return _gaze(label, behaviour, character)
    if isinstance(behaviour, Nod):
        joints = tuple(behaviour.joints)
        if joints and len(_lacking_joints(character, joints)) == len(joints):
            return f"{label} is off: the character has no {' or '.join(joints)} bone"
        return None
    if isinstance(behaviour, Posture):
        joints = _clip_joints(behaviour.children)  # clips fitted to the character keep only its
        if not joints:  # bones: none left means nothing to move
            return f"{label} is off: the character has none of the bones its clips move"
        if len(_lacking_joints(character, joints)) == len(joints):
            shown = _listed(joints[:6]) + (" …" if len(joints) > 6 else "")
            return f"{label} is off: the character has none of the bones its clips move ({shown})"
        return None
    if isinstance(behaviour, Blink | Smile):
        morphs = _morphs_of(behaviour)
        lacking = _lacking_morphs(character, morphs)
        if not lacking:
            return None
        names = " or ".join(repr(m) for m in lacking)
        state = "is off" if len(lacking) == len(morphs) else "is partly off"
        return f"{label} {state}: the character has no morph or expression named {names}"
    return None


def _gaze(label: str, gaze: Gaze, character: Character) -> str | None:
    look = gaze.look
    head = tuple(look.head_joints)
    head_ok = [j for j in head if _has_joint(character, j)]
    if look.mode == "expression":
        eyes: tuple[str, ...] = LOOK_EXPRESSIONS
        eyes_ok = [e for e in eyes if e in set(character.morph_names)]
        eye_what = "look expressions"
    else:
        eyes = EYE_JOINTS
        eyes_ok = [e for e in eyes if _has_joint(character, e)]
        eye_what = "eye bones"
    if not head_ok and not eyes_ok:
        names = _listed((*head, *eyes))
        return f"{label} is off: the character has no head or {eye_what} ({names})"
    if not eyes_ok:
        return f"{label} turns the head only: the character has no {eye_what} ({_listed(eyes)})"
    if head and not head_ok:
        return f"{label} moves the eyes only: the character has no {' or '.join(head)} bone"
    return None


def _morphs_of(behaviour: Blink | Smile) -> tuple[str, ...]:
    if isinstance(behaviour, Smile):
        return (behaviour.morph,)
    if behaviour.clip is not None:
        pose = behaviour.clip.sample(0.0)
        names = tuple(n for n, on in zip(pose.layout.morphs, pose.morph_mask, strict=True) if on)
        if names:
            return names
    return tuple(behaviour.morphs)


def _clip_joints(clips: Sequence[Motion]) -> tuple[str, ...]:
    names: dict[str, None] = {}
    for clip in clips:
        pose = clip.sample(0.0)
        for name, on in zip(pose.layout.joints, pose.joint_mask, strict=True):
            if on:
                names[name] = None
    return tuple(names)
