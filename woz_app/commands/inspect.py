"""``woz-app inspect FILE|DIR [--json] [--clip NAME --time T]`` (DESIGN §4, Contract).

Prints ``{"joints", "humanoid", "morphs", "clips", "vertices", "bounds"}`` as one JSON object
(``--json``) or a readable summary.  FILE is a model (``.glb``, ``.gltf``, ``.vrm``, ``.vrma``),
a ``character.toml`` or a ``.bvh`` clip (no mesh: ``vertices`` 0, ``bounds`` null); DIR is a
character folder (a ``character.toml`` whose ``model`` is a motion file is refused, as are its
unknown keys: :func:`woz_app.character.character_file.read_character_file`).  See
:mod:`woz_app.character.summary` for the meaning of each field.  Errors go to stderr as one line
with exit status 1, never as a traceback; the character's warnings (survivable problems, e.g. a
viseme mapped to a morph the model lacks) go to stderr as ``woz-app inspect: warning: …`` lines.
``--json`` output is always valid JSON (no ``NaN``).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

__all__ = ["add_arguments", "check_time", "run", "summary_for", "view_warnings"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register this command's arguments."""
    parser.add_argument("path", metavar="FILE|DIR", help="model file, BVH file or character dir")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--clip", metavar="NAME", help="bounds at this clip of the file")
    parser.add_argument(
        "--time", metavar="T", type=float, default=0.0, help="clip time in seconds (default 0)"
    )


def _bvh_summary(path: Path) -> dict[str, Any]:
    from woz_app.character import bvh
    from woz_app.character.humanoid import guess_humanoid

    clip = bvh.load_bvh(path)
    names = list(clip.names)
    return {
        "joints": names,
        "humanoid": guess_humanoid(names, list(clip.parents)),
        "morphs": [],
        "clips": {path.stem: float(clip.duration)},
        "vertices": 0,
        "bounds": None,
    }


def summary_for(
    path: Path, clip: str | None, time: float, warnings: list[str] | None = None
) -> dict[str, Any]:
    """Return the inspect summary for a path (raises ``WozError`` subclasses on bad input).

    The loaded character's warnings are appended to ``warnings`` when it is given.
    """
    from woz_app.character.character_file import load_character
    from woz_app.character.summary import summarise

    if path.suffix.lower() == ".bvh":
        return _bvh_summary(path)
    character = load_character(path)  # refuses a .clip.json (a .vrma loads as a skeleton)
    if warnings is not None:
        warnings.extend(character.warnings)
        warnings.extend(view_warnings(character))
    data = summarise(character, clip, time)
    if character.units is not None:  # the factor from the model's units to metres, and why
        data["units"] = character.units.as_json()
    data["humanoid_source"] = dict(character.humanoid_source)  # bone -> vrm | name | structure
    return data


def view_warnings(character: Any) -> list[str]:
    """Return a warning per default framing that shows nothing of the character at rest.

    The framings are computed from the character's measured bounds, so this catches models
    whose bounds are degenerate (not finite, or too large for the camera's range).
    """
    from woz_app.render.framing import (
        DESK_YAW_DEG,
        Framing,
        box_in_view,
        character_box,
        framing_camera,
        heights_of,
    )

    heights = heights_of(character)
    lines = []
    for framing in Framing:
        camera = framing_camera(heights, framing, yaw_deg=DESK_YAW_DEG)
        if not box_in_view(camera, character_box(heights), aspect=4.0 / 3.0):
            lines.append(
                f"nothing of the character is in view in the {framing.value} framing at rest "
                "(check its units and bounds above)"
            )
    return lines


def check_time(time: float) -> float:
    """Return ``time`` (seconds) checked: finite and at most ``max_duration_s`` in size.

    Raises
    ------
    InputLimitError
        ``NaN``, an infinity or a time beyond the limit.
    """
    from woz_app.errors import InputLimitError
    from woz_app.limits import Limits, current_limits

    limit = current_limits().max_duration_s
    if not math.isfinite(time):
        raise InputLimitError(f"--time {time}: the clip time must be a finite number of seconds")
    if abs(time) > limit:
        raise InputLimitError(
            f"--time {time:g}: more than the limit max_duration_s={limit:g}; "
            + Limits.how_to_raise("max_duration_s")
        )
    return time


def _one_line(message: object) -> str:
    """Return a message on one line (a file name or value with a newline stays one line)."""
    return " ".join(str(message).split())


def _print_readable(path: Path, data: dict[str, Any]) -> None:
    print(f"{path}")
    print(
        f"  joints   {len(data['joints'])}: {', '.join(data['joints'][:12])}"
        + (" …" if len(data["joints"]) > 12 else "")
    )
    print(f"  humanoid {len(data['humanoid'])} bones")
    for bone, joint in data["humanoid"].items():
        print(f"    {bone:<24} {joint}")
    print(f"  morphs   {len(data['morphs'])}: {', '.join(data['morphs'])}")
    print(
        "  clips    " + (", ".join(f"{k} ({v:.3f} s)" for k, v in data["clips"].items()) or "none")
    )
    print(f"  vertices {data['vertices']}")
    b = data["bounds"]
    if b is None:
        print("  bounds   none")
    else:
        size = [hi - lo for lo, hi in zip(b[0], b[1], strict=True)]
        print(
            "  bounds   min "
            + " ".join(f"{x:.4f}" for x in b[0])
            + "  max "
            + " ".join(f"{x:.4f}" for x in b[1])
            + "  size "
            + " ".join(f"{x:.4f}" for x in size)
        )


def run(args: argparse.Namespace) -> int:
    """Print the summary; return the exit status."""
    from woz_app.errors import WozError

    path = Path(args.path)
    warnings: list[str] = []
    try:
        time = check_time(float(args.time))
        if not path.exists():
            raise FileNotFoundError(f"{path}: no such file or directory")
        data = summary_for(path, args.clip, time, warnings)
    except (WozError, OSError) as exc:
        print(f"woz-app inspect: {_one_line(exc)}", file=sys.stderr)
        return 1
    try:
        text = json.dumps(data, allow_nan=False) if args.json else None
    except ValueError:  # NaN/Infinity: validation is meant to make this impossible
        print(f"woz-app inspect: {path}: the summary holds a non-finite number", file=sys.stderr)
        return 1
    for warning in warnings:
        print(f"woz-app inspect: warning: {_one_line(warning)}", file=sys.stderr)
    try:
        if text is not None:
            print(text)
        else:
            _print_readable(path, data)
        sys.stdout.flush()
    except BrokenPipeError:  # `woz-app inspect … | head`: the reader left; stay quiet
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    return 0
