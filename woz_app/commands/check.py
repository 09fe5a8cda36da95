"""``woz-app check PATH…``: validate behaviour files, characters and utterance libraries.

For each PATH:

* a behaviour file (``*.xml``) is loaded with the clip loaders of ``woz_app.character`` (BVH,
  glTF/VRM, VRMA and woz clip JSON) and every definition built; it prints
  ``OK <file>: N definitions, inputs: a, b`` (then a ``note`` line naming definitions ``main``
  never uses, if any) or the :class:`~woz_app.motion.BehaviourError`
  message (``file:line <Element> attribute 'x': what was expected``);
* a clip file (``*.bvh``, ``*.clip.json``, ``*.vrma``) is loaded and converted as a
  ``<Keyframes src=…>`` would load it; it prints ``OK <file>: clip 'name', D s``;
* a directory is checked by the first matching entry of :data:`DIRECTORY_CHECKS`: a character
  folder (``character.toml``), an utterance library (``utterances.toml``) or a folder holding a
  ``behaviour.xml``.  Characters and utterance libraries are extension points: later work adds
  their own checks there; for now a character folder's ``behaviour.xml`` and the clip files
  its ``[clips]`` table names are checked.

The limits of :mod:`woz_app.limits` apply, raised by ``WOZ_APP_LIMITS``: a hostile file (a
``<Use>`` bomb, a BVH declaring 300 million frames, a ``src=`` outside the behaviour's folder)
is refused with one line naming the file, the place and the limit.

Errors go to stderr, one line per problem.  Exit status: 0 when everything is valid, 1 when
anything is invalid or unreadable, 2 when a path is of a kind that cannot be checked yet.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from woz_app.errors import WozError

__all__ = ["DIRECTORY_CHECKS", "CheckResult", "add_arguments", "check_behaviour", "run"]

CheckResult = tuple[int, list[str], list[str]]
"""``(status, stdout lines, stderr lines)`` of one check."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register this command's arguments."""
    parser.add_argument(
        "paths",
        metavar="PATH",
        nargs="+",
        type=Path,
        help="behaviour file (.xml), character folder or utterance library",
    )
    parser.add_argument(
        "--seed", type=int, default=None, help="seed to build random parameters with"
    )


def _clip_loaders() -> Any:
    from woz_app.motion import ClipLoaders

    try:
        from woz_app.character.clip_files import clip_loaders
    except ImportError:  # the character package is optional for behaviour checks
        return ClipLoaders()
    return ClipLoaders(clip_loaders())


def _character(folder: Path) -> tuple[Any, list[str]]:
    """Return clip loaders fitted to the character in ``folder`` and its ``[clips]`` problems.

    As the desk loads the behaviour and the clip list; the unfitted loaders and no problems
    when the character itself cannot be loaded (``character.toml`` is not checked yet).
    """
    try:
        from woz_app.character.character_file import load_character
        from woz_app.character.clip_files import character_clips_all
        from woz_app.control import behaviour_loaders
    except ImportError:
        return _clip_loaders(), []
    try:
        character = load_character(folder)
    except (WozError, OSError, ValueError):
        return _clip_loaders(), []
    _, problems = character_clips_all(character)
    toml = folder / "character.toml"
    return behaviour_loaders(character), [
        f"{toml}: [clips] {' '.join(p.split())}" for p in problems
    ]


