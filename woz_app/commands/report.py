"""``woz-app report SESSION -o FILE.html [--force]`` (DESIGN §11, Contract).

Reads the session folder SESSION (``session.json``, ``events.jsonl``, a fallback log,
``tracker.tsv`` when there is one) and writes one static HTML page FILE
(:mod:`woz_app.report`): timeline, plots of distance and facing error, counts and rates.
The page embeds its figures and refers to nothing outside itself.  FILE is not overwritten
unless ``--force`` is given; it is written to a temporary file beside it and renamed into
place, so a failed run leaves nothing behind.  Prints ``wrote FILE`` and exits 0; a missing or
corrupt session folder, an existing FILE or a folder that cannot be written prints one line
``woz-app report: <file>: <problem>`` on stderr and exits 1.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

__all__ = ["add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register this command's arguments."""
    parser.add_argument("session", metavar="SESSION", help="a session folder")
    parser.add_argument(
        "-o", "--output", metavar="FILE.html", required=True, help="the report page to write"
    )
    parser.add_argument(
        "--force", action="store_true", help="overwrite FILE.html when it already exists"
    )


def _one_line(problem: BaseException | str) -> str:
    return " ".join(str(problem).split()) or type(problem).__name__


def _write(target: Path, text: str, *, force: bool) -> None:
    """Write ``text`` to ``target`` through a temporary file beside it."""
    if target.is_dir():
        raise IsADirectoryError(f"{target}: is a folder (give the report's file name)")
    if (target.exists() or target.is_symlink()) and not force:
        raise FileExistsError(f"{target}: already exists (give --force to overwrite it)")
    parent = target.parent
    if not parent.is_dir():
        raise FileNotFoundError(f"{parent}: no such folder for the report")
    handle, name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=parent)
    try:
        with os.fdopen(handle, "w", encoding="utf-8", newline="\n") as stream:
            stream.write(text)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(name, 0o666 & ~umask)  # mkstemp makes 0600; a report is an ordinary file
        os.replace(name, target)
    except BaseException:
        Path(name).unlink(missing_ok=True)
        raise


def run(args: argparse.Namespace) -> int:
    """Write the report page; return the exit status."""
    from woz_app.errors import WozError
    from woz_app.report import render_report
    from woz_app.session import load_session

    folder = Path(args.session)
    target = Path(args.output)
    try:
        if not folder.exists():
            raise FileNotFoundError(f"{folder}: no such session folder")
        if not folder.is_dir():
            raise NotADirectoryError(f"{folder}: not a folder (give a session folder)")
        if (target.exists() or target.is_symlink()) and not args.force:
            raise FileExistsError(f"{target}: already exists (give --force to overwrite it)")
        session = load_session(folder)
        tracker = session.stream_table("tracker") if "tracker" in session.streams else None
        page = render_report(session, tracker=tracker)
        _write(target, page, force=args.force)
    except (WozError, OSError) as exc:
        print(f"woz-app report: {_one_line(exc)}", file=sys.stderr)
        return 1
    print(f"wrote {target}")
    return 0
