"""``woz-app bench engine|render|av [--json] …`` (DESIGN §10, Contract).

Each kind lives in ``woz_app.bench.<kind>``, a module with ``add_arguments(parser)`` and
``run(args) -> int``; every kind prints one JSON object as its last line of output (and a
readable table before it without ``--json``).  A kind whose module is not there yet prints
"not available yet" and exits with status 2.  These are measurements, not tests.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from types import ModuleType

__all__ = ["KINDS", "add_arguments", "run"]

KINDS: dict[str, str] = {
    "engine": "motion engine: the reference full-character behaviour sampled at 90 Hz",
    "render": "renderer: CPU deformation, GPU upload and whole frames",
    "av": "audio/visual sync: trigger-to-audio latency, A/V offset, lip-sync speed",
}


def _module(kind: str) -> ModuleType | None:
    try:
        return importlib.import_module(f"woz_app.bench.{kind}")
    except ModuleNotFoundError as exc:
        if exc.name == f"woz_app.bench.{kind}":
            return None
        raise


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register one sub-parser per benchmark kind (module arguments plus ``--json``)."""
    sub = parser.add_subparsers(dest="kind", metavar="KIND")
    sub.required = True
    for kind, help_text in KINDS.items():
        kind_parser = sub.add_parser(kind, help=help_text, description=help_text)
        kind_parser.add_argument(
            "--json", action="store_true", help="print only the JSON object (last line)"
        )
        module = _module(kind)
        if module is not None and hasattr(module, "add_arguments"):
            module.add_arguments(kind_parser)


def run(args: argparse.Namespace) -> int:
    """Run the chosen benchmark; 2 when that kind is not available yet."""
    kind = str(args.kind)
    module = _module(kind)
    if module is None or not hasattr(module, "run"):
        print(f"woz-app bench {kind}: not available yet", file=sys.stderr)
        return 2
    status: int = module.run(args)
    return status
