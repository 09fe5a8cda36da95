r"""Making an event safe to write: one line of UTF-8 JSON, checked before the log accepts it.

:func:`encode_event` is what :meth:`~woz_app.session.writer.EventLogWriter.write` calls on the
caller's thread, so the writer thread only ever gets bytes it can write: a bad event fails (or
is repaired) where it was made, never later on the writer thread.  The rules:

* **Lone surrogates** (a Python ``str`` can hold ``"\ud800"``, e.g. from a pasted note or an
  OSC string decoded with ``surrogateescape``) cannot be encoded as UTF-8.  A high surrogate
  followed by a low one is joined into the character they spell; every other surrogate becomes
  U+FFFD (the replacement character), in values and keys alike.  No error, no warning: the rest
  of the text is kept.
* **Non-finite numbers** (``nan``, ``inf``) are not JSON.  Each becomes ``null`` and
  :attr:`EncodedEvent.replaced` lists where (``root[0]``, ``value.x``), so the writer adds a
  ``warning`` event saying so.  (The event time ``t`` is checked by
  :class:`~woz_app.session.events.Event` itself and is always finite.)
* **Nesting** deeper than ``max_json_depth`` (the record itself is level 1), circular
  references and values JSON has no form for (bytes, sets, numpy arrays, objects) raise
  :class:`~woz_app.session.errors.SessionLogError`.
* **Size**: a line longer than ``max_event_line_kb`` (without its newline) raises
  :class:`~woz_app.session.errors.SessionLogError` naming the limit.

The same limits bound the reader (:mod:`woz_app.session.reader`), so every line the writer
accepts can be read back.

>>> from woz_app.session.events import marker, parameter
>>> encode_event(marker(1.0, "a\ud800b")).data
b'{"t": 1.0, "type": "marker", "source": "operator", "text": "a\xef\xbf\xbdb"}'
>>> encoded = encode_event(parameter(2.0, "root", [0.0, float("nan")]))
>>> encoded.data[-29:], encoded.replaced
(b'"root", "value": [0.0, null]}', ('value[1]',))
"""

from __future__ import annotations

import json
import json.encoder
import math
from collections.abc import Callable
from typing import Final, NamedTuple

from woz_app.errors import InputLimitError
from woz_app.limits import Limits, current_limits
from woz_app.safe_files import check_depth
from woz_app.session.errors import SessionLogError
from woz_app.session.events import Event, JsonValue

__all__ = ["EncodedEvent", "encode_event", "repair_surrogates"]

_MAX_PATHS: Final = 8
"""Paths of replaced numbers listed in :attr:`EncodedEvent.replaced` (the rest are counted)."""


def _default(value: object) -> object:
    raise TypeError(f"a {type(value).__name__} is not JSON")


def _make_dumps() -> Callable[[object], str]:
    """Return a JSON encoder: ``json.dumps`` spacing, non-ASCII kept, NaN refused.

    The C encoder is built once (``json.dumps`` with arguments builds one per call: 2 µs of
    the 6 µs an event costs); it has no cycle check, so a cycle ends in ``RecursionError``,
    which :func:`encode_event` turns into an error as for too deep nesting.
    """
    make = getattr(json.encoder, "c_make_encoder", None)
    if make is None:  # no C accelerator: the plain encoder
        return json.JSONEncoder(ensure_ascii=False, allow_nan=False, default=_default).encode
    iterencode = make(
        None, _default, json.encoder.encode_basestring, None, ": ", ", ", False, False, False
    )

    def dumps(value: object) -> str:
        return "".join(iterencode(value, 0))

    return dumps


_dumps: Final = _make_dumps()


class EncodedEvent(NamedTuple):
    """An event as the writer will write it (a named tuple: cheap on the frame loop's path).

    Attributes
    ----------
    data
        One line of UTF-8 JSON, without the newline.
    replaced
        Where non-finite numbers were written as ``null`` (at most 8 paths, then ``"…"``);
        empty for a clean event.
    """

    data: bytes
    replaced: tuple[str, ...] = ()


