"""The event panel: a button (and a hotkey) per named event of the behaviour tree.

The tree's Choice, FSM and MotionGraph events (the runtime's ``events``, sorted) become
buttons; a button or its hotkey calls the runtime's ``send``, which passes the event to the
motion and logs an ``event`` event.  The panel holds no rules: a refusal
(:class:`~woz_app.errors.WozError`, e.g. an event the tree no longer knows) is shown under the
buttons and sent as :attr:`EventPanel.error_shown`.

Hotkeys: the events take :data:`HOTKEYS` (``Shift+F1`` … ``Shift+F12``) in order, skipping
every key in ``reserved`` (the desk window's keys, the utterance panel's own keys and the
library's hotkeys, passed in by the window); events beyond the last free key get none, which
their tooltip says.  The keys work wherever the focus is in the application.  Tab reaches
every button; Space presses the focused one.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Protocol

from PySide6.QtCore import Qt, Signal
from PySide6.QtGui import QKeySequence, QShortcut
from PySide6.QtWidgets import QGridLayout, QLabel, QPushButton, QScrollArea, QVBoxLayout, QWidget

from woz_app.errors import WozError

__all__ = ["EMPTY_TEXT", "HOTKEYS", "EventPanel", "EventRuntime", "assign_hotkeys", "canonical_key"]

HOTKEYS: tuple[str, ...] = tuple(f"Shift+F{n}" for n in range(1, 13))
"""The keys events may take, in order."""
EMPTY_TEXT = "This behaviour has no named events"


class EventRuntime(Protocol):
    """The part of ``LivingCharacter`` the panel uses."""

    @property
    def events(self) -> Sequence[str]:
        """The named events the tree listens for, sorted."""

    def send(self, event: str, t: float | None = None) -> None:
        """Send (and log) ``event``; raises a ``WozError`` for a name the tree does not know."""


def canonical_key(key: str) -> str:
    """Return ``key`` as Qt's portable text (``"shift+f1"`` → ``"Shift+F1"``; ``""``: not a key)."""
    return QKeySequence(key).toString(QKeySequence.SequenceFormat.PortableText)


def assign_hotkeys(
    events: Sequence[str], reserved: Mapping[str, str] | Sequence[str] = ()
) -> dict[str, str]:
    """Return ``{event: key}``: :data:`HOTKEYS` in order, minus the ``reserved`` keys."""
    taken = {canonical_key(k) for k in reserved}
    free = iter(k for k in HOTKEYS if canonical_key(k) not in taken)
    keys: dict[str, str] = {}
    for event in events:
        key = next(free, None)
        if key is None:
            break
        keys[event] = key
    return keys


class EventPanel(QWidget):
    """Buttons and hotkeys that send the behaviour tree's named events (see the module).

    Parameters
    ----------
    runtime
        The living character (see :class:`EventRuntime`).
    reserved
        Keys already used on the desk (``{"Ctrl+Q": "Quit", "Shift+F2": "utterance hi"}``):
        events do not take them.
    now
        The desk clock, for the time an event is sent and logged (``None``: the runtime's
        choice, its latest frame).
    """

    error_shown = Signal(str)

    def __init__(
        self,
        runtime: EventRuntime,
        reserved: Mapping[str, str] | Sequence[str] = (),
        now: Callable[[], float] | None = None,
        parent: QWidget | None = None,
    ) -> None:
        super().__init__(parent)
        self._runtime = runtime
        self._now = now
        self.events: tuple[str, ...] = tuple(runtime.events)
        self.hotkeys = assign_hotkeys(self.events, reserved)
        """``{event: key}`` of the events that got a key."""
        self.buttons: dict[str, QPushButton] = {}
        self.shortcuts: dict[str, QShortcut] = {}

        area = QWidget()
        grid = QGridLayout(area)
        grid.setContentsMargins(0, 0, 0, 0)
        grid.setVerticalSpacing(2)
        if not self.events:
            grid.addWidget(QLabel(EMPTY_TEXT), 0, 0)
        for row, event in enumerate(self.events):
            key = self.hotkeys.get(event)
            button = QPushButton(f"{key}  {event}" if key else event)
            button.setObjectName(f"event_{event}")
            button.setAutoDefault(False)
            button.setToolTip(
                f"Send the event {event!r} to the behaviour tree"
                + (f" ({key})" if key else " (no hotkey left: all of Shift+F1…F12 are taken)")
            )
            button.clicked.connect(lambda _=False, e=event: self.send(e))
            grid.addWidget(button, row, 0)
            self.buttons[event] = button
            if key is not None:
                shortcut = QShortcut(QKeySequence(key), self)
                shortcut.setContext(Qt.ShortcutContext.ApplicationShortcut)
                shortcut.activated.connect(lambda e=event: self.send(e))
                self.shortcuts[event] = shortcut
        grid.setRowStretch(len(self.events) + 1, 1)
        scroll = QScrollArea()
        scroll.setWidgetResizable(True)
        scroll.setHorizontalScrollBarPolicy(Qt.ScrollBarPolicy.ScrollBarAlwaysOff)
        scroll.setWidget(area)
        self.sent_label = QLabel("")
        self.error_label = QLabel("")
        self.error_label.setWordWrap(True)
        self.error_label.setStyleSheet("color: #e06060;")
        layout = QVBoxLayout(self)
        layout.setContentsMargins(4, 4, 4, 4)
        layout.addWidget(scroll, 1)
        layout.addWidget(self.sent_label)
        layout.addWidget(self.error_label)

    @property
    def keys(self) -> dict[str, str]:
        """The keys this panel binds and what they do (for other panels' reserved keys)."""
        return {key: f"the event {event}" for event, key in self.hotkeys.items()}

    def send(self, event: str) -> None:
        """Send ``event`` (button or hotkey); show the runtime's refusal if it refuses."""
        t = self._now() if self._now is not None else None
        try:
            self._runtime.send(event, t)
        except WozError as exc:
            self.error_label.setText(str(exc))
            self.error_shown.emit(str(exc))
            return
        self.error_label.setText("")
        self.sent_label.setText(f"Sent {event}")
