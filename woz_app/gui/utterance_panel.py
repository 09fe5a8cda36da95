"""The utterance panel: the library's buttons by category, hotkeys, filter, queue, Stop, Say.

The panel holds no rules: a button (or its hotkey) calls
:meth:`woz_app.control.UtteranceController.trigger`, Stop and Escape call ``stop`` and
``panic``, and everything shown — which buttons may be pressed and why not, what is playing and
how far, what is queued — is read from the controller.  Every control works from the keyboard:

=================  ========================================================================
key                action
=================  ========================================================================
the library's      play that utterance (``F1``, ``Ctrl+1``, ``Shift+F2`` …; a key without
hotkeys            Ctrl/Alt/Meta is not taken from a text field that has the focus)
Escape             panic stop: silence at once, empty the queue, back to rest
Ctrl+.             Stop: fade the playing utterance out (50 ms) and empty the queue
Ctrl+K             switch between interrupt mode and queue mode
Ctrl+F             the filter field; type to narrow the buttons, Enter plays the first one
Ctrl+L             the Say field; type a sentence, Enter speaks it
Tab / Space        move between the buttons / press the focused one
=================  ========================================================================

A library hotkey that is one of the desk's own keys (:data:`PANEL_KEYS`, or those the window
passes as ``reserved``) is not bound; its button's tooltip says so.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

from PySide6.QtCore import Qt, QTimer, Signal
from PySide6.QtGui import QKeySequence, QShortcut
from PySide6.QtWidgets import (
    QCheckBox,
    QGridLayout,
    QGroupBox,
    QHBoxLayout,
    QLabel,
    QLineEdit,
    QListWidget,
    QProgressBar,
    QPushButton,
    QScrollArea,
    QVBoxLayout,
    QWidget,
)

from woz_app.control import PlayMode, UtteranceController, UtteranceCue
from woz_app.errors import WozError
from woz_app.gui.desk_utterances import DeskUtterances
from woz_app.gui.say_field import FOCUS_KEY as SAY_KEY
from woz_app.gui.say_field import SayField

__all__ = ["PANEL_KEYS", "UtterancePanel", "build_utterance_panel", "qt_key_sequence"]

PANIC_KEY = "Escape"
STOP_KEY = "Ctrl+."
MODE_KEY = "Ctrl+K"
FILTER_KEY = "Ctrl+F"
PANEL_KEYS: Mapping[str, str] = {
    PANIC_KEY: "panic stop",
    STOP_KEY: "Stop",
    MODE_KEY: "queue mode",
    FILTER_KEY: "the filter",
    SAY_KEY: "the Say field",
}
"""The panel's own keys and what they do."""

_QT_NAMES = {"PageUp": "PgUp", "PageDown": "PgDown", "Insert": "Ins", "Delete": "Del"}
_BUTTON_CHARS = 44
_REFRESH_MS = 40


def qt_key_sequence(hotkey: str) -> QKeySequence:
    """Return the Qt key sequence of a library hotkey (``"Ctrl+PageUp"``: ``Ctrl+PgUp``)."""
    parts = hotkey.split("+")
    parts[-1] = _QT_NAMES.get(parts[-1], parts[-1])
    return QKeySequence("+".join(parts))


def _canonical(key: str) -> str:
    return qt_key_sequence(key).toString(QKeySequence.SequenceFormat.PortableText)


def _elide(text: str, limit: int = _BUTTON_CHARS) -> str:
    return text if len(text) <= limit else text[: limit - 1].rstrip() + "…"


