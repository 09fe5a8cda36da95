"""Errors of the lip-sync package."""

from __future__ import annotations

from woz_app.errors import WozError

__all__ = [
    "AlignerUnavailableError",
    "EspeakUnavailableError",
    "LipsyncError",
    "TrackFileError",
]


class LipsyncError(WozError, ValueError):
    """Bad input to lip sync: audio that is not audio, a transcript that cannot be used."""


class TrackFileError(LipsyncError):
    """A viseme track or Rhubarb file is malformed; the message names the file and the place."""


class AlignerUnavailableError(WozError, RuntimeError):
    """pocketsphinx (the aligner and phone recognizer) cannot be loaded."""


class EspeakUnavailableError(WozError, RuntimeError):
    """The espeak-ng library or its voice data is missing."""
