"""``woz-app report``: one static HTML page that shows a session (DESIGN §11).

:func:`~woz_app.report.page.render_report` turns a loaded session into the page: a header
with who and what, the counts and rates of :mod:`woz_app.session.measures`, a timeline and
plots of distance and facing error (:mod:`woz_app.report.figures`, matplotlib's Agg canvas,
embedded as base64 PNG), the operator's actions and the definitions used.  The page needs
no server and refers to nothing outside itself.
"""

from __future__ import annotations

from woz_app.report.page import render_report

__all__ = ["render_report"]
