"""Errors of the character package (loading, humanoid mapping, character files)."""

from __future__ import annotations

from woz_app.errors import WozError

__all__ = ["CharacterError", "CharacterFileError"]


class CharacterError(WozError, ValueError):
    """A character or model file is invalid or unsupported.

    The message names the file and says what is wrong (the field, the index, the extension).
    """


class CharacterFileError(CharacterError, OSError):
    """A character file or a file it refers to cannot be read (missing, unreadable)."""
