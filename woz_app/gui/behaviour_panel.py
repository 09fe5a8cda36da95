"""The behaviour panel: each automatic behaviour's on/off switch and live parameters.

The panel holds no rules: it lists what the runtime's ``parameters()`` returns (one group per
behaviour, in the runtime's order), hands every edit to ``set_parameter`` (which checks the
range and logs a ``parameter`` event) and shows the value the runtime then holds.  When the
runtime refuses a value (:class:`~woz_app.behaviour.automatic.ParameterError`, or any other
:class:`~woz_app.errors.WozError`) the message is shown under the groups and sent as
:attr:`BehaviourPanel.error_shown`, and the control goes back to the runtime's value.

Keyboard: Tab moves through the switches and spin boxes in order, Space toggles a switch, the
arrow keys (Page Up/Down: ten steps) change a spin box at once, typed digits are sent on Enter
or when the box loses the focus.  :meth:`BehaviourPanel.refresh` re-reads every value (a
scenario, a script or another desk control may change them); a spin box being typed in is
left alone until its edit ends.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Protocol

from PySide6.QtCore import Qt, Signal
from PySide6.QtWidgets import (
    QAbstractSpinBox,
    QBoxLayout,
    QCheckBox,
    QDoubleSpinBox,
    QFormLayout,
    QGroupBox,
    QHBoxLayout,
    QLabel,
    QScrollArea,
    QVBoxLayout,
    QWidget,
)

from woz_app.behaviour.automatic import ENABLED, ParameterSpec
from woz_app.errors import WozError

__all__ = ["BehaviourPanel", "LiveParameterLike", "ParameterRuntime", "spin_decimals"]

_MAX_DECIMALS = 4


class LiveParameterLike(Protocol):
    """What the panel reads of one live parameter (the runtime's ``LiveParameter``)."""

    @property
    def name(self) -> str:
        """``<behaviour>.<parameter>``."""

    @property
    def behaviour(self) -> str:
        """The behaviour's name (the group it is shown in)."""

    @property
    def spec(self) -> ParameterSpec:
        """Range, step, units and the tooltip text."""

    @property
    def value(self) -> float:
        """The current value."""


class ParameterRuntime(Protocol):
    """The part of ``LivingCharacter`` the panel uses."""

    def parameters(self) -> Sequence[LiveParameterLike]:
        """Return every live parameter, behaviours in tree order."""

    def set_parameter(self, name: str, value: float, *, t: float | None = None) -> None:
        """Set (and log) a parameter; raise ``ParameterError`` when it is refused."""


def spin_decimals(spec: ParameterSpec) -> int:
    """Return how many decimals show ``spec``'s step, range and default exactly (0 … 4)."""
    needed = 0
    for number in (spec.step, spec.minimum, spec.maximum, spec.default):
        if not math.isfinite(number):
            continue
        text = f"{abs(number):.10f}".rstrip("0")
        needed = max(needed, len(text.split(".")[1]) if "." in text else 0)
    return min(needed, _MAX_DECIMALS)


def _label(name: str) -> str:
    return name.replace("_", " ")


class BehaviourPanel(QWidget):
    """One group per automatic behaviour: an on/off switch and a spin box per parameter.

    Parameters
    ----------
    runtime
        The living character (see :class:`ParameterRuntime`).
    now
        The desk clock, for the time an edit takes effect and is logged (``None``: the
        runtime's own choice, its latest frame).
    horizontal
        Lay the behaviours' groups side by side (for a wide, low dock) instead of one above
        the other.
    """

    error_shown = Signal(str)

    def __init__(
        self,
        runtime: ParameterRuntime,
        now: Callable[[], float] | None = None,
        parent: QWidget | None = None,
        *,
        horizontal: bool = False,
    ) -> None:
        super().__init__(parent)
        self._runtime = runtime
        self.horizontal = horizontal
        self._now = now
        self.switches: dict[str, QCheckBox] = {}
        """The ``<behaviour>.enabled`` check boxes by parameter name."""
        self.spins: dict[str, QDoubleSpinBox] = {}
        """The spin boxes of the other parameters by name."""
        self.groups: dict[str, QGroupBox] = {}
        self._editing: set[str] = set()
        self._names: tuple[str, ...] = ()

        self.error_label = QLabel("")
        self.error_label.setWordWrap(True)
        self.error_label.setStyleSheet("color: #e06060;")
        self._area = QWidget()
        self._area_layout: QBoxLayout = (
            QHBoxLayout(self._area) if horizontal else QVBoxLayout(self._area)
        )
        self._area_layout.setContentsMargins(0, 0, 0, 0)
        self._area_layout.setSpacing(4)
        scroll = QScrollArea()
        scroll.setWidgetResizable(True)
        if not horizontal:
            scroll.setHorizontalScrollBarPolicy(Qt.ScrollBarPolicy.ScrollBarAlwaysOff)
        scroll.setWidget(self._area)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(4, 4, 4, 4)
        layout.addWidget(scroll, 1)
        layout.addWidget(self.error_label)
        self.refresh()

    # ------------------------------------------------------------------ building
    def _rebuild(self, parameters: Sequence[LiveParameterLike]) -> None:
        while self._area_layout.count():
            item = self._area_layout.takeAt(0)
            widget = item.widget() if item is not None else None
            if widget is not None:
                widget.deleteLater()
        self.switches.clear()
        self.spins.clear()
        self.groups.clear()
        self._editing.clear()
        self._names = tuple(p.name for p in parameters)
        if not parameters:
            self._area_layout.addWidget(QLabel("This behaviour tree has no automatic behaviours."))
        forms: dict[str, QFormLayout] = {}
        for parameter in parameters:
            form = forms.get(parameter.behaviour)
            if form is None:
                box = QGroupBox(parameter.behaviour)
                box.setObjectName(f"behaviour_{parameter.behaviour}")
                form = QFormLayout(box)
                form.setContentsMargins(6, 4, 6, 4)
                form.setVerticalSpacing(2)
                forms[parameter.behaviour] = form
                self.groups[parameter.behaviour] = box
                if self.horizontal:
                    self._area_layout.addWidget(box, 0, Qt.AlignmentFlag.AlignTop)
                else:
                    self._area_layout.addWidget(box)
            if parameter.spec.name == ENABLED:
                form.insertRow(0, self._switch(parameter))
            else:
                spin = self._spin(parameter)
                label = QLabel(_label(parameter.spec.name))
                label.setBuddy(spin)
                label.setToolTip(spin.toolTip())
                form.addRow(label, spin)
        self._area_layout.addStretch(1)

    def _switch(self, parameter: LiveParameterLike) -> QCheckBox:
        name = parameter.name
        box = QCheckBox("On")
        box.setObjectName(f"param_{name}")
        box.setAccessibleName(name)
        box.setToolTip(f"{name}: {parameter.spec.doc}")
        box.toggled.connect(lambda checked, n=name: self._send(n, 1.0 if checked else 0.0))
        self.switches[name] = box
        return box

    def _spin(self, parameter: LiveParameterLike) -> QDoubleSpinBox:
        spec, name = parameter.spec, parameter.name
        spin = QDoubleSpinBox()
        spin.setObjectName(f"param_{name}")
        spin.setAccessibleName(name)
        spin.setDecimals(spin_decimals(spec))
        spin.setRange(spec.minimum, spec.maximum)
        spin.setSingleStep(spec.step)
        spin.setKeyboardTracking(False)  # typed digits are sent on Enter / focus out
        spin.setCorrectionMode(QAbstractSpinBox.CorrectionMode.CorrectToNearestValue)
        spin.setAlignment(Qt.AlignmentFlag.AlignRight)
        if spec.units:
            spin.setSuffix(f" {spec.units}")
        unit = f" {spec.units}" if spec.units else ""
        spin.setToolTip(
            f"{name}: {spec.doc}\n{spec.minimum:g} … {spec.maximum:g}{unit}, "
            f"default {spec.default:g}"
        )
        edit = spin.lineEdit()
        if edit is not None:
            edit.textEdited.connect(lambda _text, n=name: self._editing.add(n))
        spin.editingFinished.connect(lambda n=name: self._editing.discard(n))
        spin.valueChanged.connect(lambda value, n=name: self._send(n, value))
        self.spins[name] = spin
        return spin

    # ------------------------------------------------------------------ commands
    def set_value(self, name: str, value: float) -> bool:
        """Ask the runtime to set ``name`` to ``value``; return whether it accepted it."""
        return self._send(name, value)

    def _send(self, name: str, value: float) -> bool:
        self._editing.discard(name)
        t = self._now() if self._now is not None else None
        try:
            self._runtime.set_parameter(name, float(value), t=t)
        except WozError as exc:
            self._show_error(str(exc))
            self.refresh()
            return False
        self.error_label.setText("")
        self.refresh()
        return True

    def _show_error(self, text: str) -> None:
        self.error_label.setText(text)
        self.error_shown.emit(text)

    # ------------------------------------------------------------------ showing
    def refresh(self) -> None:
        """Show the runtime's current values (rebuilds the groups if the parameters changed)."""
        parameters = self._runtime.parameters()
        if tuple(p.name for p in parameters) != self._names or not self._area_layout.count():
            self._rebuild(parameters)
        for parameter in parameters:
            name = parameter.name
            switch = self.switches.get(name)
            if switch is not None:
                on = parameter.value >= 0.5
                if switch.isChecked() != on:
                    switch.blockSignals(True)
                    switch.setChecked(on)
                    switch.blockSignals(False)
                box = self.groups.get(parameter.behaviour)
                title = parameter.behaviour + ("" if on else " (off)")
                if box is not None and box.title() != title:
                    box.setTitle(title)
                continue
            spin = self.spins.get(name)
            if spin is None or name in self._editing:
                continue
            if spin.value() != round(parameter.value, spin.decimals()):
                spin.blockSignals(True)
                spin.setValue(parameter.value)
                spin.blockSignals(False)
