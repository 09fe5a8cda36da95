"""GUI test setup: EGL for Qt and PyOpenGL and the GL surface format, before the QApplication.

pytest-qt creates the ``QApplication`` lazily (the ``qapp`` fixture); the default surface
format must be installed before that, so it is done when this conftest is imported.  Once the
application exists, :func:`qapp` chooses multisampling as the desk does
(:func:`woz_app.app.prepare_qt`): 4× with hardware OpenGL, off under software GL, where it
costs about half of every frame (Mesa llvmpipe shades each sample on the CPU).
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


@pytest.fixture(scope="session")
def qapp(qapp):
    """pytest-qt's ``QApplication``, with the views' multisampling chosen as the desk does.

    ``build_desk`` returns an existing ``QApplication`` as it is, so without this the GUI
    tests drew every frame with 4× multisampling under llvmpipe, which the desk itself never
    does there (``prepare_qt`` probes the renderer and turns it off).
    """
    from woz_app.gui.surface import is_software_renderer, probe_gl_renderer

    if is_software_renderer(probe_gl_renderer()):
        install_default_surface_format(0)
    return qapp


def qimage_array(image) -> np.ndarray:
    """Return a QImage as an ``(h, w, 3)`` uint8 array."""
    from PySide6.QtGui import QImage

    rgb = image.convertToFormat(QImage.Format.Format_RGB888)
    width, height, stride = rgb.width(), rgb.height(), rgb.bytesPerLine()
    data = np.frombuffer(rgb.constBits(), dtype=np.uint8, count=stride * height)
    return data.reshape(height, stride)[:, : width * 3].reshape(height, width, 3).copy()


def close_desks(desks: list) -> None:
    """Close ``desks`` and free them now: their windows, GL views, meshes and textures.

    ``Desk.close`` only closes (hides) the window; the window and its GL views would live on
    until Python's cycle collector and Qt's deferred deletion got round to them, and a GUI
    run of some hundred desks grew by gigabytes.  Deleting the windows (and the widgets in
    them) and collecting the cycles after each test keeps the memory of a run flat.
    """
    import gc

    from PySide6.QtCore import QCoreApplication, QEvent

    for desk in desks:
        desk.close()
    for desk in desks:
        desk.window.deleteLater()
    desks.clear()
    QCoreApplication.sendPostedEvents(None, QEvent.Type.DeferredDelete)
    gc.collect()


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
    close_desks(desks)


@pytest.fixture
def manual_desk(qtbot, tmp_path, request):
    """Build desks whose animation clock only moves when the test says so; close them after.

    ``make(**options)`` returns ``(desk, clock)``: the window shown at the test module's
    ``DESK_WINDOW_SIZE`` (default 1000 × 700) and the loop started, with the module's
    ``DESK_OPTIONS`` as defaults under ``options`` (sessions go to ``tmp_path / "sessions"``).
    """
    from woz_app.app import DeskOptions, build_desk
    from woz_app.session import ManualClock

    width, height = getattr(request.module, "DESK_WINDOW_SIZE", (1000, 700))
    defaults = getattr(request.module, "DESK_OPTIONS", {})
    desks = []

    def make(**options):
        options = {"sessions_dir": tmp_path / "sessions", **defaults, **options}
        clock = ManualClock()
        clock.start()
        desk = build_desk(DeskOptions(**options), wall_clock=lambda: WHEN, animation_clock=clock)
        desks.append(desk)
        desk.window.resize(width, height)
        desk.window.show()
        qtbot.waitExposed(desk.window)
        desk.loop.start()
        return desk, clock

    yield make
    close_desks(desks)
