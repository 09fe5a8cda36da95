r"""Table cells and names for the session exports: TSV (BIDS) and CSV text, BIDS labels.

:func:`tsv_cell` writes a value as one BIDS TSV cell: ``n/a`` for a missing value (and an
empty text), numbers in Python's shortest round-trip form (``repr``: no digit lost; ``NaN``
as ``n/a``), ``true``/``false``, text escaped by :func:`escape_text` so that a cell never holds
a tab or a line break, lists and objects as compact JSON (escaped the same way).
:func:`csv_cell` is the same for a CSV cell, unescaped (the :mod:`csv` module quotes), with an
empty cell for a missing value.  :func:`bids_label` makes a participant ID a BIDS label;
:func:`column_name` and :func:`unique_name` make field names fit and distinct headers.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
import unicodedata
from typing import Final

from woz_app.session.events import JsonValue
from woz_app.session.tables import Cell

__all__ = ["bids_label", "column_name", "csv_cell", "escape_text", "tsv_cell", "unique_name"]

_ESCAPES: Final = {"\\": "\\\\", "\t": "\\t", "\n": "\\n", "\r": "\\r"}
_MAX_LABEL: Final = 64
_LATIN: Final = str.maketrans(
    {"Æ": "AE", "æ": "ae", "Ø": "O", "ø": "o", "ß": "ss", "Œ": "OE", "œ": "oe", "Ð": "D",
     "ð": "d", "Þ": "TH", "þ": "th", "Ł": "L", "ł": "l", "Đ": "D", "đ": "d", "ı": "i"}
)  # fmt: skip
"""Latin letters that Unicode does not decompose into a base letter and an accent."""


def escape_text(text: str) -> str:
    r"""Return ``text`` with ``\``, tab, CR, LF and other control/line-break characters escaped.

    >>> escape_text('a\tb\nc\\d\u2028')
    'a\\tb\\nc\\\\d\\u2028'
    """
    out: list[str] = []
    for char in text:
        if char in _ESCAPES:
            out.append(_ESCAPES[char])
        elif unicodedata.category(char) in ("Cc", "Zl", "Zp"):
            out.append(f"\\u{ord(char):04x}")
        else:
            out.append(char)
    return "".join(out)


def _number(value: float) -> str | None:
    """``repr`` of a finite float, ``None`` for NaN, ``inf``/``-inf`` for infinities."""
    if math.isnan(value):
        return None
    if math.isinf(value):
        return "inf" if value > 0 else "-inf"
    return repr(value)


def _json_text(value: JsonValue) -> str:
    return json.dumps(value, ensure_ascii=False, separators=(",", ":"), allow_nan=False)


def tsv_cell(value: Cell) -> str:
    r"""Return one BIDS TSV cell for ``value`` (see the module docstring).

    >>> [tsv_cell(v) for v in (None, True, 3, 0.1, "", "a\tb", [1, 2.5], float("nan"))]
    ['n/a', 'true', '3', '0.1', 'n/a', 'a\\tb', '[1,2.5]', 'n/a']
    """
    if value is None:
        return "n/a"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return _number(value) or "n/a"
    if isinstance(value, str):
        return escape_text(value) if value else "n/a"
    return escape_text(_json_text(value))


def csv_cell(value: Cell) -> str:
    r"""Return one CSV cell for ``value``: like :func:`tsv_cell`, unescaped, ``""`` if missing.

    >>> [csv_cell(v) for v in (None, False, 7, 1e-7, 'a,"b"', {"k": 1})]
    ['', 'false', '7', '1e-07', 'a,"b"', '{"k":1}']
    """
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return _number(value) or ""
    if isinstance(value, str):
        return value
    return _json_text(value)


def bids_label(participant: str) -> str:
    """Return ``participant`` as a BIDS label: ASCII letters and digits only.

    Accents are stripped (``ø`` → ``o``, ``ß`` → ``ss``), everything else is dropped and the
    label is cut to 64 characters.  A participant with no usable character (``"李雷"``,
    ``""``) gets ``x`` and the first 8 hex digits of the SHA-256 of its UTF-8 text, so
    different participants stay apart.

    >>> bids_label("P-07 ä"), bids_label("李雷")
    ('P07a', 'x3a47328a')
    """
    text = unicodedata.normalize("NFKD", participant.translate(_LATIN))
    text = text.encode("ascii", "ignore").decode()
    label = re.sub(r"[^A-Za-z0-9]", "", text)[:_MAX_LABEL]
    if label:
        return label
    return "x" + hashlib.sha256(participant.encode("utf-8", "surrogatepass")).hexdigest()[:8]


def column_name(name: str) -> str:
    """Return a field name fit for a column header: no tabs, line breaks or control characters."""
    cleaned = "".join("_" if unicodedata.category(c)[0] in "CZ" else c for c in name)
    return cleaned or "field"


def unique_name(name: str, taken: set[str]) -> str:
    """Return ``name``, or ``name_2``, ``name_3`` … if taken (case-insensitively); take it."""
    candidate, k = name, 2
    while candidate in taken or candidate.lower() in {t.lower() for t in taken}:
        candidate = f"{name}_{k}"
        k += 1
    taken.add(candidate)
    return candidate
