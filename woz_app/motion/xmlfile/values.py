"""Parsers for attribute values of the behaviour language.

Each :class:`ValueKind` turns an attribute's text into a typed value or raises
:class:`ValueSyntaxError` with a message saying what was expected; the loader adds the file,
line, element and attribute.  Numbers accept ``uniform(a, b)`` and ``normal(mu, sigma)`` where the
attribute allows random values, and ``$name`` where it allows a signal.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Literal

from woz_app.motion.clip import Interpolation
from woz_app.motion.errors import ClipError

__all__ = [
    "BOOL",
    "FLOAT_LIST",
    "INTERPOLATION",
    "NAME",
    "NAMES",
    "NONNEG",
    "NUMBER",
    "POSITIVE",
    "POSITIVE_INT",
    "QUAT",
    "STRING",
    "VEC3",
    "Binding",
    "RandomValue",
    "ValueKind",
    "ValueSyntaxError",
    "enum_kind",
    "format_number",
    "parse_binding",
    "parse_random",
    "shown",
]


_SHOWN_MAX = 40
_MAX_INT = 1_000_000_000
"""Largest whole-number attribute (a loop count, a number of components)."""
_UNPRINTABLE = re.compile(r"[^\x20-\x7e\u00a0-\ud7ff\ue000-\ufffd]")


def shown(value: object) -> str:
    """Return ``value`` quoted for an error message: one line, at most 40 characters.

    Control and other unprintable characters become ``?``; a longer text is cut with ``…``.
    """
    text = _UNPRINTABLE.sub("?", str(value))
    if len(text) > _SHOWN_MAX:
        text = text[: _SHOWN_MAX - 1] + "…"
    return f"'{text}'"


class ValueSyntaxError(ValueError):
    """An attribute value does not parse; the message says what was expected."""


@dataclass(frozen=True)
class RandomValue:
    """A random number parameter: ``uniform(a, b)`` or ``normal(mu, sigma)``.

    Attributes
    ----------
    kind
        ``"uniform"`` (a ≤ x < b) or ``"normal"`` (mean ``a``, standard deviation ``b``).
    a, b
        The distribution's two parameters.
    """

    kind: Literal["uniform", "normal"]
    a: float
    b: float

    def __str__(self) -> str:
        return f"{self.kind}({format_number(self.a)}, {format_number(self.b)})"


@dataclass(frozen=True)
class Binding:
    """``$name``: the parameter follows the input or named signal ``name``."""

    name: str

    def __str__(self) -> str:
        return f"${self.name}"


@dataclass(frozen=True)
class ValueKind:
    """How one attribute's text is parsed.

    Attributes
    ----------
    type_name
        Short type for the documentation (``number``, ``bool``, ``names`` …).
    expected
        What a valid value looks like, for error messages and docs.
    parse
        Text → value; raises :class:`ValueSyntaxError`.
    """

    type_name: str
    expected: str
    parse: Callable[[str], Any]


_NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_.\-]*$")
_RANDOM_RE = re.compile(r"^\s*(uniform|normal)\s*\((.*)\)\s*$")


def format_number(x: float) -> str:
    """Shortest text that reads back as exactly ``x``."""
    if float(x).is_integer() and abs(x) < 1e15:
        return str(int(x))
    return repr(float(x))


def _number(text: str) -> float:
    try:
        value = float(text.strip())
    except ValueError:
        raise ValueSyntaxError(f"{shown(text)} is not a number") from None
    if not math.isfinite(value):
        raise ValueSyntaxError(f"{shown(text)} is not a finite number")
    return value


def _numbers(text: str) -> list[float]:
    parts = [p for p in re.split(r"[\s,;]+", text.strip()) if p]
    return [_number(p) for p in parts]


def parse_random(text: str) -> RandomValue | None:
    """Parse ``uniform(a, b)`` / ``normal(mu, sigma)``; ``None`` when ``text`` is neither.

    Raises :class:`ValueSyntaxError` for a malformed call (wrong count, b < a, sigma < 0).
    """
    m = _RANDOM_RE.match(text)
    if m is None:
        return None
    kind = m.group(1)
    args = [p.strip() for p in m.group(2).split(",")]
    if len(args) != 2 or not all(args):
        raise ValueSyntaxError(f"{shown(text)}: {kind}() takes two numbers, e.g. {kind}(2, 6)")
    a, b = (_number(x) for x in args)
    if kind == "uniform" and b < a:
        raise ValueSyntaxError(f"{shown(text)}: uniform(a, b) needs a <= b")
    if kind == "normal" and b < 0:
        raise ValueSyntaxError(f"{shown(text)}: normal(mu, sigma) needs sigma >= 0")
    return RandomValue("uniform" if kind == "uniform" else "normal", a, b)


def parse_binding(text: str) -> Binding | None:
    """Parse ``$name``; ``None`` when ``text`` does not start with ``$``."""
    stripped = text.strip()
    if not stripped.startswith("$"):
        return None
    name = stripped[1:]
    if not _NAME_RE.match(name):
        raise ValueSyntaxError(f"{shown(text)}: expected $ followed by an input or signal name")
    return Binding(name)


def _ranged(low: float | None, strict: bool, what: str) -> Callable[[str], float]:
    def parse(text: str) -> float:
        value = _number(text)
        if low is not None and (value <= low if strict else value < low):
            raise ValueSyntaxError(f"{shown(text)} must be {what}")
        return value

    return parse


def _positive_int(text: str) -> int:
    try:
        value = int(text.strip())
    except ValueError:
        raise ValueSyntaxError(f"{shown(text)} is not a whole number") from None
    if value < 1:
        raise ValueSyntaxError(f"{shown(text)} must be at least 1")
    if value > _MAX_INT:
        raise ValueSyntaxError(f"{shown(text)} must be at most {_MAX_INT}")
    return value


def _bool(text: str) -> bool:
    key = text.strip().lower()
    if key in ("true", "1"):
        return True
    if key in ("false", "0"):
        return False
    raise ValueSyntaxError(f"{shown(text)} is not a boolean")


def _name(text: str) -> str:
    if not _NAME_RE.match(text):
        raise ValueSyntaxError(f"{shown(text)} is not a valid name")
    return text


def _names(text: str) -> tuple[str, ...]:
    parts = tuple(p for p in re.split(r"[\s,]+", text.strip()) if p)
    for p in parts:
        _name(p)
    return parts


def _vector(n: int) -> Callable[[str], tuple[float, ...]]:
    def parse(text: str) -> tuple[float, ...]:
        values = _numbers(text)
        if len(values) != n:
            raise ValueSyntaxError(f"{shown(text)} has {len(values)} numbers, expected {n}")
        return tuple(values)

    return parse


def _float_list(text: str) -> tuple[float, ...]:
    values = _numbers(text)
    if not values:
        raise ValueSyntaxError("the list is empty")
    return tuple(values)


def _interpolation(text: str) -> Interpolation:
    try:
        return Interpolation.parse(text)
    except ClipError:
        raise ValueSyntaxError(f"unknown interpolation {shown(text)}") from None


def enum_kind(options: Sequence[str]) -> ValueKind:
    """Return the kind of a value that is one of ``options`` (any case; parsed to lower case)."""
    expected = " or ".join(options)

    def parse(text: str) -> str:
        key = text.strip().lower()
        if key not in options:
            raise ValueSyntaxError(f"{shown(text)} is not one of {', '.join(options)}")
        return key

    return ValueKind("choice", expected, parse)


NUMBER = ValueKind("number", "a number", _ranged(None, False, ""))
NONNEG = ValueKind("number ≥ 0", "a number >= 0", _ranged(0.0, False, ">= 0"))
POSITIVE = ValueKind("number > 0", "a number > 0", _ranged(0.0, True, "> 0"))
POSITIVE_INT = ValueKind("integer ≥ 1", "a whole number >= 1", _positive_int)
BOOL = ValueKind("bool", "true, false, 1 or 0", _bool)
STRING = ValueKind("text", "text", str)
NAME = ValueKind("name", "a name (letters, digits, _ . -; not starting with a digit)", _name)
NAMES = ValueKind("names", "names separated by spaces or commas", _names)
VEC3 = ValueKind("x y z", "three numbers 'x y z'", _vector(3))
QUAT = ValueKind("x y z w", "four numbers 'x y z w'", _vector(4))
FLOAT_LIST = ValueKind("numbers", "numbers separated by spaces or commas", _float_list)
INTERPOLATION = ValueKind("interpolation", "cubic, linear or step", _interpolation)
