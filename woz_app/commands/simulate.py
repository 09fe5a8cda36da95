"""``woz-app simulate``: the whole character headless from a scenario file (DESIGN §8).

``woz-app simulate --scenario FILE.json --seconds N --out DIR [--seed S] [--character DIR]
[--utterances DIR]`` runs the character's behaviour (default: the bundled character) with its
utterances (default: the bundled ``utterances/demo``) through the scenario, without a window
or an audio device, and writes a session folder into ``DIR`` as a live session does
(``session.json`` with the seed used and every file read — scenario, character file, model,
clips, behaviour and its clips, utterance audio and tracks — hashed in its ``files`` list,
``events.jsonl``, ``tracker.tsv``, ``mic.tsv``).  Time advances in fixed 90 Hz frames
(:class:`woz_app.control.simulate.Simulation`); the audio engine runs on a null backend
stepped with the frames, so utterances start and end with their real audio timing.  The same
scenario, seed and files give the same ``events.jsonl``.

Prints the session folder and the speed (``simulated 120 s in 9.4 s (12.8× real time)``); a
progress bar goes to stderr on a terminal.  Exit status 0, or 1 with one line
``woz-app simulate: <file>: <problem>`` on bad input (the scenario is checked before anything
runs, its parameter names against the behaviour and its utterance ids against the library).

:func:`simulate` is the same run in-process, for tests and scripts.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import TYPE_CHECKING, TextIO

if TYPE_CHECKING:
    from woz_app.audio import NullBackend
    from woz_app.character.model import Character
    from woz_app.control import UtteranceCue
    from woz_app.control.simulate import TagsFor
    from woz_app.motion.xmlfile.schema import TagSpec

__all__ = [
    "AUDIO_BLOCK",
    "AUDIO_RATE_HZ",
    "SimulateOptions",
    "SimulateResult",
    "add_arguments",
    "bundled_character",
    "run",
    "simulate",
]

AUDIO_RATE_HZ = 48_000
"""The simulated audio stream's rate (Hz)."""
AUDIO_BLOCK = 480
"""Frames per simulated audio buffer (10 ms)."""

_TOOL = "woz-app simulate"
_REPO_ROOT = Path(__file__).resolve().parents[2]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register this command's arguments."""
    parser.add_argument(
        "--scenario", type=Path, required=True, metavar="FILE.json", help="the scenario file"
    )
    parser.add_argument(
        "--seconds", type=float, required=True, metavar="N", help="simulated seconds to run"
    )
    parser.add_argument(
        "--out", type=Path, required=True, metavar="DIR", help="where the session folder goes"
    )
    parser.add_argument(
        "--seed", type=int, default=None, metavar="S", help="behaviour seed (default: the file's)"
    )
    parser.add_argument(
        "--character", type=Path, default=None, metavar="DIR", help="character (default: bundled)"
    )
    parser.add_argument(
        "--utterances",
        type=Path,
        default=None,
        metavar="DIR",
        help="utterance library (default: the bundled utterances/demo)",
    )


@dataclass(frozen=True, slots=True)
class SimulateOptions:
    """What to simulate (the command's options).

    Attributes
    ----------
    behaviour
        Run this behaviour file instead of the character's (in-process use only).
    """

    scenario: Path
    seconds: float
    out: Path
    seed: int | None = None
    character: Path | None = None
    utterances: Path | None = None
    behaviour: Path | None = None


@dataclass(slots=True)
class SimulateResult:
    """What a run made: the session folder, simulated and wall-clock seconds, warnings."""

    folder: Path
    seconds: float
    wall_s: float
    frames: int
    warnings: list[str] = field(default_factory=list)

    @property
    def speed(self) -> float:
        """Simulated seconds per wall-clock second."""
        return self.seconds / self.wall_s if self.wall_s > 0 else math.inf


def bundled_character() -> Path | None:
    """Return the bundled character: the first folder of ``characters/`` with a character.toml."""
    root = _REPO_ROOT / "characters"
    if not root.is_dir():
        return None
    for folder in sorted(p for p in root.iterdir() if p.is_dir()):
        if (folder / "character.toml").is_file():
            return folder
    return None


