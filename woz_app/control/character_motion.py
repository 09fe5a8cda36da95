"""What a character runs: its behaviour file, loaded with clip loaders fitted to its skeleton.

``<Keyframes src=…>`` in a character's ``behaviour.xml`` may name woz clip JSON, BVH, glTF/VRM
animations (``file.glb#clip``) or VRMA files; :func:`behaviour_loaders` registers the
character package's loaders with the motion package, fitted to the character's skeleton
(:func:`woz_app.character.clip_files.clip_loaders`), so a BVH clip plays on this character's
rest pose.  The behaviour package's automatic behaviours (``<Blink>``, ``<Gaze>`` …) are part
of the language here.  :func:`load_character_behaviour` gives the desk its behaviour, or
``None`` (reported) when there is none or it cannot be loaded, so the desk always starts with
the built-in idle motion; :func:`load_character_motion` gives just the motion.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from woz_app.behaviour.automatic import DecisionLog
from woz_app.behaviour.tags import behaviour_tags
from woz_app.behaviour.utterance_tag import UtteranceSetup
from woz_app.character.character_stages import with_base_stages
from woz_app.character.clip_files import clip_loaders
from woz_app.character.model import Character
from woz_app.control.idle import idle_motion
from woz_app.control.session_files import RecordingLoaders
from woz_app.errors import WozError
from woz_app.motion import Behaviour, ClipLoaders, Motion, load_behaviour
from woz_app.motion.plan import compile_tree

__all__ = [
    "behaviour_loaders",
    "behaviour_path",
    "load_character_behaviour",
    "load_character_motion",
]


def behaviour_loaders(character: Character | None = None) -> ClipLoaders:
    """Return clip loaders for every clip file type, fitted to ``character`` when given."""
    return ClipLoaders(clip_loaders(None if character is None else character.skeleton))


def behaviour_path(character: Character | None, folder: Path | None = None) -> Path | None:
    """Return the behaviour file a character runs, or ``None``.

    ``character.toml``'s ``behaviour`` when the character has settings; otherwise a
    ``behaviour.xml`` next to the model in ``folder`` (a character folder without
    ``character.toml``).  A bare model file has none.
    """
    if character is not None and isinstance(character.settings, dict):
        behaviour = character.settings.get("behaviour")
        if isinstance(behaviour, Path):
            return behaviour
        if "character_dir" in character.settings:
            return None
    if folder is not None and folder.is_dir():
        fallback = folder / "behaviour.xml"
        return fallback if fallback.is_file() else None
    return None


def load_character_behaviour(
    behaviour: Path | None,
    character: Character | None,
    report: Callable[[str], object],
    decisions: DecisionLog,
    seed: int | None = None,
    utterances: UtteranceSetup | None = None,
    read: list[Path] | None = None,
) -> Behaviour | None:
    """Load the behaviour file with the automatic behaviours' tags, or return ``None``.

    Parameters
    ----------
    behaviour
        The behaviour file, or ``None``.
    character
        The character whose skeleton the clips are fitted to (``None``: unfitted).
    report
        Receives a message when the file cannot be loaded (``None`` is returned then).
    decisions
        Where the behaviours' decisions are recorded.
    seed
        Overrides the file's seed.
    utterances
        The character's mouth, expressions and clips, for an ``<Utterances>`` layer in the
        file (``None``: a layer without a mouth).
    read
        Receives the path of every clip file the behaviour's ``src=`` loads (for
        ``session.json``'s file list); ``None``: not noted.
    """
    if behaviour is None:
        return None
    loaders = behaviour_loaders(character) if read is None else RecordingLoaders(character, read)
    try:
        return load_behaviour(
            behaviour,
            seed,
            loaders=loaders,
            tags=behaviour_tags(decisions, utterances),
        )
    except (WozError, OSError, ValueError) as exc:
        report(f"The behaviour {behaviour} cannot be loaded ({exc}); the idle motion runs.")
        return None


def load_character_motion(
    behaviour: Path | None,
    character: Character | None,
    report: Callable[[str], object],
    seed: int | None = None,
) -> Motion:
    """Return the behaviour's ``main`` motion, or :func:`~woz_app.control.idle_motion`.

    The character's base stages (:func:`~woz_app.character.character_stages.with_base_stages`:
    the relaxed stance) are under it.

    As :func:`load_character_behaviour`, with the decisions kept in a log of its own.
    """
    loaded = load_character_behaviour(behaviour, character, report, DecisionLog(), seed)
    motion = with_base_stages(loaded.main if loaded is not None else idle_motion(), character)
    compile_tree(motion)  # the stages may have moved it onto a wider layout
    return motion
