"""Clip files by name, for ``<Keyframes src=…>``: :func:`load_clip` and :func:`clip_loaders`.

``src`` forms (relative paths resolve against ``base_dir``):

* ``walk.bvh`` — BVH motion capture (:func:`woz_app.character.bvh_clip.bvh_to_clip`, defaults);
* ``nod.clip.json`` / ``nod.json`` — woz clip JSON (:func:`woz_app.motion.clip.load_clip_json`);
* ``model.glb#wave`` (also ``.gltf``, ``.vrm``) — animation ``wave`` of a model file; the
  fragment may be left out when the file has exactly one animation;
* ``dance.vrma`` (optionally ``#name``) — a VRM animation
  (:func:`woz_app.character.vrma.load_vrma`).

glTF model animations use ``joints="auto"``: humanoid channels only when the model has a
humanoid map (so the clip transfers between characters), else every animated node by name (so
a plain glTF's clip still plays on its own skeleton).

With a ``target`` skeleton, each clip is fitted to it (:func:`woz_app.character.fitting.fit_clip`):
rotations of bones the target lacks (a VRM without ``upperChest``) are folded into their
descendants, and BVH/glTF/VRMA clips are turned from their source rest pose onto the target's
(CMU's splayed legs, Biovision's hanging arms → the VRM T-pose).  Without a target the clip is
the plain rest-relative conversion.

A ``character.toml`` ``[clips]`` entry may carry options (:mod:`woz_app.character.clip_options`:
heading, root mode, scale, trim); :func:`load_character_clip` and :func:`character_clips_all`
apply them, with ``heading = "auto"`` by default: a BVH, VRMA or glTF clip is turned to face
+Z from its first frames (:mod:`woz_app.character.clip_heading`).  :func:`load_clip` without
``options`` and the behaviour file's loaders (:func:`clip_loaders`) load a file as it is.

A clip recorded on a skeleton that matches too few of the target's required humanoid bones
is refused, naming the file and the missing bones
(:func:`woz_app.character.fitting.check_matched`).

``motion`` must not import ``character``, so the app layer registers these with the motion
package: ``ClipLoaders(clip_loaders(character.skeleton))`` (each loader is
``loader(path, fragment)``).
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from pathlib import Path

from woz_app.character.bvh import load_bvh
from woz_app.character.bvh_clip import bvh_frame, bvh_rest_positions, bvh_to_clip
from woz_app.character.clip_heading import detect_heading
from woz_app.character.clip_options import (
    ClipOptions,
    apply_root_mode,
    scale_root,
    trim_clip,
    turn_clip,
)
from woz_app.character.fitting import fit_clip, skeleton_rest_positions
from woz_app.character.gltf import load_model
from woz_app.character.gltf_clips import animation_clip
from woz_app.character.model import Character
from woz_app.character.skeleton import Skeleton
from woz_app.character.vrma import read_vrma
from woz_app.errors import WozError
from woz_app.motion.arrays import FloatArray
from woz_app.motion.clip import ClipData, load_clip_json
from woz_app.motion.errors import ClipError

__all__ = [
    "adapt_clip",
    "character_clips_all",
    "clip_loaders",
    "load_character_clip",
    "load_clip",
    "split_src",
]

_log = logging.getLogger(__name__)
_MIN_CONFIDENCE = 0.5
"""Below this confidence ``heading = "auto"`` leaves a clip as it is (and says so)."""

FileLoader = Callable[[Path, "str | None"], ClipData]
_Source = tuple[ClipData, "dict[str, FloatArray] | None"]


def split_src(src: str | Path, base_dir: str | Path | None = None) -> tuple[Path, str | None]:
    """Split ``path#clip`` into a resolved path and the clip name (``None`` without ``#``).

    A ``#`` is only a separator when the whole text is not an existing file.
    """
    text = str(src)
    fragment: str | None = None
    path = Path(text)
    if not path.is_absolute() and base_dir is not None:
        path = Path(base_dir) / path
    if "#" in text and not path.exists():
        head, fragment = text.rsplit("#", 1)
        fragment = fragment or None
        path = Path(head)
        if not path.is_absolute() and base_dir is not None:
            path = Path(base_dir) / path
    return path, fragment


def load_clip(
    path_or_uri: str | Path,
    base_dir: str | Path | None = None,
    *,
    joints: str = "auto",
    target: Skeleton | None = None,
    options: ClipOptions | None = None,
    notes: list[str] | None = None,
) -> ClipData:
    """Load a clip from a file reference (forms in the module docstring).

    Parameters
    ----------
    path_or_uri
        ``path`` or ``path#clip``.
    base_dir
        Folder that relative paths are relative to (the behaviour file's folder).
    joints
        For model animations: ``"auto"``, ``"humanoid"`` or ``"all"``.
    target
        The skeleton the clip will play on; when given the clip is fitted to it.
    options
        ``[clips]`` options (:func:`adapt_clip`); ``None``: the file as it is.
    notes
        Receives one-line notes (the detected heading and the turn applied).

    Raises
    ------
    ClipError
        Unknown file type, missing clip, malformed file, a ``trim`` outside the clip, a
        skeleton that matches too few of the target's humanoid bones (the message names the
        file).
    CharacterError
        A model file that cannot be read as glTF.
    """
    path, fragment = split_src(path_or_uri, base_dir)
    reader = _reader_for(path)
    clip, rest = _model(path, fragment, joints) if reader is _model else reader(path, fragment)
    if options is not None:
        return adapt_clip(clip, rest, target, options, source=str(path), notes=notes)
    return clip if target is None else fit_clip(clip, target, rest, source=str(path))


def adapt_clip(
    clip: ClipData,
    rest: dict[str, FloatArray] | None,
    target: Skeleton | None,
    options: ClipOptions,
    *,
    source: str = "",
    notes: list[str] | None = None,
) -> ClipData:
    """Apply ``[clips]`` options to a loaded clip and fit it to ``target``.

    In this order: ``trim``; ``heading`` (``"auto"`` detects the facing on the source skeleton
    ``rest``, so only clips recorded on a skeleton are turned, never woz clip JSON; below a
    confidence of 0.5 the clip is left as it is and a note says so); fitting to ``target``
    (root translation fitted to its legs unless ``scale`` is a number, which then multiplies
    the clip's own); the ``root`` mode.

    Parameters
    ----------
    clip, rest
        The clip as read and the rest positions of its source skeleton (``None`` for JSON).
    target
        The skeleton it will play on, or ``None`` (no fitting).
    options
        The options.
    source
        The clip's file, for messages.
    notes
        Receives one-line notes about the heading.

    Raises
    ------
    ClipError
        ``trim`` outside the clip, or the skeleton matches too few bones of ``target``.
    """
    where = source or f"clip '{clip.name}'"
    if options.trim is not None:
        try:
            clip = trim_clip(clip, *options.trim)
        except ClipError as exc:
            raise ClipError(f"{where}: {exc}") from None
    turn = 0.0
    if options.heading == "auto":
        estimate = detect_heading(clip, rest) if rest else None
        if estimate is not None:
            text = f"{where}: {estimate.describe()}"
            if estimate.confidence >= _MIN_CONFIDENCE:
                turn = estimate.turn_deg
            else:
                text = (
                    f"{where}: the facing is unclear ({estimate.describe()}); not turned "
                    "(set heading = degrees in [clips])"
                )
            _log.info("%s", text)
            if notes is not None:
                notes.append(text)
    else:
        turn = float(options.heading)
    clip = turn_clip(clip, turn)
    if target is not None:
        clip = fit_clip(clip, target, rest, scale_root=options.scale == "auto", source=source)
    if options.scale != "auto":
        clip = scale_root(clip, float(options.scale))
    return apply_root_mode(clip, options.root)


def load_character_clip(
    character: Character, name: str, notes: list[str] | None = None
) -> ClipData:
    """Load ``[clips]`` clip ``name`` of a character with its options, fitted to its skeleton.

    The clip is named ``name``; options default when ``settings["clip_options"]`` lacks it.

    Raises
    ------
    KeyError
        The character's ``[clips]`` has no clip ``name``.
    ClipError, CharacterError
        As :func:`load_clip`.
    """
    settings = character.settings if isinstance(character.settings, dict) else {}
    src = settings.get("clips", {})[name]
    options = settings.get("clip_options", {}).get(name, ClipOptions())
    clip = load_clip(str(src), target=character.skeleton, options=options, notes=notes)
    if clip.name == name:
        return clip
    return ClipData(
        name=str(name),
        rotations=clip.rotations,
        weights=clip.weights,
        root_position=clip.root_position,
        root_rotation=clip.root_rotation,
        duration=clip.duration,
    )


def clip_loaders(target: Skeleton | None = None) -> dict[str, FileLoader]:
    """Suffix → ``loader(path, fragment)`` for every clip file type this package reads.

    With ``target`` every loaded clip is fitted to that skeleton (module docstring).
    """

    def wrap(reader: Callable[[Path, str | None], _Source]) -> FileLoader:
        def load(path: Path, fragment: str | None) -> ClipData:
            clip, rest = reader(path, fragment)
            return clip if target is None else fit_clip(clip, target, rest, source=str(path))

        return load

    return {suffix: wrap(reader) for suffix, reader in _READERS.items()}


def _reader_for(path: Path) -> Callable[[Path, str | None], _Source]:
    name = path.name.lower()
    for suffix in sorted(_READERS, key=len, reverse=True):
        if name.endswith(suffix):
            return _READERS[suffix]
    known = ", ".join(sorted(_READERS))
    raise ClipError(f"{path}: no clip loader for this file type (known: {known})")


def _bvh(path: Path, fragment: str | None) -> _Source:
    if fragment:
        raise ClipError(f"{path}: a BVH file holds one clip; drop '#{fragment}'")
    bvh = load_bvh(path)
    return bvh_to_clip(bvh), bvh_rest_positions(bvh, bvh_frame(bvh))


def _json(path: Path, fragment: str | None) -> _Source:
    if fragment:
        raise ClipError(f"{path}: a woz clip file holds one clip; drop '#{fragment}'")
    return load_clip_json(path), None


def _vrma(path: Path, fragment: str | None) -> _Source:
    return read_vrma(path, fragment)


def _model(path: Path, fragment: str | None, joints: str = "auto") -> _Source:
    character = load_model(path)
    names = [a.name for a in character.animations]
    if fragment is None:
        if len(names) != 1:
            listed = ", ".join(names) or "none"
            raise ClipError(f"{path}: name a clip as '{path.name}#NAME' (clips: {listed})")
        fragment = names[0]
    if joints == "auto":
        joints = "humanoid" if "hips" in character.skeleton.humanoid else "all"
    clip = animation_clip(character, fragment, joints=joints)
    return clip, skeleton_rest_positions(character.skeleton)


_READERS: dict[str, Callable[[Path, str | None], _Source]] = {
    ".bvh": _bvh,
    ".vrma": _vrma,
    ".glb": _model,
    ".gltf": _model,
    ".vrm": _model,
    ".clip.json": _json,
    ".json": _json,
}


def character_clips_all(character: Character) -> tuple[dict[str, ClipData], list[str]]:
    """Every clip a character offers: its model's own animations, then its ``[clips]`` files.

    Own animations are converted with ``joints="all"`` (every animated node, so they replay
    exactly on this skeleton); ``character.toml`` clips are loaded with their options and
    fitted to this skeleton (:func:`load_character_clip`).  A clip file or animation that fails
    to load is reported, not raised, so one bad clip does not empty a clip list.

    Returns
    -------
    tuple
        ``(name → clip, problems)``; a ``[clips]`` name replaces an animation of that name.
    """
    clips: dict[str, ClipData] = {}
    problems: list[str] = []
    for anim in character.animations:
        try:
            clips[anim.name] = animation_clip(character, anim, joints="all")
        except WozError as exc:  # e.g. resampling it would pass max_clip_keys
            problems.append(f"animation '{anim.name}': {exc}")
    files = character.settings.get("clips", {}) if isinstance(character.settings, dict) else {}
    for name in dict(files):
        try:
            clips[str(name)] = load_character_clip(character, name)
        except WozError as exc:
            problems.append(f"clip '{name}': {exc}")
    return clips, problems
