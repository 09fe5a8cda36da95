"""The input panel: each input source's health and the microphone's level and detector state.

The panel holds no rules: it shows the :class:`~woz_app.control.input_samples.SourceHealth`
list and the latest :class:`~woz_app.control.input_samples.MicReading` it is handed, as they
are.  One row per source: its name, the accepted rate (Hz), the dropped total (the tooltip
breaks it down by reason) and a state — ``ok`` (green), ``stale`` (amber: no sample within
the source's timeout; the character falls back to idle behaviour), ``error`` (red: the
source's last failure, in the tooltip) or ``stopped`` (grey: its thread does not run).  Below,
the microphone: a level bar from −60 to 0 dBFS, whether the speaking detector says the
participant speaks, and its noise floor.  Call :meth:`InputPanel.refresh` a few times a
second (the rows are rebuilt only when the set of sources changes).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

from PySide6.QtWidgets import (
    QGridLayout,
    QGroupBox,
    QLabel,
    QProgressBar,
    QVBoxLayout,
    QWidget,
)

from woz_app.control.input_samples import MicReading, SourceHealth

__all__ = ["LEVEL_RANGE_DB", "InputPanel", "source_state"]

LEVEL_RANGE_DB = (-60, 0)
"""The level bar's range (dBFS); levels outside are shown at its ends."""

STATE_COLORS = {
    "ok": "#60c080",
    "stale": "#e0b050",
    "error": "#f07070",
    "stopped": "#8a9099",
}


def source_state(health: SourceHealth) -> str:
    """Return how a source is shown: ``error``, ``stopped``, ``stale`` or ``ok``."""
    if health.error is not None:
        return "error"
    if not health.running:
        return "stopped"
    return "stale" if health.stale else "ok"


def _health_tip(health: SourceHealth) -> str:
    lines = [f"{health.name} ({health.kind})", f"accepted: {health.accepted}"]
    if health.last_t is not None:
        lines.append(f"last sample at {health.last_t:.2f} s (desk clock)")
    if health.error is not None:
        lines.append(f"error: {health.error}")
    return "\n".join(lines)


def _dropped_tip(health: SourceHealth) -> str:
    if not health.dropped_total:
        return "No samples dropped"
    reasons = sorted(health.dropped.items(), key=lambda kv: (-kv[1], kv[0]))
    return "Dropped:\n" + "\n".join(f"{reason}: {n}" for reason, n in reasons if n)


def _db(value: float) -> str:
    """``-30``, ``0`` (never ``-0``), ``–`` for NaN or an infinity."""
    return str(round(value)) if math.isfinite(value) else "–"


def _set(label: QLabel, text: str, tip: str | None = None, style: str | None = None) -> None:
    if label.text() != text:
        label.setText(text)
    if tip is not None and label.toolTip() != tip:
        label.setToolTip(tip)
    if style is not None and label.styleSheet() != style:
        label.setStyleSheet(style)


class _Row:
    """The labels of one source's row."""

    def __init__(self, grid: QGridLayout, row: int) -> None:
        self.name = QLabel()
        self.rate = QLabel()
        self.dropped = QLabel()
        self.state = QLabel()
        for column, label in enumerate((self.name, self.rate, self.dropped, self.state)):
            grid.addWidget(label, row, column)

    def show(self, health: SourceHealth) -> None:
        state = source_state(health)
        tip = _health_tip(health)
        _set(self.name, health.name, tip)
        _set(self.rate, f"{health.rate_hz:.0f} Hz", tip)
        _set(self.dropped, f"{health.dropped_total}", _dropped_tip(health))
        _set(self.state, f"● {state}", tip, f"color: {STATE_COLORS[state]}; font-weight: bold;")