class _Progress:
    """A progress bar of simulated seconds on a terminal (silent elsewhere)."""

    def __init__(self, seconds: float, stream: TextIO | None) -> None:
        from woz_app.commands.utterances import ProgressBar

        self.bar = ProgressBar(math.ceil(seconds), stream)

    def __call__(self, t: float) -> None:
        self.bar.done = min(self.bar.total, math.floor(t))
        self.bar.show("simulated seconds")

    def finish(self, *, complete: bool) -> None:
        if complete:
            self.bar.done = self.bar.total
            self.bar.show("simulated seconds")
        self.bar.finish()


class _HandSteps:
    """The simulation's audio stepper: one buffer of the hand-stepped null backend."""

    def __init__(self, backend: NullBackend) -> None:
        self.backend = backend
        self.block_s = backend.blocksize / backend.sample_rate_hz

    def step(self) -> None:
        self.backend.step()


def _check_seconds(seconds: float) -> float:
    from woz_app.errors import InputLimitError
    from woz_app.limits import current_limits

    if not (math.isfinite(seconds) and seconds > 0):
        raise ValueError(f"--seconds must be a positive number of seconds, got {seconds:g}")
    lim = current_limits()
    if seconds > lim.max_duration_s:
        raise InputLimitError(lim.exceeded_message(f"--seconds {seconds:g}", "max_duration_s"))
    return seconds


def _load_character(path: Path) -> Character:
    from woz_app.character.character_file import load_character

    if not path.exists():
        raise FileNotFoundError(f"{path}: no such character file or folder")
    return load_character(path)