def check_behaviour(path: Path, seed: int | None = None, loaders: Any = None) -> CheckResult:
    """Load the behaviour file ``path``; report ``OK …`` or its error.

    ``loaders``: the clip loaders to resolve ``src=`` with (default: every file type, unfitted).
    """
    from woz_app.behaviour.automatic import DecisionLog
    from woz_app.behaviour.tags import behaviour_tags
    from woz_app.motion import load_behaviour

    try:
        behaviour = load_behaviour(
            path,
            seed,
            loaders=_clip_loaders() if loaders is None else loaders,
            tags=behaviour_tags(DecisionLog()),
        )
    except (WozError, OSError, ValueError) as exc:  # BehaviourError names file and line
        return 1, [], [_one_line(exc, path)]
    inputs = ", ".join(sorted(behaviour.inputs)) or "none"
    count = len(behaviour.definitions)
    noun = "definition" if count == 1 else "definitions"
    lines = [f"OK {path}: {count} {noun}, inputs: {inputs}"]
    if behaviour.unused:
        names = ", ".join(sorted(behaviour.unused))
        lines.append(f"note {path}: defined but not used by main: {names}")
    return 0, lines, []


def _one_line(exc: BaseException, path: Path) -> str:
    """Return the error as one line starting with the file (WozError messages already do)."""
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if text.startswith(str(path)) else f"{path}: {text}"


def check_clip(path: Path) -> CheckResult:
    """Load the clip file ``path`` as ``<Keyframes src=…>`` would; report ``OK …`` or its error."""
    from woz_app.character.clip_files import load_clip

    try:
        clip = load_clip(path)
    except (WozError, OSError, ValueError) as exc:
        return 1, [], [_one_line(exc, path)]
    return 0, [f"OK {path}: clip '{clip.name}', {clip.length:g} s"], []


CLIP_SUFFIXES = (".bvh", ".clip.json", ".vrma")
"""File names ``woz-app check`` loads as clips."""


def _check_character(path: Path, seed: int | None) -> CheckResult:
    behaviour = path / "behaviour.xml"
    lines = [
        f"note {path}: character.toml itself is not checked yet (only its behaviour.xml "
        "and [clips])"
    ]
    loaders, problems = _character(path)
    if not behaviour.is_file():
        return (1 if problems else 0), lines, problems
    status, out, err = check_behaviour(behaviour, seed, loaders)
    return max(status, 1 if problems else 0), out + lines, problems + err


def _check_utterances(path: Path, seed: int | None) -> CheckResult:
    from woz_app.commands.check_library import check_library

    return check_library(path, seed)


def _check_folder_behaviour(path: Path, seed: int | None) -> CheckResult:
    return check_behaviour(path / "behaviour.xml", seed)


DIRECTORY_CHECKS: list[tuple[str, Callable[[Path, int | None], CheckResult]]] = [
    ("character.toml", _check_character),
    ("utterances.toml", _check_utterances),
    ("behaviour.xml", _check_folder_behaviour),
]
"""Marker file → check, tried in order for a directory (extension point for later issues)."""


def check_path(path: Path, seed: int | None = None) -> CheckResult:
    """Check one path (see the module docstring)."""
    if path.is_dir():
        for marker, check in DIRECTORY_CHECKS:
            if (path / marker).is_file():
                return check(path, seed)
        markers = ", ".join(m for m, _ in DIRECTORY_CHECKS)
        return 1, [], [f"{path}: nothing to check (expected a folder with one of {markers})"]
    if not path.exists():
        return 1, [], [f"{path}: no such file or directory"]
    if path.suffix.lower() == ".xml":
        return check_behaviour(path, seed)
    if path.name.lower().endswith(CLIP_SUFFIXES):
        return check_clip(path)
    return (
        2,
        [],
        [
            f"{path}: cannot check this kind of file yet (expected a behaviour .xml or a clip "
            f"{', '.join(CLIP_SUFFIXES)})"
        ],
    )


def run(args: argparse.Namespace) -> int:
    """Check every path; return the worst status (0 valid, 1 invalid, 2 unsupported).

    The limits of ``WOZ_APP_LIMITS`` apply (``woz_app.cli`` enters them).
    """
    statuses: list[int] = []
    for path in args.paths:
        status, out, err = check_path(Path(path), args.seed)
        for line in out:
            print(line)
        for line in err:
            print(line, file=sys.stderr)
        statuses.append(status)
    return 1 if 1 in statuses else max(statuses, default=0)
