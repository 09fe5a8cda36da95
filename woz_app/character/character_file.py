"""``character.toml``: a character folder's settings, and :func:`load_character` (DESIGN §4).

Schema (paths are relative to the folder holding ``character.toml``)::

    name = "Ada"                    # optional; default: the model's VRM name, else folder name
    model = "ada.glb"               # required: .glb, .gltf or .vrm
    behaviour = "behaviour.xml"     # optional: the character's behaviour file
    facing = "+z"                   # optional: "+z" (default) or "-z" for a plain glTF model
                                    #   that faces −Z (VRM 0.x is turned automatically)
    scale = 0.01                    # optional: the model's units → metres (a positive number;
                                    #   e.g. 0.01 for a model authored in centimetres)
    stance = "relaxed"              # optional: "relaxed" (default: arms down over a T- or
                                    #   A-pose rest, under the behaviour) or "rest" (the file's
                                    #   own rest pose where the behaviour leaves joints alone)

    [humanoid]                      # optional: VRM bone = "joint/node name"; replaces the
    hips = "mixamorig:Hips"         #   mapping guessed from names (VRM files have their own)

    [visemes]                       # optional: Oculus viseme → morph/expression name, or a
    aa = "aa"                       #   table of names and weights
    PP = { viseme_PP = 1.0 }

    [gaze]                          # optional: joints for gaze (humanoid bone or node names)
    head = "head"
    left_eye = "leftEye"
    right_eye = "rightEye"

    [clips]                         # optional: clip name = file (BVH, woz clip JSON, glTF/VRMA
    wave = "clips/wave.bvh"         #   with "#clip" for one of its animations), or a table
    walk = { file = "clips/walk.bvh", root = "in_place" }     # with options:
    box = { file = "box.bvh", heading = 180, scale = 1.0, trim = [1.5, 6.0] }

``[clips]`` options (:mod:`woz_app.character.clip_options`; a plain file name means all
defaults): ``heading = "auto"`` (default: a BVH, VRMA or glTF clip is turned about +Y so its
performer faces +Z in its first frames, detected from the shoulder and hip lines and the toes,
snapped to an axis within 20°; woz clip JSON is never turned) or degrees to turn it by about +Y;
``root = "keep"`` (default: as recorded), ``"in_place"`` (no horizontal travel, height and turns
kept: a walk on the spot) or ``"horizontal"`` (horizontal travel only, the height stays the
first frame's); ``scale = "auto"`` (default: root translation fitted to the character's legs)
or a positive factor on the clip's own root translation; ``trim = [start_s, end_s]`` (inside the
clip, checked when it loads).  An unknown option is refused with a suggestion.

Everything read is kept in ``Character.settings`` with paths resolved to absolute paths:
``settings["behaviour"]: Path | None``, ``settings["visemes"]: dict[str, dict[str, float]]``,
``settings["gaze"]: dict[str, str]``, ``settings["clips"]: dict[str, str]`` (name → file, for
either form), ``settings["clip_options"]: dict[str, ClipOptions]`` (name → options, defaults
for a plain file name), ``settings["character_dir"]: Path``, ``settings["scale"]: float``
(only when given).  Errors name the file and key; an unknown key is refused with the nearest
known one as a suggestion (``unknown key 'behavior' (did you mean 'behaviour'?)``).

A motion file (BVH, woz clip JSON; VRMA too as ``model``, while a bare ``.vrma`` loads as a
skeleton for ``inspect``) given as the character is refused with a message saying how to play it
through ``[clips]`` (:func:`check_not_a_motion`); the desk and ``render`` refuse a ``.vrma``.

Hostile files (:mod:`woz_app.limits`): the file is read as UTF-8 (or UTF-16/32 with a BOM) of at
most ``max_text_mb``, nested at most ``max_toml_depth`` deep; every key's type is checked;
``model``, ``behaviour`` and every clip file must lie inside the character's folder (symlinks
resolved; ``allow_outside_files`` lifts it); viseme weights are finite numbers from −10 to 10.
A viseme mapped to a morph the model does not have is a warning in ``Character.warnings``.
"""

from __future__ import annotations

