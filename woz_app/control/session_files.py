"""Every file a session read, with its role, for ``session.json``'s ``files`` list (DESIGN §7).

The desk and ``woz-app simulate`` collect ``(role, path)`` pairs here and
:func:`woz_app.session.read_files` hashes them when the session starts.  Roles:

``character``
    The character file (``character.toml``), or the model given as the character.
``model``
    The model file (``.glb``, ``.gltf``, ``.vrm``), wherever it lives (with the limit on
    outside files lifted, ``character.toml`` may name one outside its folder).
``clip``
    A ``[clips]`` file of the character (the part before ``#``).
``behaviour``, ``behaviour_clip``
    The behaviour file and each clip file its ``<Keyframes src=…>`` loaded
    (:class:`RecordingLoaders` notes them as they are read).
``utterances``, ``utterance_audio``, ``utterance_track``
    The library's ``utterances.toml`` and each utterance's audio and lip-sync track that exist.
``scenario``
    The scenario file of a simulation.

:func:`~woz_app.session.metadata.read_files` makes the paths absolute and lists a file named
under two roles once, under its first.  Nothing here hashes or opens a file (``Path.is_file``
aside).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from woz_app.behaviour.utterance_library import Library
from woz_app.character.clip_files import clip_loaders
from woz_app.character.model import Character
from woz_app.motion import ClipData, ClipLoaders

__all__ = ["FileRole", "RecordingLoaders", "character_files", "library_files"]

FileRole = tuple[str, Path]
"""``(role, path)`` of one file a session read."""


class RecordingLoaders(ClipLoaders):
    """Clip loaders (fitted to a skeleton, as :func:`behaviour_loaders`) that note each file.

    Parameters
    ----------
    character
        Clips are fitted to its skeleton (``None``: unfitted).
    read
        Each loaded file's path is appended (``path#clip``: the path), cached loads included.
    """

    def __init__(self, character: Character | None, read: list[Path]) -> None:
        super().__init__(clip_loaders(None if character is None else character.skeleton))
        self.read = read

    def load(self, src: str | Path, base_dir: str | Path | None = None) -> ClipData:
        """Load ``src`` as :meth:`ClipLoaders.load` does; note its file first."""
        path, _ = self.split(src, base_dir)
        self.read.append(path)
        return super().load(src, base_dir)


def character_files(path: Path | None, character: Character | None) -> list[FileRole]:
    """Return the character's files: its ``character.toml``, model and ``[clips]`` files.

    ``path`` is what the desk was given (a folder, a ``character.toml`` or a model file);
    ``None`` or a character that did not load: nothing.
    """
    if path is None or character is None:
        return []
    out: list[FileRole] = []
    settings: Mapping[str, object] = (
        character.settings if isinstance(character.settings, dict) else {}
    )
    toml = path / "character.toml" if path.is_dir() else path
    model = settings.get("model")
    if settings and toml.is_file():
        out.append(("character", toml))
    if isinstance(model, Path):
        out.append(("model", model))
    elif character.path is not None:
        out.append(("model", Path(character.path)))
    clips = settings.get("clips")
    if isinstance(clips, dict):
        for src in clips.values():
            text = str(src)
            file = Path(text)
            if not file.exists() and "#" in text:
                file = Path(text.rsplit("#", 1)[0])
            out.append(("clip", file))
    return out


def library_files(library: Library | None) -> list[FileRole]:
    """Return the library's ``utterances.toml`` and every audio file and track that exists."""
    if library is None:
        return []
    out: list[FileRole] = [("utterances", library.path)]
    for utterance in library.utterances:
        if utterance.audio.is_file():
            out.append(("utterance_audio", utterance.audio))
        if utterance.visemes.is_file():
            out.append(("utterance_track", utterance.visemes))
    return out