class UtterancePanel(QWidget):
    """The library's utterances as buttons, and the playback controls (see the module).

    Parameters
    ----------
    controller
        Plays the utterances and says what may be pressed.
    now
        The animation clock, for the press times in the log (``None``: the log's own time).
    reserved
        Keys of the desk window (``{"Ctrl+Q": "Quit"}``): hotkeys that clash are not bound.
    say_field
        The Say field to show at the top (``None``: none).
    """

    error_shown = Signal(str)

    def __init__(
        self,
        controller: UtteranceController,
        now: Callable[[], float] | None = None,
        *,
        reserved: Mapping[str, str] | None = None,
        say_field: SayField | None = None,
        parent: QWidget | None = None,
    ) -> None:
        super().__init__(parent)
        self._controller = controller
        self._now = now
        self.say_field = say_field
        self.buttons: dict[str, QPushButton] = {}
        self.shortcuts: dict[str, QShortcut] = {}
        self.unbound: dict[str, str] = {}
        self._groups: dict[str, QGroupBox] = {}

        self.filter = QLineEdit(placeholderText=f"Filter utterances ({FILTER_KEY}); Enter plays")
        self.filter.setClearButtonEnabled(True)
        self.queue_box = QCheckBox(f"Queue new utterances ({MODE_KEY})")
        self.queue_box.setToolTip(
            "Off: a new utterance interrupts the playing one. On: it waits its turn."
        )
        self.playing_label = QLabel("Nothing playing")
        self.progress = QProgressBar()
        self.progress.setRange(0, 1000)
        self.progress.setTextVisible(False)
        self.progress.setMaximumHeight(8)
        self.queue_list = QListWidget()
        self.queue_list.setMaximumHeight(70)
        self.queue_list.setFocusPolicy(Qt.FocusPolicy.NoFocus)
        self.stop_button = QPushButton(f"Stop ({STOP_KEY})")
        self.panic_button = QPushButton("Panic (Esc)")
        self.panic_button.setStyleSheet("color: #f07070; font-weight: bold;")
        self.error_label = QLabel("")
        self.error_label.setWordWrap(True)
        self.error_label.setStyleSheet("color: #e06060;")
        for button in (self.stop_button, self.panic_button):
            button.setAutoDefault(False)

        top = QHBoxLayout()
        top.addWidget(self.filter, 1)
        top.addWidget(self.queue_box)
        self._button_area = QWidget()
        self._button_layout = QVBoxLayout(self._button_area)
        self._button_layout.setContentsMargins(0, 0, 0, 0)
        scroll = QScrollArea()
        scroll.setWidgetResizable(True)
        scroll.setHorizontalScrollBarPolicy(Qt.ScrollBarPolicy.ScrollBarAlwaysOff)
        scroll.setWidget(self._button_area)
        controls = QHBoxLayout()
        controls.addWidget(self.stop_button)
        controls.addWidget(self.panic_button)
        layout = QVBoxLayout(self)
        if say_field is not None:
            layout.addWidget(say_field)
        layout.addLayout(top)
        layout.addWidget(scroll, 1)
        layout.addWidget(self.playing_label)
        layout.addWidget(self.progress)
        layout.addWidget(QLabel("Queue:"))
        layout.addWidget(self.queue_list)
        layout.addLayout(controls)
        layout.addWidget(self.error_label)

        taken = {_canonical(k): v for k, v in {**PANEL_KEYS, **(reserved or {})}.items()}
        self._build_buttons(taken)
        self._shortcut(PANIC_KEY, self.panic)
        self._shortcut(STOP_KEY, self.stop)
        self._shortcut(MODE_KEY, self.queue_box.toggle)
        self._shortcut(FILTER_KEY, self._focus_filter)
        self.stop_button.clicked.connect(self.stop)
        self.panic_button.clicked.connect(self.panic)
        self.queue_box.toggled.connect(self._on_queue_toggled)
        self.filter.textChanged.connect(self.apply_filter)
        self.filter.returnPressed.connect(self.play_first_match)
        controller.add_listener(self.refresh)
        self._timer = QTimer(self)
        self._timer.setInterval(_REFRESH_MS)
        self._timer.timeout.connect(self.refresh_progress)
        self._timer.start()
        self.refresh()

    # ------------------------------------------------------------------ building
    def _shortcut(self, key: str, slot: Callable[[], object]) -> QShortcut:
        shortcut = QShortcut(qt_key_sequence(key), self)
        shortcut.setContext(Qt.ShortcutContext.ApplicationShortcut)
        shortcut.activated.connect(slot)
        return shortcut

    def _build_buttons(self, taken: Mapping[str, str]) -> None:
        cues = self._controller.cues
        if not cues:
            self._button_layout.addWidget(
                QLabel("No utterance library is loaded (start the desk with --utterances DIR).")
            )
        grids: dict[str, QGridLayout] = {}
        for cue in cues:
            grid = grids.get(cue.category)
            if grid is None:
                box = QGroupBox(cue.category)
                grid = QGridLayout(box)
                grids[cue.category] = grid
                self._groups[cue.category] = box
                self._button_layout.addWidget(box)
            button = QPushButton(self._label(cue))
            button.setAutoDefault(False)
            button.setObjectName(f"utterance_{cue.id}")
            button.clicked.connect(lambda _=False, i=cue.id: self.trigger(i))
            n = grid.count()
            grid.addWidget(button, n, 0)  # one column: the dock stays narrow, nothing is cut
            self.buttons[cue.id] = button
            if cue.hotkey is not None:
                self._bind(cue, taken)
        self._button_layout.addStretch(1)

    def _bind(self, cue: UtteranceCue, taken: Mapping[str, str]) -> None:
        assert cue.hotkey is not None
        sequence = qt_key_sequence(cue.hotkey)
        key = sequence.toString(QKeySequence.SequenceFormat.PortableText)
        if not key:
            self.unbound[cue.id] = f"the hotkey {cue.hotkey} is not a key Qt knows"
        elif key in taken:
            self.unbound[cue.id] = f"the hotkey {cue.hotkey} is the desk's key for {taken[key]}"
        else:
            cue_id = cue.id
            self.shortcuts[cue_id] = self._shortcut(cue.hotkey, lambda: self.trigger(cue_id))

    @staticmethod
    def _label(cue: UtteranceCue) -> str:
        key = f"{cue.hotkey}  " if cue.hotkey else ""
        mark = "" if cue.enabled else "⚠ "
        return f"{mark}{key}{_elide(cue.text)}"

    # ------------------------------------------------------------------ commands
    def trigger(self, cue_id: str) -> None:
        """Play utterance ``cue_id`` (button or hotkey); show why not when it cannot."""
        self._run(lambda: self._controller.trigger(cue_id, self._time()))

    def stop(self) -> None:
        """Fade the playing utterance out and empty the queue."""
        self._run(lambda: self._controller.stop(self._time()))

    def panic(self) -> None:
        """Silence everything at once."""
        self._run(lambda: self._controller.panic(self._time()))

    def play_first_match(self) -> None:
        """Play the first button the filter shows that may be pressed (Enter in the filter)."""
        for cue_id, button in self.buttons.items():
            if not button.isHidden() and button.isEnabled():
                self.trigger(cue_id)
                return
        self._show_error(f"No utterance matches {self.filter.text()!r}.")

    def apply_filter(self, text: str | None = None) -> None:
        """Show only the buttons whose id, text, category or hotkey hold every typed word."""
        words = (self.filter.text() if text is None else text).casefold().split()
        shown: dict[str, bool] = {}
        for cue in self._controller.cues:
            haystack = " ".join((cue.id, cue.text, cue.category, cue.hotkey or "")).casefold()
            visible = all(w in haystack for w in words)
            self.buttons[cue.id].setHidden(not visible)
            shown[cue.category] = shown.get(cue.category, False) or visible
        for category, box in self._groups.items():
            box.setHidden(not shown.get(category, False))

    def _focus_filter(self) -> None:
        self.filter.setFocus()
        self.filter.selectAll()

    def _on_queue_toggled(self, checked: bool) -> None:
        self._controller.set_mode(PlayMode.QUEUE if checked else PlayMode.INTERRUPT)

    def _time(self) -> float | None:
        return self._now() if self._now is not None else None

    def _run(self, action: Callable[[], object]) -> None:
        try:
            action()
        except WozError as exc:
            self._show_error(str(exc))
            return
        self.error_label.setText("")

    def _show_error(self, text: str) -> None:
        self.error_label.setText(text)
        self.error_shown.emit(text)

    # ------------------------------------------------------------------ showing
    def refresh(self) -> None:
        """Show which buttons may be pressed (and why not), the queue and what plays."""
        ctl = self._controller
        for cue in ctl.cues:
            button = self.buttons[cue.id]
            reason = ctl.unavailable(cue.id)
            button.setEnabled(not reason)
            lines = [f"{cue.id}: {cue.text}"]
            if cue.hotkey:
                unbound = self.unbound.get(cue.id)
                lines.append(
                    f"Hotkey: {cue.hotkey}" + (f" (not bound: {unbound})" if unbound else "")
                )
            if reason:
                lines.append(f"Cannot play: {reason}")
            lines.extend(f"Note: {note}" for note in ctl.notes(cue.id))
            tip = "\n".join(lines)
            if button.toolTip() != tip:
                button.setToolTip(tip)
        mode = ctl.mode is PlayMode.QUEUE
        if self.queue_box.isChecked() != mode:
            self.queue_box.setChecked(mode)
        items = [
            f"{q.id}: {_elide(q.text, 60)}" + ("" if q.ready else "  (synthesizing…)")
            for q in ctl.queue
        ]
        if [self.queue_list.item(i).text() for i in range(self.queue_list.count())] != items:
            self.queue_list.clear()
            self.queue_list.addItems(items)
        self.refresh_progress()

    def refresh_progress(self) -> None:
        """Show what plays and how far (called on a timer)."""
        playing = self._controller.now_playing
        if playing is None:
            text, value = "Nothing playing", 0
        else:
            heard = playing.heard_s or 0.0
            text = (
                f"▶ {playing.id}: {_elide(playing.text, 50)}  "
                f"{heard:.1f} / {playing.duration_s:.1f} s"
            )
            value = round(1000 * playing.progress)
        if self.playing_label.text() != text:
            self.playing_label.setText(text)
        if self.progress.value() != value:
            self.progress.setValue(value)
        self.stop_button.setEnabled(playing is not None or bool(self._controller.queue))
        if self.say_field is not None:
            self.say_field.refresh()


def build_utterance_panel(
    utterances: DeskUtterances,
    now: Callable[[], float] | None,
    reserved: Mapping[str, str] | None = None,
) -> UtterancePanel:
    """Build the desk's utterance panel with its Say field."""
    speech = utterances.speech
    say = SayField(
        utterances.controller,
        now,
        warm=utterances.warm_voice,
        voice_name=(lambda: speech.name) if speech is not None else None,
    )
    return UtterancePanel(utterances.controller, now, reserved=reserved, say_field=say)
