"""The participant window: the character alone, full screen on a chosen screen."""

from __future__ import annotations

from collections.abc import Callable

from PySide6.QtCore import Qt, Signal
from PySide6.QtGui import QCloseEvent, QKeyEvent, QScreen
from PySide6.QtWidgets import QVBoxLayout, QWidget

from woz_app.gui.gl_view import CharacterView
from woz_app.render import OrbitCamera
from woz_app.render.framing import FigureHeights, Framing
from woz_app.render.scene import Drawable

__all__ = ["PARTICIPANT_CAMERA", "ParticipantWindow"]

PARTICIPANT_CAMERA = OrbitCamera(
    target=(0.0, 1.25, 0.0), yaw_deg=0.0, pitch_deg=4.0, distance_m=2.4, yfov_deg=38.0
)
"""Roughly what a seated participant 2.4 m away sees: the character from the knees up."""


class ParticipantWindow(QWidget):
    """A top-level window holding only a :class:`CharacterView` (no desk controls).

    ``camera``: the view's camera (the desk passes the character's conversational framing;
    default :data:`PARTICIPANT_CAMERA`).  ``figure``: when given, the camera follows the
    character in the conversational framing, straight from the front
    (:meth:`~woz_app.gui.gl_view.CharacterView.follow`).

    Escape leaves full screen; closing emits :attr:`closed`.
    """

    closed = Signal()

    def __init__(
        self,
        drawable_factory: Callable[[], Drawable],
        camera: OrbitCamera | None = None,
        *,
        figure: FigureHeights | None = None,
    ) -> None:
        super().__init__(None, Qt.WindowType.Window)
        self.setWindowTitle("woz-app — participant view")
        self.view = CharacterView(drawable_factory, camera or PARTICIPANT_CAMERA, interactive=False)
        if figure is not None:
            self.view.follow(figure, Framing.CONVERSATION, 0.0)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.addWidget(self.view)
        self.setStyleSheet("background: black;")
        self.setCursor(Qt.CursorShape.BlankCursor)

    def show_on(self, screen: QScreen | None, full_screen: bool = True) -> None:
        """Show the window on ``screen`` (default: the primary screen), full screen if asked."""
        if screen is not None:
            self.setScreen(screen)
            self.setGeometry(screen.geometry())
        if full_screen:
            self.showFullScreen()
        else:
            self.show()
        self.raise_()

    def keyPressEvent(self, event: QKeyEvent) -> None:
        """Escape toggles between full screen and a normal window."""
        if event.key() == Qt.Key.Key_Escape:
            if self.isFullScreen():
                self.showNormal()
            else:
                self.showFullScreen()
            return
        super().keyPressEvent(event)

    def closeEvent(self, event: QCloseEvent) -> None:
        """Emit :attr:`closed`."""
        self.closed.emit()
        super().closeEvent(event)
