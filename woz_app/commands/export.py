"""``woz-app export SESSION --bids DIR | --csv DIR`` (DESIGN §11, Contract).

Reads the session folder SESSION (``session.json``, ``events.jsonl``, a fallback log, the
stream files) and writes it into the new folder DIR as a BIDS dataset (``--bids``: the
events with onsets and durations from paired events, an ``events.json`` sidecar, the streams
as ``*_physio.tsv.gz``) or as tidy CSV tables (``--csv``); see
:mod:`woz_app.session.export` for the files and their format.  DIR must not exist or be an
empty folder outside SESSION: export never overwrites, and writes into a temporary folder
beside DIR that is renamed into place when complete.  Prints ``wrote DIR (N files)`` and
exits 0; a missing or corrupt session folder or an occupied DIR prints one line
``woz-app export: <file>: <problem>`` on stderr and exits 1.  Remarks on an incomplete
session (a log cut off by a crash) go to stderr as ``woz-app export: note: …`` and do not
fail the export.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

__all__ = ["add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register this command's arguments."""
    parser.add_argument("session", metavar="SESSION", help="a session folder")
    target = parser.add_mutually_exclusive_group(required=True)
    target.add_argument(
        "--bids", metavar="DIR", help="write a BIDS dataset (events.tsv, sidecars, physio)"
    )
    target.add_argument("--csv", metavar="DIR", help="write one CSV table per event type/stream")


def _one_line(problem: BaseException | str) -> str:
    return " ".join(str(problem).split()) or type(problem).__name__


def run(args: argparse.Namespace) -> int:
    """Export the session; return the exit status."""
    from woz_app.errors import WozError
    from woz_app.session import export_bids, export_csv, load_session

    folder = Path(args.session)
    try:
        if not folder.exists():
            raise FileNotFoundError(f"{folder}: no such session folder")
        if not folder.is_dir():
            raise NotADirectoryError(f"{folder}: not a folder (give a session folder)")
        session = load_session(folder)
        if args.bids is not None:
            result = export_bids(session, Path(args.bids))
        else:
            result = export_csv(session, Path(args.csv))
    except (WozError, OSError) as exc:
        print(f"woz-app export: {_one_line(exc)}", file=sys.stderr)
        return 1
    for note in result.notes:
        print(f"woz-app export: note: {_one_line(note)}", file=sys.stderr)
    print(f"wrote {result.folder} ({len(result.files)} files)")
    return 0
