"""Run ``woz-app render`` in the test process, the way ``python -m woz_app.cli`` runs it.

A child process per frame costs seconds of interpreter, import and EGL start-up and checks
nothing more than :func:`woz_app.cli.main` does here (``test_offscreen.py`` keeps one test
that runs the real command line in a child).  The GL platform is the test process's EGL,
fixed by tests/conftest.py before any module imports OpenGL.

Use it only where no other renderer is alive: the command's renderer, when it closes, ends
the EGL display (pyrender calls ``eglTerminate``), which breaks any other context on it — a
module-scoped ``OffscreenRenderer`` for one.  Modules that hold one run the command in a child.
"""

from __future__ import annotations

import pytest

from woz_app import cli


def woz_app(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str]:
    """Run ``woz-app ARGS`` here: its exit status (an argparse exit too) and its stderr."""
    capsys.readouterr()  # only this command's output
    try:
        status = cli.main(list(args))
    except SystemExit as exc:  # argparse refuses bad arguments with exit status 2
        status = exc.code if isinstance(exc.code, int) else 1
    return status, capsys.readouterr().err
