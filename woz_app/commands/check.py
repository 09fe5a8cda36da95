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
  ``behaviour.xml``.  A character folder is loaded as the desk loads it (``character.toml``
  validated: an unknown key is refused with a suggestion, ``unknown key 'behavior' (did you
  mean 'behaviour'?)``; then the model); the clip files its ``[clips]`` table names are
  loaded; and the behaviour file its ``behaviour`` key names (else a ``behaviour.xml`` beside
  it, with a note that the desk runs none) is checked with the character's clips, and every
  joint and morph the file names (``joint=``, ``morph=``, ``joints=``, ``morphs=``,
  ``head_joints=`` …) must exist on the character: one line per missing name,
  ``file:line <Element> attribute 'morph': the character has no morph or expression named
  'blinkk' (did you mean 'blink'?)``; the automatic behaviours the character cannot show for
  lack of bones or morphs (a quadruped running a humanoid behaviour) are named in ``note``
  lines (:func:`woz_app.behaviour.requirements.missing_for`), without failing the check.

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

__all__ = [
    "DIRECTORY_CHECKS",
    "CheckResult",
    "add_arguments",
    "check_behaviour",
    "missing_names",
    "run",
]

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


def _character(folder: Path) -> tuple[Any, Any, list[str]]:
    """Load the character in ``folder``; return it, clip loaders fitted to it and its problems.

    The problems are the ``[clips]`` files that fail to load, or (with ``None`` for the
    character and the unfitted loaders) the one line saying why the character cannot be loaded.
    """
    from woz_app.character.character_file import CHARACTER_FILE, load_character
    from woz_app.character.clip_files import character_clips_all
    from woz_app.control import behaviour_loaders

    toml = folder / CHARACTER_FILE
    try:
        character = load_character(folder)
        _, problems = character_clips_all(character)
    except (WozError, OSError, ValueError) as exc:
        return None, _clip_loaders(), [_one_line(exc, toml)]
    return (
        character,
        behaviour_loaders(character),
        [f"{toml}: [clips] {' '.join(p.split())}" for p in problems],
    )


def check_behaviour(
    path: Path, seed: int | None = None, loaders: Any = None, character: Any = None
) -> CheckResult:
    """Load the behaviour file ``path``; report ``OK …`` or its error.

    ``loaders``: the clip loaders to resolve ``src=`` with (default: every file type, unfitted).
    ``character``: when given, every joint and morph the file names must exist on it
    (:func:`missing_names`; one stderr line per missing name).
    """
    from woz_app.behaviour.automatic import DecisionLog
    from woz_app.behaviour.tags import behaviour_tags
    from woz_app.motion import load_behaviour

    tags = list(behaviour_tags(DecisionLog()))
    try:
        behaviour = load_behaviour(
            path,
            seed,
            loaders=_clip_loaders() if loaders is None else loaders,
            tags=tags,
        )
        missing = [] if character is None else missing_names(path, character, tags)
    except (WozError, OSError, ValueError) as exc:  # BehaviourError names file and line
        return 1, [], [_one_line(exc, path)]
    if missing:
        return 1, [], missing
    inputs = ", ".join(sorted(behaviour.inputs)) or "none"
    count = len(behaviour.definitions)
    noun = "definition" if count == 1 else "definitions"
    lines = [f"OK {path}: {count} {noun}, inputs: {inputs}"]
    if character is not None:  # behaviours the character cannot show: said, not refused
        from woz_app.behaviour.requirements import missing_for

        lines.extend(f"note {path}: {line}" for line in missing_for(behaviour, character))
    if behaviour.unused:
        names = ", ".join(sorted(behaviour.unused))
        lines.append(f"note {path}: defined but not used by main: {names}")
    return 0, lines, []


def missing_names(path: Path, character: Any, tags: Any) -> list[str]:
    """Return one line per joint or morph the behaviour file names that ``character`` lacks.

    Only names written in the file count (an element's defaults are not checked).  A joint
    exists when the character's skeleton drives it (a humanoid bone of its map, or a node of
    that name); a morph when it is one of ``character.morph_names`` (expressions and morph
    targets).  Each line is a :class:`~woz_app.motion.BehaviourError` message naming the file,
    line, element and attribute, with the closest name of the character as a suggestion.
    """
    import difflib

    from woz_app.limits import current_limits
    from woz_app.motion import BehaviourError
    from woz_app.motion.xmlfile.document import validate
    from woz_app.motion.xmlfile.tags import SPECS
    from woz_app.motion.xmlfile.tree import parse_xml
    from woz_app.safe_files import read_bytes

    limits = current_limits()
    specs = {**SPECS, **{spec.tag: spec for spec in tags}}
    data = read_bytes(path, "max_text_mb", what="behaviour file", limits=limits)
    doc = validate(parse_xml(data, str(path), limits=limits), specs, str(path), limits=limits)
    skeleton = character.skeleton
    bones = sorted(skeleton.humanoid)
    morphs = list(character.morph_names)
    lines: list[str] = []
    seen: set[int] = set()
    stack = list(reversed(doc.definitions.values()))
    while stack:
        node = stack.pop()
        if id(node) in seen:
            continue
        seen.add(id(node))
        stack.extend(reversed(node.children))
        stack.extend(reversed(node.signals.values()))
        for attr in node.spec.attrs:
            if not attr.channels or attr.name not in node.values:
                continue
            value = node.values[attr.name]
            for name in (value,) if isinstance(value, str) else tuple(value):
                if attr.channels == "joints":
                    if skeleton.node(name) is not None:
                        continue
                    what, known = "joint (humanoid bone)", bones
                elif name in morphs:
                    continue
                else:
                    what, known = "morph or expression", morphs
                close = difflib.get_close_matches(name, known, n=1)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                error = BehaviourError(
                    f"the character has no {what} named {name[:80]!r}{hint}",
                    file=str(path),
                    line=node.line,
                    element=node.tag,
                    attribute=attr.name,
                )
                lines.append(" ".join(str(error).split()))
    return lines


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
    from woz_app.character.character_file import CHARACTER_FILE

    character, loaders, problems = _character(path)
    if character is None:
        return 1, [], problems
    lines: list[str] = []
    behaviour = character.settings.get("behaviour")
    if behaviour is None:
        behaviour = path / "behaviour.xml"
        if not behaviour.is_file():
            return (1 if problems else 0), [], problems
        lines.append(
            f"note {path / CHARACTER_FILE}: no behaviour key, so the desk runs no behaviour "
            f"for this character; {behaviour.name} beside it is checked anyway"
        )
    status, out, err = check_behaviour(Path(behaviour), seed, loaders, character)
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
