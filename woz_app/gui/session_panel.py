"""The session panel: participant, condition, operator, notes; Start/Stop; markers."""

from __future__ import annotations

from PySide6.QtCore import Qt, Signal
from PySide6.QtGui import QKeySequence, QShortcut
from PySide6.QtWidgets import (
    QFormLayout,
    QGroupBox,
    QHBoxLayout,
    QLabel,
    QLineEdit,
    QPlainTextEdit,
    QPushButton,
    QVBoxLayout,
    QWidget,
)

from woz_app.control import DeskController, DeskState, SessionForm
from woz_app.errors import WozError

__all__ = ["SessionPanel"]


class SessionPanel(QWidget):
    """Fields and buttons that drive the :class:`~woz_app.control.DeskController`.

    The panel holds no rules: it passes what was typed to the controller and shows the
    controller's answer (an error text in red under the buttons, or the new state).
    """

    error_shown = Signal(str)

    def __init__(self, controller: DeskController, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self._controller = controller
        self.participant = QLineEdit(placeholderText="e.g. P01")
        self.condition = QLineEdit(placeholderText="e.g. A")
        self.operator = QLineEdit()
        self.notes = QPlainTextEdit()
        self.notes.setMaximumHeight(70)
        self.start_button = QPushButton("Start session")
        self.stop_button = QPushButton("Stop session")
        self.state_label = QLabel("No session")
        self.error_label = QLabel("")
        self.error_label.setWordWrap(True)
        self.error_label.setStyleSheet("color: #e06060;")
        self.marker_text = QLineEdit(placeholderText="Note for the log (Enter)")
        self.marker_button = QPushButton("Marker")

        form = QFormLayout()
        form.addRow("Participant ID", self.participant)
        form.addRow("Condition", self.condition)
        form.addRow("Operator", self.operator)
        form.addRow("Notes", self.notes)
        buttons = QHBoxLayout()
        buttons.addWidget(self.start_button)
        buttons.addWidget(self.stop_button)
        session_box = QGroupBox("Session")
        session_layout = QVBoxLayout(session_box)
        session_layout.addLayout(form)
        session_layout.addLayout(buttons)
        session_layout.addWidget(self.state_label)
        session_layout.addWidget(self.error_label)
        marker_box = QGroupBox("Marker")
        marker_layout = QHBoxLayout(marker_box)
        marker_layout.addWidget(self.marker_text)
        marker_layout.addWidget(self.marker_button)
        layout = QVBoxLayout(self)
        layout.addWidget(session_box)
        layout.addWidget(marker_box)
        layout.addStretch(1)

        self.start_button.clicked.connect(self._on_start_clicked)
        self.stop_button.clicked.connect(self._on_stop_clicked)
        self.marker_button.clicked.connect(self._on_marker_clicked)
        self.marker_text.returnPressed.connect(self._on_marker_clicked)
        focus_marker = QShortcut(QKeySequence("Ctrl+M"), self)
        focus_marker.setContext(Qt.ShortcutContext.ApplicationShortcut)
        focus_marker.activated.connect(self.marker_text.setFocus)
        self.marker_button.setToolTip(
            "Log the note as a marker (Enter in the field; Ctrl+M to type)"
        )
        controller.add_state_listener(self._on_state_changed)
        self._on_state_changed(controller.state)

    def form(self) -> SessionForm:
        """Return what is typed in the fields."""
        return SessionForm(
            participant=self.participant.text(),
            condition=self.condition.text(),
            operator=self.operator.text(),
            notes=self.notes.toPlainText(),
        )

    def refresh_time(self) -> None:
        """Show the running session's elapsed time."""
        t = self._controller.session_time()
        session = self._controller.session
        if t is not None and session is not None:
            minutes, seconds = divmod(int(t), 60)
            self.state_label.setText(f"Running {minutes:02d}:{seconds:02d} · {session.folder.name}")

    def show_error(self, text: str) -> None:
        """Show ``text`` under the buttons (empty clears)."""
        self.error_label.setText(text)
        if text:
            self.error_shown.emit(text)

    # ------------------------------------------------------------------ slots
    def _on_start_clicked(self) -> None:
        try:
            self._controller.start_session(self.form())
        except (WozError, OSError) as exc:
            self.show_error(str(exc))
            return
        self.show_error("")

    def _on_stop_clicked(self) -> None:
        try:
            self._controller.stop_session()
        except (WozError, OSError) as exc:
            self.show_error(str(exc))

    def _on_marker_clicked(self) -> None:
        try:
            self._controller.add_marker(self.marker_text.text())
        except (WozError, OSError) as exc:
            self.show_error(str(exc))
            return
        self.marker_text.clear()

    def _on_state_changed(self, state: DeskState) -> None:
        running = state is DeskState.RUNNING
        self.start_button.setEnabled(not running)
        self.stop_button.setEnabled(running)
        self.marker_button.setEnabled(running)
        self.marker_text.setEnabled(running)
        for field in (self.participant, self.condition, self.operator):
            field.setReadOnly(running)
        self.notes.setReadOnly(running)
        if running:
            self.refresh_time()
        else:
            self.state_label.setText("No session")
