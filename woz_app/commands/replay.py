"""``woz-app replay SESSION [--check] [--out DIR]``: re-run a simulated session (DESIGN §11).

A session folder written by ``woz-app simulate`` (its ``session.json`` has a ``simulate``
key) records everything the run depended on: the scenario (path and SHA-256), the seed
actually used, the simulated seconds and frame rate, the character, utterance library and
behaviour, and the path, SHA-256 and role of every file read (``files``).  ``replay``:

1. reads the folder (``session.json``, ``events.jsonl``);
2. verifies that every file in ``files`` still has its recorded SHA-256 (and the scenario
   its ``scenario`` hash; a session without a ``files`` list has its behaviour file checked
   too): a changed or missing file exits 1 naming the file, its role and "hash no longer
   matches";
3. re-runs the simulation with those inputs through :func:`woz_app.commands.simulate.simulate`,
   the same code ``woz-app simulate`` runs (a progress bar on a terminal);
4. with ``--check``, compares every replayed ``character_state`` with the logged one
   (:func:`woz_app.session.replay_check.compare_states`: ``t``, ``root``, ``heading_deg``,
   ``facing``, ``gaze``, each to 1e-6) and prints ``replay: N states, max difference X,
   0 divergences`` (exit 0), or the same line with the count and, on stderr, the first
   divergence ``woz-app replay: …/events.jsonl: first divergence at t=… s: <field> logged …,
   replayed …`` (exit 1).

``--check`` alone leaves no new session folder: the replay is written to a temporary folder
that is deleted afterwards.  ``--out DIR`` keeps the replayed session folder in ``DIR``; it is
required without ``--check``.

Recorded paths that are relative (``--scenario scenario.json`` as typed) are resolved against
the folder ``simulate`` ran in, which the absolute scenario path of ``files`` gives; failing
that (older sessions), against the session folder's parent, then the current folder.  A
scenario, character, library or behaviour that cannot be found exits 1 naming it.

Live desk sessions (no ``simulate`` key) cannot be replayed yet: exit 1 saying so.  Exit
status 0, or 1 with one line ``woz-app replay: <file>: <problem>``.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from woz_app.session.replay_check import StateComparison

from woz_app.errors import WozError

__all__ = [
    "RecordedInputs",
    "ReplayError",
    "ReplayOutcome",
    "add_arguments",
    "recorded_inputs",
    "replay",
    "run",
    "verify_files",
]

_TOOL = "woz-app replay"


class ReplayError(WozError, ValueError):
    """The session cannot be replayed (live session, missing or changed input, bad folder)."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register this command's arguments."""
    parser.add_argument("session", type=Path, metavar="SESSION", help="the session folder")
    parser.add_argument(
        "--check",
        action="store_true",
        help="compare the replayed character_state with the log; exit 1 at a divergence",
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        metavar="DIR",
        help="write the replayed session folder into DIR (required without --check)",
    )


@dataclass(frozen=True, slots=True)
class RecordedInputs:
    """What a simulated session ran with, resolved to files that exist now.

    Attributes
    ----------
    scenario
        The scenario file.
    seconds
        Simulated seconds.
    seed
        The behaviour seed actually used (``None`` when none was recorded).
    character, utterances, behaviour
        The character (folder or model file), utterance library folder and behaviour file
        (``None``: not used).
    files
        ``(path, sha256, role)`` of every file the session read (empty for sessions written
        before ``files`` existed).
    """

    scenario: Path
    scenario_sha256: str
    seconds: float
    seed: int | None
    character: Path | None
    utterances: Path | None
    behaviour: Path | None
    behaviour_sha256: str | None
    files: tuple[tuple[Path, str, str], ...]


@dataclass(frozen=True, slots=True)
class ReplayOutcome:
    """What :func:`replay` did.

    Attributes
    ----------
    folder
        The replayed session folder (``None`` when it was temporary and is gone).
    seconds, wall_s
        Simulated seconds and the wall-clock seconds the re-run took.
    comparison
        The ``character_state`` comparison (``None`` without ``check``).
    """

    folder: Path | None
    seconds: float
    wall_s: float
    comparison: StateComparison | None

    @property
    def speed(self) -> float:
        """Simulated seconds per wall-clock second."""
        return self.seconds / self.wall_s if self.wall_s > 0 else math.inf


def _where(meta_path: Path, key: str) -> str:
    return f"{meta_path}: {key}"


def _ref_path(meta: Mapping[str, Any], key: str, meta_path: Path) -> tuple[str, str] | None:
    """Return ``(path, sha256)`` of the file reference ``meta[key]``, or ``None`` when null."""
    ref = meta.get(key)
    if ref is None:
        return None
    if not (
        isinstance(ref, dict)
        and isinstance(ref.get("path"), str)
        and ref["path"]
        and isinstance(ref.get("sha256"), str)
    ):
        raise ReplayError(f"{_where(meta_path, key)} is not a {{path, sha256}} object")
    return ref["path"], ref["sha256"]