import difflib
import math
import tomllib
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from woz_app.character.clip_options import ClipOptions, parse_clip_entry
from woz_app.character.container import describe
from woz_app.character.errors import CharacterError, CharacterFileError
from woz_app.character.gltf import load_model
from woz_app.character.model import Character
from woz_app.character.skeleton import Skeleton
from woz_app.character.units import apply_units
from woz_app.errors import InputFileError, InputLimitError, OutsideFolderError
from woz_app.limits import Limits, current_limits
from woz_app.motion.names import HUMANOID_BONES, VISEMES
from woz_app.safe_files import confine, parse_toml, read_text

__all__ = [
    "CHARACTER_FILE",
    "KEYS",
    "check_character_path",
    "check_not_a_motion",
    "load_character",
    "read_character_file",
    "unknown_key_message",
]

CHARACTER_FILE = "character.toml"
_MODEL_SUFFIXES = (".glb", ".gltf", ".vrm")
KEYS = frozenset(
    {
        "name",
        "model",
        "behaviour",
        "facing",
        "scale",
        "stance",
        "humanoid",
        "visemes",
        "gaze",
        "clips",
    }
)
"""The top-level keys ``character.toml`` may hold."""
_MOTION_KINDS = (
    (".bvh", "a BVH file"),
    (".clip.json", "a woz clip file"),
    (".vrma", "a VRMA file"),
)
"""File name endings of motions (clips), and what to call them in messages."""
_GAZE_ROLES = ("head", "left_eye", "right_eye")
_MAX_VISEME_WEIGHT = 10.0
"""Viseme → morph weights lie in ``[-10, 10]`` (usually 0 to 1)."""


def _parse_toml(text: str, path: Path, limits: Limits) -> dict[str, Any]:
    """Parse the character file (:func:`~woz_app.safe_files.parse_toml`)."""
    try:
        return parse_toml(text, path, what="character file", limits=limits)
    except tomllib.TOMLDecodeError as exc:
        raise CharacterError(f"{path}: invalid TOML: {exc}") from None


def read_character_file(path: Path, *, limits: Limits | None = None) -> dict[str, Any]:
    """Parse and validate a ``character.toml``; return its settings (see the module notes).

    Raises
    ------
    CharacterFileError
        The file cannot be read, or is not UTF-8 text.
    CharacterError
        TOML syntax error, or a key has a wrong type or value (the message names the key).
    InputLimitError
        The file is larger or nests deeper than the limits.
    OutsideFolderError
        ``model``, ``behaviour`` or a clip names a file outside the character's folder.
    """
    lim = limits if limits is not None else current_limits()
    try:
        text = read_text(path, "max_text_mb", what="character file", limits=lim)
    except InputLimitError:
        raise
    except InputFileError as exc:
        raise CharacterFileError(str(exc)) from exc
    data = _parse_toml(text, path, lim)
    base = path.parent

    def fail(key: str, msg: str) -> CharacterError:
        return CharacterError(f"{path}: {key}: {msg}")

    def inside(key: str, value: str) -> Path:
        target = base / value
        try:
            confine(target, base, limits=lim)
        except OutsideFolderError:
            raise OutsideFolderError(
                f"{path}: {key}: '{value[:200]}' is outside the character's folder {base}; "
                + Limits.how_to_raise("allow_outside_files")
            ) from None
        return target

    def table(key: str, value: Any) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise fail(key, f"must be a table, not {describe(value)}")
        return value

    unknown = sorted(set(data) - KEYS)
    if unknown:
        raise CharacterError(f"{path}: {unknown_key_message(unknown[0])}")
    model = data.get("model")
    if not isinstance(model, str) or not model:
        raise fail("model", "required: the model file (.glb, .gltf or .vrm)")
    out: dict[str, Any] = {"character_dir": base, "model": inside("model", model)}
    if "scale" in data:
        out["scale"] = _scale(data["scale"], fail)
    if "name" in data and not isinstance(data["name"], str):
        raise fail("name", "must be a string")
    out["name"] = data.get("name")
    behaviour = data.get("behaviour")
    if behaviour is not None and not isinstance(behaviour, str):
        raise fail("behaviour", "must be a file name")
    out["behaviour"] = inside("behaviour", behaviour) if behaviour else None
    facing = data.get("facing", "+z")
    if facing not in ("+z", "-z"):
        shown = repr(facing[:20]) if isinstance(facing, str) else describe(facing)
        raise fail("facing", f'must be "+z" or "-z", not {shown}')
    out["facing"] = facing
    stance = data.get("stance", "relaxed")
    if stance not in ("relaxed", "rest"):
        shown = repr(stance[:20]) if isinstance(stance, str) else describe(stance)
        raise fail("stance", f'must be "relaxed" or "rest", not {shown}')
    out["stance"] = stance
    humanoid = table("humanoid", data.get("humanoid", {}))
    for bone, joint in humanoid.items():
        if bone not in HUMANOID_BONES:
            raise fail(f"humanoid.{bone[:80]}", "not a VRM humanoid bone name")
        if not isinstance(joint, str):
            raise fail(f"humanoid.{bone}", "must be a joint name (string)")
    out["humanoid"] = dict(humanoid)
    out["visemes"] = _visemes(table("visemes", data.get("visemes", {})), fail)
    gaze = table("gaze", data.get("gaze", {}))
    for role, joint in gaze.items():
        if role not in _GAZE_ROLES:
            raise fail(f"gaze.{role[:80]}", f"not a gaze role ({', '.join(_GAZE_ROLES)})")
        if not isinstance(joint, str):
            raise fail(f"gaze.{role}", "must be a joint or bone name (string)")
    out["gaze"] = dict(gaze)
    clips = table("clips", data.get("clips", {}))
    files: dict[str, str] = {}
    options: dict[str, ClipOptions] = {}
    for name, entry in clips.items():
        key = f"clips.{name[:80]}"
        src, options[name] = parse_clip_entry(key, entry, fail)
        file_part = src if (base / src).exists() or "#" not in src else src.rsplit("#", 1)[0]
        inside(key if isinstance(entry, str) else f"{key}.file", file_part)
        files[name] = str(base / src)
    out["clips"] = files
    out["clip_options"] = options
    return out


