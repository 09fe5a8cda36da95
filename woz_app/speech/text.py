"""The text a synthesizer is given: one line of printable characters, bounded in length."""

from __future__ import annotations

from woz_app.speech.errors import SpeechError

__all__ = ["MAX_TEXT_CHARS", "clean_text"]

MAX_TEXT_CHARS = 10_000
"""The longest text synthesized in one call."""

_DROP = {'"': " ", "\\": " ", "\u2018": "'", "\u2019": "'", "\u201c": " ", "\u201d": " "}


def clean_text(text: str) -> str:
    r"""Return ``text`` as one line safe to quote in a synthesizer's command language.

    Control characters (newlines included), double quotes and backslashes become spaces;
    curly apostrophes become ``'``; runs of spaces become one.

    >>> clean_text('She said "hi"\nthen left.')
    'She said hi then left.'

    Raises
    ------
    SpeechError
        Nothing to say (only spaces or punctuation-free control characters), or more than
        :data:`MAX_TEXT_CHARS` characters.
    """
    if len(text) > MAX_TEXT_CHARS:
        raise SpeechError(f"the text has {len(text)} characters (at most {MAX_TEXT_CHARS})")
    out = "".join(
        _DROP.get(ch, " " if (not ch.isprintable() or ch.isspace()) else ch) for ch in text
    )
    cleaned = " ".join(out.split())
    if not any(ch.isalnum() for ch in cleaned):
        raise SpeechError("there is nothing to say (the text has no letters or digits)")
    return cleaned