def _files(meta: Mapping[str, Any], meta_path: Path) -> tuple[tuple[Path, str, str], ...]:
    entries = meta.get("files", [])
    if not isinstance(entries, list):
        raise ReplayError(f"{_where(meta_path, 'files')} is not a list")
    out: list[tuple[Path, str, str]] = []
    for i, entry in enumerate(entries):
        if not (
            isinstance(entry, dict)
            and all(isinstance(entry.get(k), str) and entry[k] for k in ("path", "sha256", "role"))
        ):
            raise ReplayError(f"{_where(meta_path, f'files[{i}]')} is not a {{path, sha256, role}}")
        out.append((Path(entry["path"]), entry["sha256"], entry["role"]))
    return tuple(out)


def _base_folder(recorded: str, files: Sequence[tuple[Path, str, str]]) -> Path | None:
    """Return the folder ``simulate`` ran in: the absolute scenario path minus ``recorded``."""
    rel = Path(recorded)
    if rel.is_absolute():
        return None
    n = len(rel.parts)
    for path, _, role in files:
        if role == "scenario" and path.is_absolute() and path.parts[-n:] == rel.parts:
            return Path(*path.parts[:-n])
    return None


def _resolve(recorded: str, what: str, candidates: Sequence[Path | None], meta_path: Path) -> Path:
    path = Path(recorded)
    if path.is_absolute():
        if path.exists():
            return path
        raise ReplayError(f"{path}: the {what} the session ran with is not found")
    tried: list[Path] = []
    for base in candidates:
        if base is None or base in tried:
            continue
        tried.append(base)
        if (base / path).exists():
            return base / path
    places = ", ".join(str(b) for b in tried)
    raise ReplayError(
        f"{recorded}: the {what} recorded in {meta_path} is not found (looked in {places})"
    )


def recorded_inputs(folder: Path, meta: Mapping[str, Any]) -> RecordedInputs:
    """Return the inputs a simulated session recorded, resolved to files that exist now.

    Raises
    ------
    ReplayError
        A live session (no ``simulate`` key), malformed settings, or an input that cannot be
        found (the message names it).
    """
    meta_path = folder / "session.json"
    settings = meta.get("simulate")
    if settings is None:
        raise ReplayError(
            f'{meta_path}: a live desk session (no "simulate" settings); replaying live '
            "sessions is not built yet, only sessions written by woz-app simulate"
        )
    if not isinstance(settings, dict):
        raise ReplayError(f"{_where(meta_path, 'simulate')} is not an object")
    seconds = settings.get("seconds")
    if isinstance(seconds, bool) or not isinstance(seconds, int | float) or not seconds > 0:
        raise ReplayError(f"{_where(meta_path, 'simulate.seconds')} is not a positive number")
    from woz_app.limits import current_limits

    if seconds > current_limits().max_duration_s:
        raise current_limits().exceeded(
            f"{_where(meta_path, 'simulate.seconds')} is {seconds:g}", "max_duration_s"
        )
    from woz_app.control.simulate import RATE_HZ

    rate = settings.get("rate_hz", RATE_HZ)
    if rate != RATE_HZ:
        raise ReplayError(
            f"{_where(meta_path, 'simulate.rate_hz')} is {rate!r:.20}; this woz-app "
            f"simulates at {RATE_HZ:g} Hz and cannot replay it"
        )
    seed = meta.get("seed")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
        raise ReplayError(f"{_where(meta_path, 'seed')} is not a whole number >= 0")
    files = _files(meta, meta_path)
    scenario_ref = _ref_path(meta, "scenario", meta_path)
    if scenario_ref is None:
        raise ReplayError(f"{meta_path}: no scenario recorded")
    base = _base_folder(scenario_ref[0], files)
    candidates = (base, folder.absolute().parent, Path.cwd())

    def find(key: str, what: str) -> tuple[Path, str] | None:
        ref = _ref_path(meta, key, meta_path)
        if ref is None:
            return None
        return _resolve(ref[0], what, candidates, meta_path), ref[1]

    scenario = _resolve(scenario_ref[0], "scenario file", candidates, meta_path)
    character = find("character", "character")
    utterances = find("utterances", "utterance library")
    behaviour = find("behaviour", "behaviour file")
    return RecordedInputs(
        scenario=scenario,
        scenario_sha256=scenario_ref[1],
        seconds=float(seconds),
        seed=seed,
        character=None if character is None else character[0],
        utterances=None if utterances is None else utterances[0],
        behaviour=None if behaviour is None else behaviour[0],
        behaviour_sha256=None if behaviour is None else behaviour[1],
        files=files,
    )