def encode_event(event: Event, limits: Limits | None = None) -> EncodedEvent:
    """Return ``event`` as one line of valid UTF-8 JSON (see the module docstring for rules).

    Parameters
    ----------
    event
        The event.
    limits
        ``max_event_line_kb`` and ``max_json_depth`` apply (default: :func:`current_limits`).

    Raises
    ------
    SessionLogError
        A value JSON cannot hold, a circular reference, nesting deeper than ``max_json_depth``
        or a line longer than ``max_event_line_kb``.
    """
    lim = limits if limits is not None else current_limits()
    record = event.to_record()
    replaced: tuple[str, ...] = ()
    try:
        text = _dumps(record)
    except (ValueError, RecursionError) as exc:
        # NaN/inf (ValueError), a cycle (ValueError) or very deep nesting (RecursionError):
        # the slow path finds out which.
        _check_depth(event, record, lim)  # a cycle is "too deep" too
        record, paths = _finite_copy(record, event)
        if not paths:
            raise SessionLogError(
                f"event {event.type!r} cannot be written as JSON: {exc}"
            ) from None
        replaced = tuple(paths)
        text = _dumps(record)
    except TypeError as exc:
        raise SessionLogError(f"event {event.type!r} cannot be written as JSON: {exc}") from None
    try:
        data = text.encode("utf-8")
    except UnicodeEncodeError:
        data = repair_surrogates(text).encode("utf-8")
    if len(data) > lim.max_event_line_kb * 1024:  # as Limits.bytes_limit, without the call
        raise SessionLogError(
            f"event {event.type!r} is {len(data) / 1024:.0f} KiB as JSON, more than the limit "
            f"max_event_line_kb={lim.max_event_line_kb}; {Limits.how_to_raise('max_event_line_kb')}"
        )
    # Nesting depth is at most the number of "[" and "{" in the line (strings may hold more),
    # so only a line with many brackets needs the exact check.
    if data.count(b"[") + data.count(b"{") > lim.max_json_depth:
        _check_depth(event, record, lim)
    return EncodedEvent(data, replaced)


def repair_surrogates(text: str) -> str:
    r"""Return ``text`` with surrogate pairs joined and lone surrogates replaced by U+FFFD.

    >>> repair_surrogates("a\ud83d\ude00b\udc80")
    'a😀b�'
    """
    return text.encode("utf-16-le", "surrogatepass").decode("utf-16-le", "replace")


def _check_depth(event: Event, record: dict[str, JsonValue], lim: Limits) -> None:
    try:
        check_depth(record, lim.max_json_depth, f"event {event.type!r}", what="event")
    except InputLimitError as exc:
        raise SessionLogError(str(exc)) from None


def _finite_copy(
    record: dict[str, JsonValue], event: Event
) -> tuple[dict[str, JsonValue], list[str]]:
    """Copy ``record`` with non-finite floats as ``None``; return it and where they were.

    The depth was checked before, so the recursion is bounded by ``max_json_depth``.
    """
    paths: list[str] = []
    count = 0

    def copy(value: JsonValue, path: str) -> JsonValue:
        nonlocal count
        if isinstance(value, float) and not math.isfinite(value):
            count += 1
            if len(paths) < _MAX_PATHS:
                paths.append(path)
            elif len(paths) == _MAX_PATHS:
                paths.append("…")
            return None
        if isinstance(value, dict):
            return {k: copy(v, f"{path}.{k}" if path else str(k)) for k, v in value.items()}
        if isinstance(value, list | tuple):
            return [copy(v, f"{path}[{i}]") for i, v in enumerate(value)]
        return value

    try:
        out = copy(record, "")
    except RecursionError:
        raise SessionLogError(f"event {event.type!r} nests too deeply to be written") from None
    assert isinstance(out, dict)
    return out, paths
