"""``woz-app desk``: start the Wizard-of-Oz desk (also what ``woz-app`` alone does).

A ``--character`` that does not exist, or that is a motion file (BVH, woz clip JSON, VRMA), is
refused before Qt starts: one line ``woz-app desk: PATH: …`` on stderr and exit status 1.
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

__all__ = ["add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register this command's arguments."""
    parser.add_argument(
        "--character",
        type=Path,
        default=None,
        help="character file (.glb/.vrm) or folder (default: the bundled character)",
    )
    parser.add_argument(
        "--sessions-dir",
        type=Path,
        default=Path("sessions"),
        help="where session folders are written (default: ./sessions)",
    )
    parser.add_argument(
        "--utterances",
        type=Path,
        default=None,
        help="utterance library folder (default: utterances/demo when present)",
    )
    parser.add_argument("--rate", type=float, default=90.0, help="frame rate in Hz (default 90)")
    parser.add_argument(
        "--participant-screen",
        type=int,
        default=None,
        metavar="N",
        help="open the participant window full screen on screen N (0-based) at start",
    )
    parser.add_argument(
        "--msaa",
        type=int,
        default=None,
        metavar="N",
        help="multisampling of the views (0 = off; default: 4, off under software OpenGL)",
    )
    parser.add_argument(
        "--framing",
        choices=("conversation", "full"),
        default="conversation",
        help="initial camera: head and torso (default) or the whole body",
    )
    parser.add_argument(
        "--audio-device",
        default=None,
        metavar="NAME",
        help="audio output device (index or part of its name; default: the default device, "
        "or silence without one)",
    )
    parser.add_argument(
        "--tts",
        choices=("festival", "espeak", "off"),
        default=None,
        help="voice of the Say field (default: festival, else espeak-ng)",
    )
    parser.add_argument(
        "--tracker",
        default=None,
        metavar="SPEC",
        help="where the participant's head comes from: simulated (default: dragged in the "
        "Floor view), osc:[HOST:]PORT[/address], lsl:name=NAME, lsl:type=TYPE or "
        "replay:SESSION_DIR",
    )
    parser.add_argument(
        "--calibration",
        type=Path,
        default=None,
        metavar="FILE",
        help="the tracker's calibration (TOML: tracker frame to scene space; default identity)",
    )
    parser.add_argument(
        "--microphone",
        default=None,
        metavar="NAME",
        help="input device for the participant's speaking detector (index or part of its "
        "name, or off; default: the default input when there is one)",
    )
    parser.add_argument(
        "--record-mic",
        action="store_true",
        help="record the microphone to mic.wav in each session",
    )
    parser.add_argument(
        "--no-lsl",
        dest="lsl",
        action="store_false",
        help="do not publish the sessions' events and states on Lab Streaming Layer",
    )
    parser.add_argument("--seed", type=int, default=None, help="seed for the behaviours")
    parser.add_argument("-v", "--verbose", action="store_true", help="log debug messages")


def run(args: argparse.Namespace) -> int:
    """Start the desk; return its exit status (1 at once for a ``--character`` to refuse)."""
    if args.character is not None:
        from woz_app.character.character_file import check_character_path
        from woz_app.errors import WozError

        try:
            check_character_path(args.character)
        except (WozError, OSError) as exc:
            print(f"woz-app desk: {' '.join(str(exc).split())}", file=sys.stderr)
            return 1
    logging.basicConfig(
        level=logging.DEBUG if args.verbose else logging.INFO,
        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
    )
    from woz_app.app import DeskOptions, run_desk

    return run_desk(
        DeskOptions(
            character=args.character,
            sessions_dir=args.sessions_dir,
            rate_hz=args.rate,
            participant_screen=args.participant_screen,
            seed=args.seed,
            gl_samples=args.msaa,
            utterances=args.utterances,
            framing=args.framing,
            audio_device=_device(args.audio_device),
            tts=args.tts,
            tracker=args.tracker,
            calibration=args.calibration,
            microphone=args.microphone,
            record_mic=args.record_mic,
            lsl=args.lsl,
        )
    )


def _device(name: str | None) -> int | str | None:
    """Return a device index when ``name`` is a number, else the name (or ``None``)."""
    if name is not None and name.strip().isdigit():
        return int(name)
    return name
