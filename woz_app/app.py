"""The composition root: builds the desk's objects and wires them together.

Nothing else constructs long-lived objects.  Order matters for OpenGL: the GL platform is
chosen (:func:`~woz_app.render.ensure_gl_platform`) and the default surface format installed
before the ``QApplication`` exists and before anything imports ``OpenGL``.

::

    SessionClock (animation) ──now──▶ FrameLoop ──Pose──▶ CharacterView(s) ──▶ pyrender
    DeskController ◀── SessionPanel / DeskWindow        ▲ drawable per view (load_drawable)
        └── Session (own SessionClock) ── EventLogWriter thread ──▶ events.jsonl
"""

from __future__ import annotations

import logging
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING

from woz_app import __version__
from woz_app.control import DeskConfig, DeskController, Level, idle_motion
from woz_app.errors import WozError
from woz_app.render import ensure_gl_platform
from woz_app.session import SessionClock

if TYPE_CHECKING:
    from PySide6.QtWidgets import QApplication

    from woz_app.gui.desk_window import DeskWindow
    from woz_app.gui.frame_loop import FrameLoop
    from woz_app.render.scene import Drawable

__all__ = ["Desk", "DeskOptions", "build_desk", "git_revision", "prepare_qt", "run_desk"]

_log = logging.getLogger(__name__)

REPO_ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True, slots=True)
class DeskOptions:
    """How the desk is started (from ``woz-app desk`` options).

    Attributes
    ----------
    character
        Character file or folder; ``None`` = the bundled character (or the stand-in figure).
    sessions_dir
        Where session folders go (default ``./sessions``).
    rate_hz
        Frame-loop rate.
    participant_screen
        Open the participant window on this screen index at start (``None``: don't).
    seed
        Behaviour seed recorded in ``session.json``.
    """

    character: Path | None = None
    sessions_dir: Path = field(default_factory=lambda: Path("sessions"))
    rate_hz: float = 90.0
    participant_screen: int | None = None
    seed: int | None = None


@dataclass(slots=True)
class Desk:
    """The running desk's parts (for ``run_desk`` and the tests)."""

    app: QApplication
    window: DeskWindow
    controller: DeskController
    loop: FrameLoop
    animation_clock: SessionClock

    def close(self) -> None:
        """Close the window (which stops the loop and any session)."""
        self.window.close()


def git_revision(root: Path = REPO_ROOT) -> str | None:
    """Return the commit the program runs from (``-dirty`` if modified), or ``None``."""
    if not (root / ".git").exists():
        return None
    try:
        out = subprocess.run(
            ["git", "-C", str(root), "describe", "--always", "--dirty", "--abbrev=40"],
            capture_output=True,
            text=True,
            timeout=5,
            check=True,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() or None


def prepare_qt(argv: list[str] | None = None) -> QApplication:
    """Choose the GL platform, install the surface format and return the ``QApplication``."""
    ensure_gl_platform(qt=True)
    from PySide6.QtWidgets import QApplication

    from woz_app.gui.surface import install_default_surface_format

    existing = QApplication.instance()
    if isinstance(existing, QApplication):
        return existing
    install_default_surface_format()
    app = QApplication(argv if argv is not None else sys.argv[:1])
    app.setApplicationName("woz-app")
    app.setApplicationVersion(__version__)
    return app


def _drawable_factory(
    character: Path | None, report: Callable[[str], object]
) -> Callable[[], Drawable]:
    from woz_app.render.figure import PrimitiveFigure
    from woz_app.render.loading import load_drawable

    try:
        load_drawable(character)
    except (WozError, OSError) as exc:
        report(f"The character cannot be loaded ({exc}); showing the stand-in figure.")
        return PrimitiveFigure
    return lambda: load_drawable(character)


def build_desk(
    options: DeskOptions,
    *,
    wall_clock: Callable[[], datetime] = datetime.now,
    session_clock: SessionClock | None = None,
) -> Desk:
    """Build the desk (window not shown, loop not started).

    Parameters
    ----------
    options
        Start options.
    wall_clock
        Local time for session folder names.
    session_clock
        The clock sessions use (default: a fresh :class:`SessionClock`).
    """
    app = prepare_qt()
    from woz_app.gui.desk_window import DeskWindow
    from woz_app.gui.frame_loop import FrameLoop

    config = DeskConfig(
        sessions_dir=options.sessions_dir,
        app_version=__version__,
        git_revision=git_revision(),
        character=options.character,
        seed=options.seed,
    )
    controller = DeskController(config, session_clock or SessionClock(), wall_clock)
    factory = _drawable_factory(
        options.character, lambda text: controller.report(Level.ERROR, text, "character")
    )
    animation_clock = SessionClock()
    animation_clock.start()
    loop = FrameLoop(idle_motion(), animation_clock.now, controller, options.rate_hz)
    window = DeskWindow(controller, loop, factory)
    return Desk(app, window, controller, loop, animation_clock)


def run_desk(options: DeskOptions) -> int:
    """Start the desk and run the Qt event loop; return the exit status."""
    desk = build_desk(options)
    previous_hook = sys.excepthook

    def excepthook(kind: type[BaseException], exc: BaseException, tb: TracebackType | None) -> None:
        # The Qt excepthook (house style rule 15): an exception escaping a slot is shown and
        # logged; the session goes on.
        _log.error("uncaught exception", exc_info=(kind, exc, tb))
        desk.controller.report(Level.ERROR, f"{kind.__name__}: {exc}", "desk")

    sys.excepthook = excepthook
    try:
        desk.window.show()
        if options.participant_screen is not None:
            desk.window.open_participant_window(options.participant_screen)
        desk.loop.start()
        return int(desk.app.exec())
    finally:
        sys.excepthook = previous_hook
        desk.controller.shutdown()
