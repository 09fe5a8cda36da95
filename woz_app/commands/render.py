"""``woz-app render``: placeholder until its issue lands."""

from __future__ import annotations

import argparse

__all__ = ["add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register this command's arguments."""
    del parser


def run(args: argparse.Namespace) -> int:
    """Run the command; return the exit status."""
    del args
    print("woz-app render: not implemented yet")
    return 2
