"""Offline tools of the repository, outside the ``woz_app`` wheel.

They run from the repository root (``python -m tools.<name>``) with the project's environment;
nothing in ``woz_app`` imports them (the tools import ``woz_app``, never the other way round).
"""
