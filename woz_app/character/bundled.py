"""Where the bundled character lives: the repository's ``characters/`` folder.

Pure (no GL): the desk, ``woz-app render`` and the benches ask here for the character to use
when none is given.  ``tools/character_builder`` writes the folder.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["REPOSITORY_CHARACTERS", "bundled_character_path"]

_MODEL_SUFFIXES = (".glb", ".gltf", ".vrm")


REPOSITORY_CHARACTERS = Path(__file__).resolve().parents[2] / "characters"
"""The repository's ``characters/`` folder (absent in an installed wheel)."""


def bundled_character_path(characters: Path | None = None) -> Path | None:
    """Return the first character folder under ``characters/``, or ``None``.

    Parameters
    ----------
    characters
        The folder to look in; ``None`` means the repository's (:data:`REPOSITORY_CHARACTERS`).

    Returns
    -------
    Path or None
        The first sub-folder, in sorted name order, that holds a ``character.toml`` or a model
        file (``.glb``, ``.gltf``, ``.vrm``, any case); ``None`` when the folder is missing (an
        installed wheel carries no characters) or holds no such sub-folder.  Files directly in
        ``characters/`` are not characters.
    """
    root = REPOSITORY_CHARACTERS if characters is None else characters
    if not root.is_dir():
        return None
    for folder in sorted(p for p in root.iterdir() if p.is_dir()):
        if (folder / "character.toml").is_file() or any(
            f.is_file() and f.suffix.lower() in _MODEL_SUFFIXES for f in folder.iterdir()
        ):
            return folder
    return None
