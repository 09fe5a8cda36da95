"""The messages panel: the desk's errors, warnings and notices, newest last."""

from __future__ import annotations

from PySide6.QtGui import QColor
from PySide6.QtWidgets import QListWidget, QListWidgetItem, QWidget

from woz_app.control import DeskMessage, Level

__all__ = ["MessagesPanel"]

_COLORS = {Level.INFO: "#b0b8c0", Level.WARNING: "#e0b050", Level.ERROR: "#f07070"}


class MessagesPanel(QListWidget):
    """A list of :class:`~woz_app.control.DeskMessage` (keeps the last 500)."""

    MAX_ITEMS = 500

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.setAlternatingRowColors(True)

    def add_message(self, message: DeskMessage) -> None:
        """Append a message and scroll to it."""
        when = "" if message.t is None else f"[{message.t:8.2f} s] "
        where = f"{message.where}: " if message.where else ""
        item = QListWidgetItem(f"{when}{message.level.value.upper()} {where}{message.text}")
        item.setForeground(QColor(_COLORS[message.level]))
        self.addItem(item)
        while self.count() > self.MAX_ITEMS:
            self.takeItem(0)
        self.scrollToBottom()