def verify_files(inputs: RecordedInputs) -> int:
    """Check that every recorded file still has its SHA-256; return how many were checked.

    The ``files`` list, and the scenario (where it was found now); without a ``files`` list
    the behaviour file too.

    Raises
    ------
    ReplayError
        A file that is gone or whose content changed: ``<path>: <role> file: hash no longer
        matches the session's …``.
    """
    from woz_app.session.errors import SessionFileError
    from woz_app.session.metadata import file_sha256

    checks = list(inputs.files)
    checks.append((inputs.scenario, inputs.scenario_sha256, "scenario"))
    if not inputs.files and inputs.behaviour is not None and inputs.behaviour_sha256:
        checks.append((inputs.behaviour, inputs.behaviour_sha256, "behaviour"))
    seen: set[Path] = set()
    for path, sha256, role in checks:
        key = path.absolute()
        if key in seen:
            continue
        seen.add(key)
        if not path.is_file():
            raise ReplayError(
                f"{path}: {role} file is missing or not a regular file; hash no longer "
                "matches the session's "
                f"(recorded {sha256[:12]}…)"
            )
        try:
            now = file_sha256(path)
        except SessionFileError as exc:
            raise ReplayError(f"{path}: {role} file cannot be read to hash it ({exc})") from exc
        if now != sha256:
            raise ReplayError(
                f"{path}: {role} file: hash no longer matches the session's "
                f"(recorded {sha256[:12]}…, now {now[:12]}…)"
            )
    return len(seen)


def replay(folder: Path, *, check: bool, out: Path | None = None) -> ReplayOutcome:
    """Replay the simulated session in ``folder``; compare its states when ``check``.

    Parameters
    ----------
    folder
        The session folder.
    check
        Compare the replayed ``character_state`` events with the logged ones.
    out
        Where the replayed session folder goes (``None``: a temporary folder, deleted;
        allowed only with ``check``).

    Raises
    ------
    WozError, OSError, ValueError
        Bad input: the message is one line naming the file and the problem.
    """
    from woz_app.commands.simulate import SimulateOptions, simulate
    from woz_app.session import load_session
    from woz_app.session.replay_check import compare_states

    if out is None and not check:
        raise ReplayError("--out DIR is required without --check (the replayed session goes there)")
    if not folder.is_dir():
        why = "not a folder" if folder.exists() else "no such folder"
        raise ReplayError(f"{folder}: not a session folder ({why})")
    logged = load_session(folder)
    inputs = recorded_inputs(folder, logged.metadata)
    verify_files(inputs)

    def run_into(target: Path) -> tuple[Path, float, StateComparison | None]:
        start = time.perf_counter()
        result = simulate(
            SimulateOptions(
                scenario=inputs.scenario,
                seconds=inputs.seconds,
                out=target,
                seed=inputs.seed,
                character=inputs.character,
                utterances=inputs.utterances,
                behaviour=inputs.behaviour,
            )
        )
        wall = time.perf_counter() - start
        comparison = None
        if check:
            again = load_session(result.folder)
            comparison = compare_states(logged.all_events, again.all_events)
        return result.folder, wall, comparison

    if out is not None:
        made, wall, comparison = run_into(out)
        return ReplayOutcome(made, inputs.seconds, wall, comparison)
    with tempfile.TemporaryDirectory(prefix="woz-replay-") as tmp:
        _, wall, comparison = run_into(Path(tmp))
    return ReplayOutcome(None, inputs.seconds, wall, comparison)


def run(args: argparse.Namespace) -> int:
    """Run the command; return 0, or 1 with one line on stderr."""
    folder: Path = args.session
    try:
        outcome = replay(folder, check=args.check, out=args.out)
    except (WozError, OSError, ValueError) as exc:
        print(f"{_TOOL}: {' '.join(str(exc).split())}", file=sys.stderr)
        return 1
    if outcome.folder is not None:
        print(f"wrote {outcome.folder}")
    comparison = outcome.comparison
    if comparison is None:
        print(
            f"replayed {outcome.seconds:g} s in {outcome.wall_s:.1f} s "
            f"({outcome.speed:.1f}× real time)"
        )
        return 0
    print(
        f"replay: {comparison.states} states, max difference {comparison.max_difference:.3g}, "
        f"{comparison.divergences} divergence{'' if comparison.divergences == 1 else 's'}"
    )
    if comparison.first is not None:
        where = folder / "events.jsonl"
        print(
            f"{_TOOL}: {where}: first divergence at {comparison.first.describe()}",
            file=sys.stderr,
        )
        return 1
    return 0
