"""The clip panel: the character's clips with Play / Stop / Loop.

The panel holds no rules: it shows :class:`~woz_app.control.ClipPlayer`'s clip list and state
and passes the operator's choice to it; the player layers the clip over the behaviour (the
same Pose path the behaviours use) and logs a ``gesture`` event and ``clip_start`` /
``clip_stop`` / ``clip_loop`` / ``clip_end`` events while a session runs.
Double-clicking a clip (or Enter on it) plays it.
"""

from __future__ import annotations

from collections.abc import Callable

from PySide6.QtCore import Qt, Signal
from PySide6.QtWidgets import (
    QCheckBox,
    QHBoxLayout,
    QLabel,
    QListWidget,
    QListWidgetItem,
    QPushButton,
    QVBoxLayout,
    QWidget,
)

from woz_app.control import ClipPlayer
from woz_app.errors import WozError

__all__ = ["ClipPanel"]


class ClipPanel(QWidget):
    """A list of clips and the buttons that play them (see the module docstring)."""

    error_shown = Signal(str)

    def __init__(self, player: ClipPlayer, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self._player = player
        self.clip_list = QListWidget()
        for info in player.clips:
            item = QListWidgetItem(info.label)
            item.setData(Qt.ItemDataRole.UserRole, info.name)
            item.setToolTip(f"{info.name}: {info.duration_s:.2f} s")
            self.clip_list.addItem(item)
        self.play_button = QPushButton("Play")
        self.stop_button = QPushButton("Stop")
        self.loop_box = QCheckBox("Loop")
        self.state_label = QLabel()
        self.error_label = QLabel("")
        self.error_label.setWordWrap(True)
        self.error_label.setStyleSheet("color: #e06060;")
        if not player.clips:
            self.clip_list.addItem(QListWidgetItem("(this character has no clips)"))
            self.clip_list.setEnabled(False)

        buttons = QHBoxLayout()
        buttons.addWidget(self.play_button)
        buttons.addWidget(self.stop_button)
        buttons.addWidget(self.loop_box)
        layout = QVBoxLayout(self)
        layout.addWidget(self.clip_list, 1)
        layout.addLayout(buttons)
        layout.addWidget(self.state_label)
        layout.addWidget(self.error_label)

        self.play_button.clicked.connect(self.play_selected)
        self.stop_button.clicked.connect(self._on_stop)
        self.loop_box.toggled.connect(self._on_loop)
        self.clip_list.itemActivated.connect(lambda _item: self.play_selected())
        self.clip_list.currentItemChanged.connect(lambda *_: self.refresh())
        player.add_listener(self.refresh)
        self.refresh()

    @property
    def selected(self) -> str:
        """The chosen clip's name, or ``""``."""
        item = self.clip_list.currentItem()
        name = item.data(Qt.ItemDataRole.UserRole) if item is not None else None
        return name if isinstance(name, str) else ""

    def select(self, name: str) -> None:
        """Choose clip ``name`` in the list (no effect for an unknown name)."""
        for row in range(self.clip_list.count()):
            if self.clip_list.item(row).data(Qt.ItemDataRole.UserRole) == name:
                self.clip_list.setCurrentRow(row)
                return

    def play_selected(self) -> None:
        """Play the chosen clip; show the player's message if it refuses."""
        self._run(lambda: self._player.play(self.selected))

    def refresh(self) -> None:
        """Show the player's state (buttons, label)."""
        playing = self._player.playing
        self.play_button.setEnabled(bool(self.selected))
        self.stop_button.setEnabled(self._player.can_stop)
        if self.loop_box.isChecked() != self._player.loop:
            self.loop_box.setChecked(self._player.loop)
        if playing is None:
            self.state_label.setText("Behaviour only")
        else:
            self.state_label.setText(
                f"Playing {playing}" + (" (loop)" if self._player.loop else "")
            )

    def _on_stop(self) -> None:
        self._run(self._player.stop)

    def _on_loop(self, checked: bool) -> None:
        if checked != self._player.loop:
            self._run(lambda: self._player.set_loop(checked))

    def _run(self, action: Callable[[], object]) -> None:
        try:
            action()
        except WozError as exc:
            self.error_label.setText(str(exc))
            self.error_shown.emit(str(exc))
            return
        self.error_label.setText("")
        self.refresh()
