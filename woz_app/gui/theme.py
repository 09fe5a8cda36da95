"""The desk's look: Qt's Fusion style with a dark palette (easy on the eyes in a dim lab)."""

from __future__ import annotations

from PySide6.QtGui import QColor, QPalette
from PySide6.QtWidgets import QApplication

__all__ = ["apply_dark_theme"]


def apply_dark_theme(app: QApplication) -> None:
    """Use Fusion with a dark palette."""
    app.setStyle("Fusion")
    palette = QPalette()
    role = QPalette.ColorRole
    colors = {
        role.Window: "#2b2e33",
        role.WindowText: "#e6e6e6",
        role.Base: "#1f2226",
        role.AlternateBase: "#272a2f",
        role.ToolTipBase: "#2b2e33",
        role.ToolTipText: "#e6e6e6",
        role.Text: "#e6e6e6",
        role.Button: "#363a40",
        role.ButtonText: "#e6e6e6",
        role.BrightText: "#ff6060",
        role.Highlight: "#3d7ea6",
        role.HighlightedText: "#ffffff",
        role.PlaceholderText: "#8a9099",
    }
    for r, c in colors.items():
        palette.setColor(r, QColor(c))
    disabled = QPalette.ColorGroup.Disabled
    for r in (role.Text, role.ButtonText, role.WindowText):
        palette.setColor(disabled, r, QColor("#6d727a"))
    app.setPalette(palette)
