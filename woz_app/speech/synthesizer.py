"""Choosing a synthesizer: festival with the slt voice, else espeak-ng."""

from __future__ import annotations

from typing import Protocol

from woz_app.speech.errors import SynthesizerUnavailableError
from woz_app.speech.speech import Speech

__all__ = ["SYNTHESIZERS", "Synthesizer", "open_synthesizer"]

SYNTHESIZERS: tuple[str, ...] = ("festival", "espeak")
"""The names :func:`open_synthesizer` takes, in order of preference."""


class Synthesizer(Protocol):
    """Text in, :class:`~woz_app.speech.speech.Speech` out."""

    @property
    def name(self) -> str:
        """``"<synthesizer>:<voice>"``."""
        ...

    def synthesize(self, text: str) -> Speech:
        """Speak ``text`` (raises :class:`~woz_app.speech.errors.SpeechError`)."""
        ...

    def close(self) -> None:
        """Release the synthesizer (stop its process)."""
        ...


def open_synthesizer(kind: str | None = None, *, sample_rate_hz: int | None = None) -> Synthesizer:
    """Start a synthesizer: ``"festival"``, ``"espeak"``, or ``None`` for the first available.

    Parameters
    ----------
    sample_rate_hz
        Output rate for festival (espeak-ng always gives 22050 Hz).

    Raises
    ------
    SynthesizerUnavailableError
        The one asked for (or, with ``None``, every one) is not installed; the message says
        which Debian packages to install.
    ValueError
        ``kind`` is not one of :data:`SYNTHESIZERS`.
    """
    from woz_app.speech.espeak import EspeakSpeech
    from woz_app.speech.festival import Festival

    if kind not in (None, *SYNTHESIZERS):
        raise ValueError(f"unknown synthesizer {kind!r} (use {' or '.join(SYNTHESIZERS)})")
    if kind == "festival":
        return Festival(sample_rate_hz=sample_rate_hz)
    if kind == "espeak":
        return EspeakSpeech()
    reasons: list[str] = []
    try:
        return Festival(sample_rate_hz=sample_rate_hz)
    except SynthesizerUnavailableError as exc:
        reasons.append(str(exc))
    try:
        return EspeakSpeech()
    except SynthesizerUnavailableError as exc:
        reasons.append(str(exc))
    raise SynthesizerUnavailableError("no speech synthesizer: " + "; ".join(reasons))
