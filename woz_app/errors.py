"""The root of woz_app's error hierarchy.

Every error the program raises on purpose derives from :class:`WozError`, and each package
subclasses it in its own ``errors.py`` together with the matching builtin (``ValueError`` for
bad input, ``OSError`` for files, ``RuntimeError`` for devices), so callers can catch either the
project's errors as a whole or the builtin kind they already expect.
"""

from __future__ import annotations

__all__ = ["WozError"]


class WozError(Exception):
    """Base class of every error woz_app raises deliberately."""
