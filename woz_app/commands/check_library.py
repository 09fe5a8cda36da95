"""``woz-app check LIBRARY``: every problem of an utterance library, one line each.

The library is loaded with :func:`woz_app.behaviour.load_library` and the checks that the
pure loader leaves to its caller:

* each audio file is decoded to the end with libsndfile (WAV, FLAC, Ogg at any rate), so a
  truncated or corrupt file is found before a session, not during it;
* each viseme track is read with :func:`woz_app.lipsync.load_track`, and its duration must
  match the audio's within :data:`TRACK_TOLERANCE_S` (a stale track after a re-recording);
* gesture clips and expressions must exist on the character: the folder named by the
  environment variable ``WOZ_APP_CHARACTER``, else the bundled one (the first folder of the
  repository's ``characters/`` with a ``character.toml``).

Prints ``OK <library>: N utterances in C categories …`` when everything is usable, else one
line per problem (``utterances.toml:LINE: utterance 'id': key: message``) and exits 1.
:func:`load_checked_library` is the same load for the desk.
"""

from __future__ import annotations

import os
from collections.abc import Collection
from pathlib import Path
from typing import Any

from woz_app.behaviour import Library, load_library

__all__ = [
    "CHARACTER_VARIABLE",
    "TRACK_TOLERANCE_S",
    "audio_duration",
    "bundled_character_folder",
    "character_names",
    "check_library",
    "check_track",
    "load_checked_library",
]

TRACK_TOLERANCE_S = 0.05
"""How far a viseme track's duration may be from its audio's (seconds)."""

CHARACTER_VARIABLE = "WOZ_APP_CHARACTER"
"""Environment variable naming the character folder a library is checked against."""

_BLOCK_FRAMES = 65536


def audio_duration(path: Path) -> float:
    """Decode ``path`` to the end; return its duration in seconds.

    Raises
    ------
    InputFileError
        libsndfile cannot read it, it has no samples, or its data is damaged.
    InputLimitError
        Longer than ``max_duration_s``.
    """
    import soundfile

    from woz_app.errors import InputFileError, InputLimitError
    from woz_app.limits import Limits, current_limits

    try:
        info = soundfile.info(str(path))
    except (RuntimeError, ValueError, TypeError, soundfile.LibsndfileError):
        raise InputFileError("libsndfile cannot read it as audio") from None
    if info.samplerate <= 0 or info.channels <= 0 or info.frames <= 0:
        raise InputFileError("the audio file holds no samples")
    limit = current_limits().max_duration_s
    if info.frames / info.samplerate > limit:
        raise InputLimitError(
            f"longer than the limit max_duration_s={limit}; "
            + Limits.how_to_raise("max_duration_s")
        )
    frames = 0
    try:
        for block in soundfile.blocks(str(path), blocksize=_BLOCK_FRAMES, dtype="int16"):
            frames += len(block)
    except (RuntimeError, ValueError, TypeError, soundfile.LibsndfileError):
        raise InputFileError(f"the audio data is damaged after {frames} frames") from None
    if frames == 0:
        raise InputFileError("the audio file holds no samples")
    return frames / float(info.samplerate)


def check_track(path: Path, audio_duration_s: float | None) -> None:
    """Read the viseme track ``path``; check it fits audio of ``audio_duration_s`` seconds.

    Raises
    ------
    TrackFileError, InputFileError, InputLimitError
        The track is invalid.
    ValueError
        Its duration differs from the audio's by more than :data:`TRACK_TOLERANCE_S`.
    """
    from woz_app.lipsync import load_track

    track = load_track(path)
    if audio_duration_s is not None and abs(track.duration - audio_duration_s) > TRACK_TOLERANCE_S:
        raise ValueError(
            f"the track lasts {track.duration:.2f} s but the audio {audio_duration_s:.2f} s; "
            "remake it with 'woz-app utterances build LIBRARY --force'"
        )


def bundled_character_folder() -> Path | None:
    """Return the character a library is checked against (see above), or ``None``."""
    named = os.environ.get(CHARACTER_VARIABLE)
    if named:
        return Path(named)
    root = Path(__file__).resolve().parents[2] / "characters"
    if not root.is_dir():
        return None
    for folder in sorted(p for p in root.iterdir() if p.is_dir()):
        if (folder / "character.toml").is_file():
            return folder
    return None


def character_names(folder: Path) -> tuple[Collection[str], Collection[str]]:
    """Return the clip names and expression (morph) names of the character in ``folder``."""
    from woz_app.character.character_file import load_character

    character = load_character(folder)
    clips = set(character.settings.get("clips", {})) | set(character.clips)
    return clips, set(character.morph_names)


def load_checked_library(
    folder: Path,
    *,
    clips: Collection[str] | None = None,
    expressions: Collection[str] | None = None,
) -> Library:
    """Load a library with the decode and track checks (and the given character's names)."""
    return load_library(
        folder,
        clips=clips,
        expressions=expressions,
        check_audio=audio_duration,
        check_visemes=check_track,
    )


def check_library(path: Path, seed: int | None = None) -> tuple[int, list[str], list[str]]:
    """Check the utterance library in ``path``: ``(status, stdout lines, stderr lines)``."""
    del seed
    from woz_app.errors import WozError

    out: list[str] = []
    try:
        clips: Any = None
        expressions: Any = None
        character = bundled_character_folder()
        if character is not None:
            try:
                clips, expressions = character_names(character)
            except (WozError, OSError, ValueError) as exc:
                out.append(f"note {path}: clips and expressions not checked ({exc})")
        else:
            out.append(f"note {path}: no character found; clips and expressions not checked")
        library = load_checked_library(path, clips=clips, expressions=expressions)
    except (WozError, OSError) as exc:
        return 1, out, [str(exc)]
    problems = library.problem_lines()
    if problems:
        return 1, out, problems
    count = len(library.utterances)
    categories = len(library.categories)
    against = f", gestures and expressions checked against {character}" if clips else ""
    out.insert(
        0,
        f"OK {path}: {count} utterance{'s' if count != 1 else ''} in {categories} "
        f"categor{'ies' if categories != 1 else 'y'}{against}",
    )
    return 0, out, []
