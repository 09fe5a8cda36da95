"""Loading an utterance library for the desk: every sound decoded once, ready to play (no Qt).

:func:`load_desk_cues` loads the library with :func:`woz_app.behaviour.load_library` and, as
its decode-level checks, prepares each audio file for the engine
(:func:`woz_app.audio.load_clip`: resampled to the stream's rate) and reads each viseme track
(:func:`woz_app.lipsync.load_track`, whose duration must match the audio's within
:data:`woz_app.commands.check_library.TRACK_TOLERANCE_S`), keeping what they loaded: a press
then only hands a prepared buffer to the engine.  Each library utterance becomes an
:class:`~woz_app.control.UtteranceCue`; one that cannot play carries its problems (the
button's tooltip says why).
"""

from __future__ import annotations

from collections.abc import Collection
from pathlib import Path

from woz_app.audio import AudioClip, load_clip
from woz_app.behaviour import Library, load_library
from woz_app.commands.check_library import TRACK_TOLERANCE_S
from woz_app.control import UtteranceCue, library_cue
from woz_app.lipsync import LipsyncTrack, load_track

__all__ = ["default_library", "load_desk_cues"]

REPO_ROOT = Path(__file__).resolve().parents[2]


def default_library() -> Path | None:
    """Return the bundled demo library (``utterances/demo`` of the repository), if present."""
    folder = REPO_ROOT / "utterances" / "demo"
    return folder if (folder / "utterances.toml").is_file() else None


def load_desk_cues(
    folder: Path,
    sample_rate_hz: int,
    channels: int = 2,
    *,
    clips: Collection[str] | None = None,
    expressions: Collection[str] | None = None,
) -> tuple[Library, list[UtteranceCue]]:
    """Load the library in ``folder`` with its sounds prepared at ``sample_rate_hz``.

    Parameters
    ----------
    clips, expressions
        The character's clip and expression names (``None``: not checked; the controller
        then leaves out what the character lacks, with a warning).

    Raises
    ------
    WozError, OSError
        The library file itself cannot be read (see :func:`~woz_app.behaviour.load_library`);
        problems of single utterances never raise.
    """
    sounds: dict[Path, AudioClip] = {}
    tracks: dict[Path, LipsyncTrack] = {}

    def check_audio(path: Path) -> float:
        clip = load_clip(path, sample_rate_hz, channels)
        sounds[path] = clip
        return clip.duration_s

    def check_visemes(path: Path, duration_s: float | None) -> None:
        track = load_track(path)
        if duration_s is not None and abs(track.duration - duration_s) > TRACK_TOLERANCE_S:
            raise ValueError(
                f"the track lasts {track.duration:.2f} s but the audio {duration_s:.2f} s; "
                "remake it with 'woz-app utterances build LIBRARY --force'"
            )
        tracks[path] = track

    library = load_library(
        folder,
        clips=clips,
        expressions=expressions,
        check_audio=check_audio,
        check_visemes=check_visemes,
    )
    cues = []
    for utterance in library.utterances:
        if utterance.problems:
            cues.append(library_cue(utterance, None, None))
            continue
        sound = sounds.get(utterance.audio)
        track = tracks.get(utterance.visemes)
        cues.append(
            library_cue(
                utterance,
                sound if sound is not None else "it was not loaded",
                track if track is not None else "it was not loaded",
            )
        )
    return library, cues