class InputPanel(QWidget):
    """Input health and the microphone (see the module docstring).

    Parameters
    ----------
    sources
        Returns every input source's health (``[]``: no inputs).
    microphone
        Returns the latest microphone reading (``None`` before any); ``None``: no
        microphone section.
    """

    def __init__(
        self,
        sources: Callable[[], Sequence[SourceHealth]],
        microphone: Callable[[], MicReading | None] | None = None,
        parent: QWidget | None = None,
    ) -> None:
        super().__init__(parent)
        self._sources = sources
        self._microphone = microphone
        self.rows: dict[str, _Row] = {}
        """The rows by source name, in the order the sources came."""
        self._names: tuple[str, ...] | None = None

        sources_box = QGroupBox("Inputs")
        self._grid_host = QWidget()
        self._grid = QGridLayout(self._grid_host)
        self._grid.setContentsMargins(0, 0, 0, 0)
        self._grid.setHorizontalSpacing(10)
        self._grid.setColumnStretch(0, 1)
        box_layout = QVBoxLayout(sources_box)
        box_layout.setContentsMargins(6, 4, 6, 4)
        box_layout.addWidget(self._grid_host)
        self.empty_label = QLabel("No input sources")

        self.level_bar = QProgressBar()
        self.level_bar.setRange(*LEVEL_RANGE_DB)
        self.level_bar.setMaximumHeight(16)
        self.level_bar.setToolTip(f"Microphone level, {LEVEL_RANGE_DB[0]} … 0 dBFS")
        self.speaking_label = QLabel()
        self.noise_label = QLabel()
        self.noise_label.setToolTip("The speaking detector's adaptive noise floor")
        self.mic_box = QGroupBox("Microphone")
        mic_layout = QVBoxLayout(self.mic_box)
        mic_layout.setContentsMargins(6, 4, 6, 4)
        mic_layout.addWidget(self.level_bar)
        mic_layout.addWidget(self.speaking_label)
        mic_layout.addWidget(self.noise_label)
        self.mic_box.setVisible(microphone is not None)

        layout = QVBoxLayout(self)
        layout.setContentsMargins(4, 4, 4, 4)
        layout.addWidget(sources_box)
        layout.addWidget(self.mic_box)
        layout.addStretch(1)
        self.refresh()

    # ------------------------------------------------------------------ showing
    def refresh(self) -> None:
        """Show the sources' health and the latest microphone reading."""
        healths = list(self._sources())
        names = tuple(h.name for h in healths)
        if names != self._names:
            self._rebuild(names)
        for health in healths:
            self.rows[health.name].show(health)
        if self._microphone is not None:
            self._show_microphone(self._microphone())

    def _rebuild(self, names: tuple[str, ...]) -> None:
        while self._grid.count():
            item = self._grid.takeAt(0)
            widget = item.widget() if item is not None else None
            if widget is not None and widget is not self.empty_label:
                widget.deleteLater()
        self.rows.clear()
        self._names = names
        if not names:
            self._grid.addWidget(self.empty_label, 0, 0, 1, 4)
            self.empty_label.show()
            return
        self.empty_label.hide()
        for column, title in enumerate(("Source", "Rate", "Dropped", "State")):
            header = QLabel(f"<b>{title}</b>")
            self._grid.addWidget(header, 0, column)
        for row, name in enumerate(dict.fromkeys(names), start=1):
            self.rows[name] = _Row(self._grid, row)

    def _show_microphone(self, reading: MicReading | None) -> None:
        low, high = LEVEL_RANGE_DB
        if reading is None:
            self.level_bar.setValue(low)
            self.level_bar.setFormat("no signal")
            self.level_bar.setEnabled(False)
            _set(self.speaking_label, "No microphone reading yet", style="")
            _set(self.noise_label, "")
            return
        self.level_bar.setEnabled(True)
        level = reading.level_db
        shown = round(min(high, max(low, level))) if math.isfinite(level) else low
        if self.level_bar.value() != shown:
            self.level_bar.setValue(shown)
        self.level_bar.setFormat(f"{_db(level)} dBFS")
        voice = " · voice" if reading.voice else ""
        if reading.speaking:
            _set(
                self.speaking_label,
                f"● speaking{voice}",
                style="color: #60c080; font-weight: bold;",
            )
        else:
            _set(self.speaking_label, f"○ silent{voice}", style="color: #b0b8c0;")
        _set(self.noise_label, f"noise floor {_db(reading.noise_floor_db)} dBFS")