def unknown_key_message(key: str) -> str:
    """Return ``unknown key 'KEY' (did you mean 'K'?)`` for a key not in :data:`KEYS`.

    Without a close known key the message lists them all.  ``key`` is cut to 80 characters.
    """
    close = difflib.get_close_matches(key, sorted(KEYS), n=1)
    hint = f"did you mean {close[0]!r}?" if close else f"known: {', '.join(sorted(KEYS))}"
    return f"unknown key {key[:80]!r} ({hint})"


def _scale(value: Any, fail: Callable[[str, str], CharacterError]) -> float:
    """Return ``scale`` checked: a positive finite number (units → metres)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise fail(
            "scale", f"must be a positive number (model units → metres), not {describe(value)}"
        )
    if not math.isfinite(value) or value <= 0:
        raise fail(
            "scale", f"{float(value):g} is not a positive finite number (model units → metres)"
        )
    return float(value)


def check_not_a_motion(path: Path, *, vrma: bool = True) -> None:
    """Refuse a motion file (BVH, woz clip JSON, VRMA) given as a character.

    ``vrma=False`` lets a ``.vrma`` through: :func:`load_character` loads a bare VRMA file as a
    model (its skeleton, no mesh), as ``woz-app inspect FILE.vrma`` does; the desk, ``render``
    and a ``character.toml``'s ``model`` refuse it.

    Raises
    ------
    CharacterError
        ``path`` ends like a clip file; the message says how to play it with ``[clips]``.
    """
    name = path.name
    lower = name.lower()
    for suffix, kind in _MOTION_KINDS:
        if not vrma and suffix == ".vrma":
            continue
        if lower.endswith(suffix) and len(name) > len(suffix):
            clip = name[: -len(suffix)]
            clip = clip if clip.isidentifier() else "clip"
            raise CharacterError(
                f"{str(path)[:300]}: {kind} is a motion (a clip), not a character; play it on "
                f'a character with [clips] in character.toml, e.g. {clip} = "{name[:100]}" '
                "(docs/characters.md)"
            )


def check_character_path(path: Path) -> None:
    """Refuse, before anything is loaded, a character path that cannot be a character.

    Raises
    ------
    CharacterFileError
        Nothing exists at ``path`` (``PATH: no such character file or folder``).
    CharacterError
        ``path`` is a motion file (:func:`check_not_a_motion`).
    """
    if not path.exists():
        raise CharacterFileError(f"{str(path)[:300]}: no such character file or folder")
    check_not_a_motion(path)


def _visemes(
    spec: dict[str, Any], fail: Callable[[str, str], CharacterError]
) -> dict[str, dict[str, float]]:
    visemes: dict[str, dict[str, float]] = {}
    for vis, target in spec.items():
        key = f"visemes.{vis[:80]}"
        if vis not in VISEMES:
            raise fail(key, f"not an Oculus viseme ({' '.join(VISEMES)})")
        if isinstance(target, str):
            visemes[vis] = {target: 1.0}
            continue
        if not isinstance(target, dict):
            raise fail(key, "must be a morph name or a table of morph name = weight")
        weights: dict[str, float] = {}
        for morph, weight in target.items():
            if isinstance(weight, bool) or not isinstance(weight, int | float):
                raise fail(
                    f"{key}.{morph[:80]}", f"must be a weight (number), not {describe(weight)}"
                )
            if not math.isfinite(weight) or abs(weight) > _MAX_VISEME_WEIGHT:
                raise fail(
                    f"{key}.{morph[:80]}",
                    f"weight {float(weight):g} is not a number from -10 to 10",
                )
            weights[morph] = float(weight)
        visemes[vis] = weights
    return visemes


def _find_model(folder: Path) -> Path:
    found = sorted(p for p in folder.iterdir() if p.suffix.lower() in _MODEL_SUFFIXES)
    if not found:
        raise CharacterFileError(
            f"{folder}: no {CHARACTER_FILE} and no model file (.glb, .gltf, .vrm) in the folder"
        )
    return found[0]


def load_character(path: Path | str) -> Character:
    """Load a character from a folder, a ``character.toml`` or a bare model file.

    A folder without ``character.toml`` uses its first model file (sorted by name).  The
    settings of ``character.toml`` are validated (errors name the key) and applied: an
    explicit ``[humanoid]`` table replaces the model's map, ``facing = "-z"`` turns the model,
    and the rest lands in ``Character.settings``.  Visemes mapped to morphs the model lacks
    are reported in ``Character.warnings``.

    Raises
    ------
    WozError
        :class:`CharacterError` (also for a motion file given as the character or as
        ``model``, a bare ``.vrma`` excepted: :func:`check_not_a_motion`) and the errors of
        :func:`read_character_file` and :func:`~woz_app.character.gltf.load_model`.
    """
    p = Path(path)
    settings: dict[str, Any] = {}
    toml: Path | None = None
    if p.is_dir():
        candidate = p / CHARACTER_FILE
        if candidate.is_file():
            toml = candidate
        else:
            model = _find_model(p)
    elif p.name == CHARACTER_FILE or p.suffix.lower() == ".toml":
        toml = p
    else:
        model = p
    if toml is not None:
        settings = read_character_file(toml)
        model = settings["model"]
    check_not_a_motion(model, vrma=toml is not None)  # a bare .vrma loads as a skeleton
    character = load_model(model)
    if not settings:
        return character
    skel = character.skeleton
    humanoid = dict(skel.humanoid)
    if settings["humanoid"]:
        humanoid = {}
        for bone, joint in settings["humanoid"].items():
            node = skel.index.get(joint)
            if node is None:
                raise CharacterError(f"{model}: humanoid.{bone}: no joint named {joint[:80]!r}")
            humanoid[bone] = node
    root = skel.root_matrix
    if settings["facing"] == "-z":
        root = np.diag([-1.0, 1.0, -1.0, 1.0]) @ root
    if humanoid != skel.humanoid or root is not skel.root_matrix:
        character.skeleton = _rebuilt(skel, humanoid, root)
    for role, joint in settings["gaze"].items():
        if character.skeleton.node(joint) is None:
            raise CharacterError(f"{model}: gaze.{role}: no joint or bone named {joint[:80]!r}")
    known = set(character.morph_names)
    for vis, targets in settings["visemes"].items():
        for morph in targets:
            if morph not in known:
                character.warnings.append(
                    f"{toml}: visemes.{vis}: the model has no morph or expression named "
                    f"{morph[:80]!r}; it has no effect"
                )
    if settings["name"]:
        character.name = settings["name"]
    character.settings = settings
    apply_units(character)  # a `scale` key overrides the units detected from the model's size
    return character


def _rebuilt(skel: Skeleton, humanoid: Mapping[str, int], root: Any) -> Skeleton:
    return Skeleton(
        skel.names,
        skel.parents,
        skel.rest.translations,
        skel.rest.rotations,
        skel.rest.scales,
        joints=skel.joints,
        humanoid=humanoid,
        root_matrix=root,
    )
