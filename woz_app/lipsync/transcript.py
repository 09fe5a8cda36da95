"""Transcripts as words: how a ``--text`` is cut into the words a track lists.

>>> transcript_words("Hello, world! It's a well-known 42-year-old “test”.")
['Hello', 'world', "It's", 'a', 'well', 'known', '42', 'year', 'old', 'test']
>>> dictionary_key("It’s")
"it's"
"""

from __future__ import annotations

import re

__all__ = ["MAX_WORDS", "dictionary_key", "transcript_words"]

MAX_WORDS = 20_000
"""At most this many words in one transcript (a very long speech; more is refused)."""

_APOSTROPHES = str.maketrans({"’": "'", "‘": "'", "ʼ": "'", "`": "'"})
_WORD = re.compile(r"[^\W_]+(?:'[^\W_]+)*")


def transcript_words(text: str) -> list[str]:
    """Return the words of ``text`` as written: letters and digits, with inner apostrophes.

    Punctuation, hyphens, dashes and symbols separate words and are dropped.
    """
    return _WORD.findall(text.translate(_APOSTROPHES))


def dictionary_key(word: str) -> str:
    """Return the pronunciation-dictionary form of ``word``: lower case, plain apostrophes."""
    return word.translate(_APOSTROPHES).lower()
