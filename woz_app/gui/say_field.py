"""The Say field: the wizard types a sentence, presses Enter, the character speaks it.

The widget holds no rules: Enter (or the Say button) hands the text to
:meth:`woz_app.control.UtteranceController.say`, which logs it and sends it to the synthesizer
thread; the field is cleared when the controller took it, else the controller's message is
shown in red.  The status line says whether the voice is ready (and which it is) or why not.
Focusing the field starts the voice (``warm``), so typing hides its start-up; Ctrl+L focuses it
from anywhere in the desk.
"""

from __future__ import annotations

from collections.abc import Callable

from PySide6.QtCore import Qt, Signal
from PySide6.QtGui import QFocusEvent, QKeySequence, QShortcut
from PySide6.QtWidgets import QHBoxLayout, QLabel, QLineEdit, QPushButton, QVBoxLayout, QWidget

from woz_app.control import UtteranceController
from woz_app.errors import WozError

__all__ = ["FOCUS_KEY", "SayField"]

FOCUS_KEY = "Ctrl+L"
"""The key that puts the cursor into the Say field."""
MAX_CHARS = 1000
"""The longest sentence the field takes."""


class _Line(QLineEdit):
    """A line edit that reports when it gets the focus."""

    focused = Signal()

    def focusInEvent(self, event: QFocusEvent) -> None:
        super().focusInEvent(event)
        self.focused.emit()


class SayField(QWidget):
    """A text field with a Say button and the voice's status (see the module docstring).

    Parameters
    ----------
    controller
        Takes the text.
    now
        The animation clock (the press time is logged with it); ``None``: the log's own time.
    warm
        Starts the voice (called when the field first gets the focus).
    voice_name
        Returns the synthesizer's name once it is open.
    """

    error_shown = Signal(str)

    def __init__(
        self,
        controller: UtteranceController,
        now: Callable[[], float] | None = None,
        warm: Callable[[], None] | None = None,
        voice_name: Callable[[], str] | None = None,
        parent: QWidget | None = None,
    ) -> None:
        super().__init__(parent)
        self._controller = controller
        self._now = now
        self._warm = warm
        self._voice_name = voice_name
        self.text = _Line(placeholderText=f"Type a sentence to say, Enter speaks it ({FOCUS_KEY})")
        self.text.setMaxLength(MAX_CHARS)
        self.say_button = QPushButton("Say")
        self.say_button.setAutoDefault(False)
        self.status = QLabel("")
        self.status.setStyleSheet("color: #a0a0a0;")
        self.error_label = QLabel("")
        self.error_label.setWordWrap(True)
        self.error_label.setStyleSheet("color: #e06060;")
        row = QHBoxLayout()
        row.addWidget(self.text, 1)
        row.addWidget(self.say_button)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.addLayout(row)
        layout.addWidget(self.status)
        layout.addWidget(self.error_label)
        self.text.returnPressed.connect(self.say)
        self.text.focused.connect(self._on_focus)
        self.say_button.clicked.connect(self.say)
        focus = QShortcut(QKeySequence(FOCUS_KEY), self)
        focus.setContext(Qt.ShortcutContext.ApplicationShortcut)
        focus.activated.connect(self.text.setFocus)
        self.refresh()

    def say(self) -> None:
        """Speak what was typed; clear the field when the controller took it."""
        text = self.text.text()
        try:
            self._controller.say(text, self._now() if self._now is not None else None)
        except WozError as exc:
            self.error_label.setText(str(exc))
            self.error_shown.emit(str(exc))
            return
        self.error_label.setText("")
        self.text.clear()
        self.refresh()

    def refresh(self) -> None:
        """Show whether the voice can speak now (and enable the button)."""
        reason = self._controller.say_unavailable()
        self.say_button.setEnabled(not reason)
        self.say_button.setToolTip(f"Cannot speak: {reason}" if reason else "Speak it (Enter)")
        name = self._voice_name() if self._voice_name is not None else ""
        text = f"Voice: {reason}" if reason else f"Voice ready: {name or 'synthesizer'}"
        if self.status.text() != text:
            self.status.setText(text)

    def _on_focus(self) -> None:
        if self._warm is not None:
            self._warm()
        self.refresh()
