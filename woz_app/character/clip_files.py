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

``motion`` must not import ``character``, so the app layer registers these with the motion
package: ``ClipLoaders(clip_loaders(character.skeleton))`` (each loader is
``loader(path, fragment)``).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from woz_app.character.bvh import load_bvh
from woz_app.character.bvh_clip import bvh_frame, bvh_rest_positions, bvh_to_clip
from woz_app.character.fitting import fit_clip, skeleton_rest_positions
from woz_app.character.gltf import load_model
from woz_app.character.gltf_clips import animation_clip
from woz_app.character.model import Character
from woz_app.character.quat import FloatArray
from woz_app.character.skeleton import Skeleton
from woz_app.character.vrma import read_vrma
from woz_app.errors import WozError
from woz_app.motion.clip import ClipData, load_clip_json
from woz_app.motion.errors import ClipError

__all__ = ["character_clips_all", "clip_loaders", "load_clip", "split_src"]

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

    Raises
    ------
    ClipError
        Unknown file type, missing clip, malformed file (the message names the file).
    CharacterError
        A model file that cannot be read as glTF.
    """
    path, fragment = split_src(path_or_uri, base_dir)
    reader = _reader_for(path)
    clip, rest = _model(path, fragment, joints) if reader is _model else reader(path, fragment)
    return clip if target is None else fit_clip(clip, target, rest)


def clip_loaders(target: Skeleton | None = None) -> dict[str, FileLoader]:
    """Suffix → ``loader(path, fragment)`` for every clip file type this package reads.

    With ``target`` every loaded clip is fitted to that skeleton (module docstring).
    """

    def wrap(reader: Callable[[Path, str | None], _Source]) -> FileLoader:
        def load(path: Path, fragment: str | None) -> ClipData:
            clip, rest = reader(path, fragment)
            return clip if target is None else fit_clip(clip, target, rest)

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
    exactly on this skeleton); ``character.toml`` clips are loaded with :func:`load_clip` and
    fitted to this skeleton.  A clip file or animation that fails to load is reported, not
    raised, so one bad clip does not empty a clip list.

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
    for name, src in dict(files).items():
        try:
            clip = load_clip(str(src), target=character.skeleton)
        except WozError as exc:
            problems.append(f"clip '{name}': {exc}")
            continue
        clips[str(name)] = ClipData(
            name=str(name),
            rotations=clip.rotations,
            weights=clip.weights,
            root_position=clip.root_position,
            root_rotation=clip.root_rotation,
            duration=clip.duration,
        )
    return clips, problems