def simulate(
    options: SimulateOptions,
    *,
    tags: TagsFor | None = None,
    progress_stream: TextIO | None = None,
    wall_clock: Callable[[], datetime] = datetime.now,
) -> SimulateResult:
    """Run a simulation in-process; return what it made.

    Parameters
    ----------
    options
        The command's options.
    tags
        The behaviour tags (default :func:`woz_app.control.simulate.simulation_tags`).
    progress_stream
        Where a progress bar is drawn when it is a terminal (default stderr).
    wall_clock
        Local time for the session folder's name and the clock epoch.

    Raises
    ------
    WozError, OSError, ValueError
        Bad input: the message is one line naming the file and the problem.
    """
    from woz_app import __version__
    from woz_app.control.scenario import load_scenario

    seconds = _check_seconds(float(options.seconds))
    scenario = load_scenario(options.scenario)  # before anything slow: bad input fails fast

    from woz_app.audio import AudioEngine, NullBackend
    from woz_app.behaviour.automatic import DecisionLog
    from woz_app.behaviour.utterance_tag import UtteranceSetup
    from woz_app.character.clip_files import character_clips_all
    from woz_app.control.character_motion import behaviour_path
    from woz_app.control.session_files import character_files, library_files
    from woz_app.control.simulate import (
        RATE_HZ,
        Simulation,
        default_posture_detector,
        load_simulated_behaviour,
        simulation_tags,
    )
    from woz_app.gui.audio_output import EngineOutput
    from woz_app.gui.utterance_media import default_library, load_desk_cues
    from woz_app.session import FileRef, ManualClock, Session, SessionMetadata
    from woz_app.session.metadata import read_files

    character_path = options.character if options.character is not None else bundled_character()
    if character_path is None:
        raise FileNotFoundError("no bundled character found; give --character DIR")
    character = _load_character(character_path)
    folder = character_path if character_path.is_dir() else None
    behaviour_file = options.behaviour or behaviour_path(character, folder)
    clips, clip_problems = character_clips_all(character)
    morphs = tuple(character.morph_names)
    table = character.settings.get("visemes")
    setup = UtteranceSetup.of(table if isinstance(table, dict) else None, morphs, clips.values())
    visemes = setup.visemes
    decisions = DecisionLog()

    def desk_tags(log: DecisionLog) -> tuple[TagSpec, ...]:
        return simulation_tags(log, setup)

    behaviour_clips: list[Path] = []
    behaviour = (
        load_simulated_behaviour(
            behaviour_file, character, decisions, options.seed, tags or desk_tags, behaviour_clips
        )
        if behaviour_file is not None
        else None
    )
    library = options.utterances if options.utterances is not None else default_library()
    cues: list[UtteranceCue] = []
    loaded_library = None
    if library is not None:
        if not (library / "utterances.toml").is_file():
            raise FileNotFoundError(f"{library}: no utterances.toml in this folder")
        loaded_library, cues = load_desk_cues(library, AUDIO_RATE_HZ, 1)
    files = [
        ("scenario", options.scenario),
        *character_files(character_path, character),
        *([("behaviour", behaviour_file)] if behaviour_file is not None else []),
        *(("behaviour_clip", p) for p in behaviour_clips),
        *library_files(loaded_library),
    ]

    clock = ManualClock(wall_time_s=time.time())
    backend = NullBackend(AUDIO_RATE_HZ, 1, AUDIO_BLOCK, threaded=False)
    engine = AudioEngine(backend, now=clock.now)
    try:
        sim = Simulation(
            scenario,
            behaviour=behaviour,
            decisions=decisions,
            port=EngineOutput(engine),
            audio=_HandSteps(backend),
            clips=clips,
            visemes=visemes,
            morphs=morphs,
            cues=cues,
            library=str(library) if library is not None else "",
            rate_hz=RATE_HZ,
            posture_detector=default_posture_detector(),
        )
        for problem in clip_problems:
            sim.warn(f"a clip of the character cannot be loaded: {problem}")
        for text in character.warnings:
            sim.warn(f"the character has a problem: {text}")
        from woz_app.app import git_revision

        metadata = SessionMetadata(
            participant=scenario.participant_id,
            condition="simulate",
            operator=_TOOL,
            notes=scenario.description,
            app_version=__version__,
            git_revision=git_revision(),
            character=FileRef.of(character_path),
            utterances=FileRef.of(library) if library is not None else None,
            behaviour=FileRef.of(behaviour_file) if behaviour_file is not None else None,
            seed=behaviour.seed if behaviour is not None else options.seed,
            files=read_files(files),
            extra={
                "scenario": FileRef.of(options.scenario).to_json(),
                "simulate": {
                    "seconds": seconds,
                    "rate_hz": RATE_HZ,
                    "audio": f"null backend, {AUDIO_RATE_HZ} Hz, {AUDIO_BLOCK}-frame buffers "
                    "stepped with the frames",
                },
            },
        )
        engine.start()
        session = Session.open(options.out, metadata, clock, wall_clock(), max_unwritten_s=math.inf)
        progress = _Progress(seconds, progress_stream)
        start = time.perf_counter()
        try:
            summary = sim.run(session, clock, seconds, progress)
        except BaseException:
            progress.finish(complete=False)
            session.close(t=clock.t, reason="simulation_failed")
            raise
        wall = time.perf_counter() - start
        progress.finish(complete=True)
        session.close(t=seconds, reason="simulation_end")
    finally:
        engine.close()
    return SimulateResult(session.folder, seconds, wall, summary.frames, summary.warnings)


def run(args: argparse.Namespace) -> int:
    """Run the command; return 0, or 1 with one line on stderr."""
    from woz_app.errors import WozError

    options = SimulateOptions(
        scenario=args.scenario,
        seconds=args.seconds,
        out=args.out,
        seed=args.seed,
        character=args.character,
        utterances=args.utterances,
    )
    try:
        if options.seed is not None and options.seed < 0:
            raise ValueError(f"--seed must be a whole number >= 0, got {options.seed}")
        result = simulate(options)
    except (WozError, OSError, ValueError) as exc:
        print(f"{_TOOL}: {' '.join(str(exc).split())}", file=sys.stderr)
        return 1
    print(f"wrote {result.folder}")
    note = f"; {len(result.warnings)} warnings in the log" if result.warnings else ""
    print(
        f"simulated {result.seconds:g} s in {result.wall_s:.1f} s "
        f"({result.speed:.1f}× real time){note}"
    )
    return 0
