"""Errors of :mod:`woz_app.speech`."""

from __future__ import annotations

from woz_app.errors import WozError

__all__ = ["SpeechError", "SynthesizerUnavailableError"]


class SpeechError(WozError, RuntimeError):
    """Synthesis failed: the synthesizer stopped, timed out or rejected the text."""


class SynthesizerUnavailableError(SpeechError):
    """The synthesizer (program, library or voice) is not installed; the message says how."""
