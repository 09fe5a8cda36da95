"""The desk's offer of the bundled character when the asked-for character cannot be loaded.

A study should not silently run with another character, nor with the grey stand-in figure
the wizard might not notice.  So when ``--character`` names a file that exists but fails to
load, the desk asks once, before it opens: show the bundled character instead, or go on with
the stand-in figure (the load error stays in the desk's messages either way).
"""

from __future__ import annotations

from PySide6.QtWidgets import QMessageBox, QWidget

__all__ = ["ask_for_bundled", "bundled_offer_box"]

USE_BUNDLED = "Show the bundled character"
KEEP_STAND_IN = "Keep the stand-in figure"


def bundled_offer_box(
    problem: str, bundled_name: str, parent: QWidget | None = None
) -> QMessageBox:
    """Return the (not yet shown) question box for ``problem`` (one line from the loader).

    Its default button shows the bundled character; Escape keeps the stand-in figure.
    """
    box = QMessageBox(parent)
    box.setIcon(QMessageBox.Icon.Warning)
    box.setWindowTitle("The character cannot be loaded")
    box.setText(f"The character cannot be loaded. Show the bundled character {bundled_name}?")
    box.setInformativeText(problem)
    use = box.addButton(f"{USE_BUNDLED} {bundled_name}", QMessageBox.ButtonRole.AcceptRole)
    keep = box.addButton(KEEP_STAND_IN, QMessageBox.ButtonRole.RejectRole)
    box.setDefaultButton(use)
    box.setEscapeButton(keep)
    return box


def ask_for_bundled(problem: str, bundled_name: str) -> bool:
    """Ask (modally) whether to show the bundled character; return ``True`` for yes."""
    box = bundled_offer_box(problem, bundled_name)
    box.exec()
    clicked = box.clickedButton()
    return clicked is not None and clicked.text().startswith(USE_BUNDLED)
