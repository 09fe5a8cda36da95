"""The desk's docks for the living character: behaviours, floor plan, inputs, events.

:func:`build_living_docks` makes the four panels around a
:class:`~woz_app.gui.desk_living.DeskLiving` and returns them as :class:`LivingDock` entries
for :class:`~woz_app.gui.desk_window.DeskWindow` to dock:

* **Behaviours** (:class:`~woz_app.gui.behaviour_panel.BehaviourPanel`): on/off and the live
  parameters of each automatic behaviour;
* **Floor** (:class:`~woz_app.gui.topdown_view.TopDownView`): character and participant seen
  from above, the participant dragged with the mouse (the simulated tracker), with the
  "Participant speaks" switch (:data:`SPEAKS_KEY`) under it for desks without a microphone;
* **Inputs** (:class:`~woz_app.gui.input_panel.InputPanel`): each source's health, the
  microphone's level and detector state;
* **Events** (:class:`~woz_app.gui.event_panel.EventPanel`): a button per named event of the
  behaviour tree, with hotkeys that avoid the desk's and the utterances' keys.

The Floor goes on the right under the session panel; Behaviours, Inputs and Events are tabs
at the bottom.  The window refreshes every visible dock's ``refresh()`` about 15 times a
second.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

from PySide6.QtCore import Qt
from PySide6.QtGui import QKeySequence, QShortcut
from PySide6.QtWidgets import QCheckBox, QVBoxLayout, QWidget

from woz_app.gui.behaviour_panel import BehaviourPanel
from woz_app.gui.desk_living import DeskLiving
from woz_app.gui.event_panel import EventPanel
from woz_app.gui.input_panel import InputPanel
from woz_app.gui.topdown_view import TopDownView

__all__ = ["SPEAKS_KEY", "FloorPanel", "LivingDock", "build_living_docks"]

SPEAKS_KEY = "Ctrl+Space"
"""Toggles the simulated "participant speaks" switch."""


@dataclass(frozen=True, slots=True)
class LivingDock:
    """One dock: its title, widget and where it goes."""

    title: str
    widget: QWidget
    area: Qt.DockWidgetArea


class FloorPanel(QWidget):
    """The top-down view with the "Participant speaks" switch under it."""

    def __init__(self, living: DeskLiving, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.living = living
        self.view = TopDownView(living.runtime, on_drag=living.drag)
        self.speaks = QCheckBox(f"Participant speaks (simulated, {SPEAKS_KEY})")
        self.speaks.setToolTip(
            "Tells the character the participant is speaking, as the microphone's detector "
            "would (both count). Logged as participant_speaking."
        )
        self.speaks.toggled.connect(living.set_simulated_speaking)
        self.shortcut = QShortcut(QKeySequence(SPEAKS_KEY), self)
        self.shortcut.setContext(Qt.ShortcutContext.ApplicationShortcut)
        self.shortcut.activated.connect(self.speaks.toggle)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.addWidget(self.view, 1)
        layout.addWidget(self.speaks)
        self.error_shown = self.view.error_shown

    def refresh(self) -> None:
        """Move the figures to where the runtime says they are."""
        self.view.refresh()


def build_living_docks(
    living: DeskLiving, now: Callable[[], float], reserved: Mapping[str, str]
) -> list[LivingDock]:
    """Return the living character's docks (see the module docstring).

    ``reserved``: keys already taken (Qt portable text → what), which the event buttons'
    hotkeys avoid; the floor's :data:`SPEAKS_KEY` is added to them.
    """
    runtime = living.runtime
    right = Qt.DockWidgetArea.RightDockWidgetArea
    bottom = Qt.DockWidgetArea.BottomDockWidgetArea
    taken = {**reserved, SPEAKS_KEY: "participant speaks"}
    return [
        LivingDock("Floor", FloorPanel(living), right),
        LivingDock("Behaviours", BehaviourPanel(runtime, now, horizontal=True), bottom),
        LivingDock("Inputs", InputPanel(living.sources, living.last_reading), bottom),
        LivingDock("Events", EventPanel(runtime, taken, now), bottom),
    ]
