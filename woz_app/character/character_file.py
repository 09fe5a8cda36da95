"""``character.toml``: a character folder's settings, and :func:`load_character` (DESIGN §4).

Schema (paths are relative to the folder holding ``character.toml``)::

    name = "Ada"                    # optional; default: the model's VRM name, else folder name
    model = "ada.glb"               # required: .glb, .gltf or .vrm
    behaviour = "behaviour.xml"     # optional: the character's behaviour file
    facing = "+z"                   # optional: "+z" (default) or "-z" for a plain glTF model
                                    #   that faces −Z (VRM 0.x is turned automatically)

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
    wave = "clips/wave.bvh"         #   with "#clip" for one of its animations)

Everything read is kept in ``Character.settings`` with paths resolved to absolute paths:
``settings["behaviour"]: Path | None``, ``settings["visemes"]: dict[str, dict[str, float]]``,
``settings["gaze"]: dict[str, str]``, ``settings["clips"]: dict[str, str]``,
``settings["character_dir"]: Path``.  Errors name the file and key.
"""

from __future__ import annotations

import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from woz_app.character.errors import CharacterError, CharacterFileError
from woz_app.character.gltf import load_model
from woz_app.character.model import Character
from woz_app.character.skeleton import Skeleton
from woz_app.motion.names import HUMANOID_BONES, VISEMES

__all__ = ["CHARACTER_FILE", "load_character", "read_character_file"]

CHARACTER_FILE = "character.toml"
_MODEL_SUFFIXES = (".glb", ".gltf", ".vrm")
_KEYS = {"name", "model", "behaviour", "facing", "humanoid", "visemes", "gaze", "clips"}


def read_character_file(path: Path) -> dict[str, Any]:
    """Parse and validate a ``character.toml``; return its settings (see the module notes).

    Raises
    ------
    CharacterFileError
        The file cannot be read.
    CharacterError
        TOML syntax error, or a key has a wrong type or value (the message names the key).
    """
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise CharacterFileError(f"{path}: cannot read: {exc.strerror}") from exc
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CharacterError(f"{path}: invalid TOML: {exc}") from exc
    base = path.parent

    def fail(key: str, msg: str) -> CharacterError:
        return CharacterError(f"{path}: {key}: {msg}")

    unknown = sorted(set(data) - _KEYS)
    if unknown:
        raise fail(unknown[0], f"unknown key (known: {', '.join(sorted(_KEYS))})")
    model = data.get("model")
    if not isinstance(model, str) or not model:
        raise fail("model", "required: the model file (.glb, .gltf or .vrm)")
    out: dict[str, Any] = {"character_dir": base, "model": base / model}
    if "name" in data and not isinstance(data["name"], str):
        raise fail("name", "must be a string")
    out["name"] = data.get("name")
    behaviour = data.get("behaviour")
    if behaviour is not None and not isinstance(behaviour, str):
        raise fail("behaviour", "must be a file name")
    out["behaviour"] = base / behaviour if behaviour else None
    facing = data.get("facing", "+z")
    if facing not in ("+z", "-z"):
        raise fail("facing", f'must be "+z" or "-z", not {facing!r}')
    out["facing"] = facing
    humanoid = data.get("humanoid", {})
    if not isinstance(humanoid, dict):
        raise fail("humanoid", 'must be a table of bone = "joint name"')
    for bone, joint in humanoid.items():
        if bone not in HUMANOID_BONES:
            raise fail(f"humanoid.{bone}", "not a VRM humanoid bone name")
        if not isinstance(joint, str):
            raise fail(f"humanoid.{bone}", "must be a joint name (string)")
    out["humanoid"] = dict(humanoid)
    visemes: dict[str, dict[str, float]] = {}
    for vis, target in (data.get("visemes") or {}).items():
        key = f"visemes.{vis}"
        if vis not in VISEMES:
            raise fail(key, f"not an Oculus viseme ({' '.join(VISEMES)})")
        if isinstance(target, str):
            visemes[vis] = {target: 1.0}
        elif isinstance(target, dict) and all(isinstance(v, int | float) for v in target.values()):
            visemes[vis] = {str(k): float(v) for k, v in target.items()}
        else:
            raise fail(key, "must be a morph name or a table of morph name = weight")
    out["visemes"] = visemes
    gaze = data.get("gaze", {})
    if not isinstance(gaze, dict) or not all(isinstance(v, str) for v in gaze.values()):
        raise fail("gaze", "must be a table of role = joint name")
    out["gaze"] = dict(gaze)
    clips = data.get("clips", {})
    if not isinstance(clips, dict) or not all(isinstance(v, str) for v in clips.values()):
        raise fail("clips", "must be a table of clip name = file")
    out["clips"] = {k: str(base / v) for k, v in clips.items()}
    return out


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
    and the rest lands in ``Character.settings``.
    """
    p = Path(path)
    settings: dict[str, Any] = {}
    if p.is_dir():
        toml = p / CHARACTER_FILE
        if toml.is_file():
            settings = read_character_file(toml)
            model = settings["model"]
        else:
            model = _find_model(p)
    elif p.name == CHARACTER_FILE or p.suffix.lower() == ".toml":
        settings = read_character_file(p)
        model = settings["model"]
    else:
        model = p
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
                raise CharacterError(f"{model}: humanoid.{bone}: no joint named {joint!r}")
            humanoid[bone] = node
    root = skel.root_matrix
    if settings["facing"] == "-z":
        root = np.diag([-1.0, 1.0, -1.0, 1.0]) @ root
    if humanoid != skel.humanoid or root is not skel.root_matrix:
        character.skeleton = _rebuilt(skel, humanoid, root)
    for role, joint in settings["gaze"].items():
        if character.skeleton.node(joint) is None:
            raise CharacterError(f"{model}: gaze.{role}: no joint or bone named {joint!r}")
    if settings["name"]:
        character.name = settings["name"]
    character.settings = settings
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
