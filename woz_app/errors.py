"""The root of woz_app's error hierarchy.

Every error the program raises on purpose derives from :class:`WozError`, and each package
subclasses it in its own ``errors.py`` together with the matching builtin (``ValueError`` for
bad input, ``OSError`` for files, ``RuntimeError`` for devices), so callers can catch either the
project's errors as a whole or the builtin kind they already expect.
"""

from __future__ import annotations

__all__ = ["InputFileError", "InputLimitError", "OutsideFolderError", "WozError"]


class WozError(Exception):
    """Base class of every error woz_app raises deliberately."""


class InputLimitError(WozError, ValueError):
    """An input is larger, deeper or more numerous than a resource limit allows.

    The message names the file, the limit (see :mod:`woz_app.limits`) and how to raise it.
    """


class InputFileError(WozError, OSError):
    """An input file cannot be read: missing, not a regular file, or not text in UTF-8.

    The message names the file and never quotes its content.
    """


class OutsideFolderError(InputFileError, PermissionError):
    """A file refers to another file outside its own folder (after resolving symlinks)."""
