"""The ``woz-app`` command.

``woz-app`` alone starts the desk; subcommands live in ``woz_app.commands.<name>``, each a module
with ``add_arguments(parser)`` and ``run(args) -> int``.  Command modules keep their heavy
imports inside ``run`` so that ``woz-app --help`` and ``woz-app check`` start quickly.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence

from woz_app import __version__
from woz_app.errors import InputLimitError
from woz_app.limits import Limits, use_limits

__all__ = ["main"]

COMMANDS: dict[str, str] = {
    "desk": "start the desk (the default when no command is given)",
    "render": "render one offscreen frame of a character to PNG",
    "inspect": "print a character's joints, morphs, clips and bounds as JSON",
    "check": "validate a behaviour, character or utterance library",
    "bench": "measure the engine, the renderer or audio/visual sync",
    "utterances": "build an utterance library: viseme tracks, and audio from text with --tts",
    "lipsync": "make a viseme track from speech audio",
    "simulate": "run the character headless from a scenario file into a session folder",
    "replay": "re-run a simulated session from its folder; --check compares character_state",
    "export": "write a session folder as BIDS events and physio files, or as CSV tables",
    "report": "write a session folder as one static HTML page: timeline, plots and rates",
}


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser with every subcommand registered."""
    parser = argparse.ArgumentParser(
        prog="woz-app",
        description="Wizard-of-Oz desk for experiments with an interactive virtual character.",
    )
    parser.add_argument("--version", action="version", version=f"woz-app {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, help_text in COMMANDS.items():
        module = importlib.import_module(f"woz_app.commands.{name}")
        command_parser = sub.add_parser(name, help=help_text, description=help_text)
        module.add_arguments(command_parser)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``woz-app`` with ``argv`` (default ``sys.argv[1:]``); return the exit status."""
    args_list = list(sys.argv[1:] if argv is None else argv)
    if not args_list or (
        args_list[0].startswith("-") and args_list[0] not in ("-h", "--help", "--version")
    ):
        args_list = ["desk", *args_list]
    parser = build_parser()
    args = parser.parse_args(args_list)
    module = importlib.import_module(f"woz_app.commands.{args.command}")
    try:
        limits = Limits.from_environ(os.environ)
    except InputLimitError as exc:
        print(f"woz-app {args.command}: {exc}", file=sys.stderr)
        return 1
    with use_limits(limits):  # every command and the desk read their inputs under these
        status: int = module.run(args)
    return status


if __name__ == "__main__":
    raise SystemExit(main())
