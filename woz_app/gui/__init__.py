"""The PySide6 desk: windows, panels, the GL character view and the frame loop.

Nothing else in woz_app imports Qt (except ``woz_app.app``).  Widgets take the controller or
model they show and hold no rules (house style rule 28); the logic lives in
:mod:`woz_app.control`.  Before the ``QApplication`` exists, call
:func:`woz_app.render.ensure_gl_platform` (``qt=True``) and
:func:`~woz_app.gui.surface.install_default_surface_format`; :mod:`woz_app.app` does both.
"""

from __future__ import annotations
