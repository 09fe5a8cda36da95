"""GUI test setup: EGL for Qt and PyOpenGL and the GL surface format, before the QApplication.

pytest-qt creates the ``QApplication`` lazily (the ``qapp`` fixture); the default surface
format must be installed before that, so it is done when this conftest is imported.
"""

from __future__ import annotations

from datetime import datetime

import numpy as np
import pytest

from woz_app.render import ensure_gl_platform

ensure_gl_platform(qt=True)

from woz_app.gui.surface import install_default_surface_format  # noqa: E402

install_default_surface_format()

WHEN = datetime(2026, 12, 13, 15, 0, 0)


def qimage_array(image) -> np.ndarray:
    """Return a QImage as an ``(h, w, 3)`` uint8 array."""
    from PySide6.QtGui import QImage

    rgb = image.convertToFormat(QImage.Format.Format_RGB888)
    width, height, stride = rgb.width(), rgb.height(), rgb.bytesPerLine()
    data = np.frombuffer(rgb.constBits(), dtype=np.uint8, count=stride * height)
    return data.reshape(height, stride)[:, : width * 3].reshape(height, width, 3).copy()


@pytest.fixture
def make_desk(qtbot, tmp_path):
    """Build desks (window shown, loop running) and close them after the test."""
    from woz_app.app import DeskOptions, build_desk

    desks = []

    def make(**options):
        options.setdefault("sessions_dir", tmp_path / "sessions")
        desk = build_desk(DeskOptions(**options), wall_clock=lambda: WHEN)
        desks.append(desk)
        desk.window.resize(1000, 700)
        desk.window.show()
        qtbot.waitExposed(desk.window)
        desk.loop.start()
        return desk

    yield make
    for desk in desks:
        desk.close()
