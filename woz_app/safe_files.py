"""Reading untrusted input files: confined to their folder, bounded in size, decoded strictly.

Every reader of a character, behaviour, clip, library or session file goes through these
functions, which apply the policy of :mod:`woz_app.limits`:

* :func:`confine` refuses a path that resolves (symlinks included) outside the folder it must
  stay in, unless ``allow_outside_files`` is set;
* :func:`read_bytes` reads only regular files (never a device such as ``/dev/zero``, a FIFO or
  a folder), checks the size before reading, and never reads more than the limit;
* :func:`decode_text` decodes UTF-8 (a BOM of UTF-8, UTF-16 or UTF-32 is honoured) and names the
  offset of a bad byte without quoting the file's content;
* :func:`parse_json` rejects ``NaN``/``Infinity``, more objects and arrays than
  ``max_json_containers`` (counted before parsing: :func:`check_containers`) and nesting deeper
  than ``max_json_depth``, without recursion errors; :func:`check_depth` measures nesting
  without recursing.

Errors are :class:`~woz_app.errors.InputFileError`, :class:`~woz_app.errors.OutsideFolderError`
and :class:`~woz_app.errors.InputLimitError`; each message is one line starting with the file.

>>> import tempfile, pathlib
>>> folder = pathlib.Path(tempfile.mkdtemp())
>>> _ = (folder / "a.json").write_text('{"x": [1, 2]}')
>>> parse_json(read_bytes(folder / "a.json", "max_text_mb", folder=folder), folder / "a.json")
{'x': [1, 2]}
>>> confine(folder / ".." / "etc", folder)  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
woz_app.errors.OutsideFolderError: ...: refers to a file outside its folder ...
"""

from __future__ import annotations

import codecs
import json
import os
import stat
import tomllib
from pathlib import Path
from typing import Any

from woz_app.errors import InputFileError, InputLimitError, OutsideFolderError
from woz_app.limits import Limits, current_limits

__all__ = [
    "check_containers",
    "check_depth",
    "confine",
    "decode_text",
    "parse_json",
    "parse_toml",
    "read_bytes",
    "read_text",
]

_BOMS: tuple[tuple[bytes, str], ...] = (
    (codecs.BOM_UTF32_LE, "utf-32-le"),
    (codecs.BOM_UTF32_BE, "utf-32-be"),
    (codecs.BOM_UTF8, "utf-8"),
    (codecs.BOM_UTF16_LE, "utf-16-le"),
    (codecs.BOM_UTF16_BE, "utf-16-be"),
)


def _limits(limits: Limits | None) -> Limits:
    return limits if limits is not None else current_limits()


def confine(path: Path | str, folder: Path | str, *, limits: Limits | None = None) -> Path:
    """Return ``path`` resolved, after checking it lies inside ``folder`` (resolved too).

    Symlinks are followed on both, so a link inside the folder that points out of it is
    refused.  With ``allow_outside_files`` the resolved path is returned unchecked.

    Raises
    ------
    OutsideFolderError
        The resolved path is not inside the resolved folder.
    """
    resolved = Path(path).resolve()
    lim = _limits(limits)
    if lim.allow_outside_files:
        return resolved
    root = Path(folder).resolve()
    if resolved != root and root not in resolved.parents:
        raise OutsideFolderError(
            f"{path}: refers to a file outside its folder {root}; "
            + Limits.how_to_raise("allow_outside_files")
        )
    return resolved


def read_bytes(
    path: Path | str,
    limit: str,
    *,
    folder: Path | str | None = None,
    what: str = "file",
    limits: Limits | None = None,
) -> bytes:
    """Read a regular file of at most the size limit named ``limit`` (a ``Limits`` field).

    Parameters
    ----------
    path
        The file.  With ``folder``, it must lie inside that folder (see :func:`confine`).
    limit
        The name of the size limit, e.g. ``"max_model_mb"`` or ``"max_text_mb"``.
    what
        What the file is, for the error messages ("model file", "behaviour file").

    Raises
    ------
    InputFileError
        Missing, unreadable, or not a regular file (device, FIFO, socket or folder).
    OutsideFolderError
        Outside ``folder``.
    InputLimitError
        Larger than the limit (checked before reading, and again while reading).
    """
    lim = _limits(limits)
    target = confine(path, folder, limits=lim) if folder is not None else Path(path)
    try:
        info = os.stat(target)
    except FileNotFoundError as exc:
        raise InputFileError(f"{path}: no such {what}") from exc
    except OSError as exc:
        raise InputFileError(f"{path}: cannot read {what} ({exc.strerror})") from exc
    if not stat.S_ISREG(info.st_mode):
        raise InputFileError(
            f"{path}: not a regular file (a folder, device, FIFO or socket); "
            f"refusing to read it as a {what}"
        )
    max_bytes = lim.bytes_limit(limit)
    if info.st_size > max_bytes:
        raise _too_large(path, what, info.st_size, limit, lim)
    try:
        with open(target, "rb") as handle:
            data = handle.read(max_bytes + 1)
    except OSError as exc:
        raise InputFileError(f"{path}: cannot read {what} ({exc.strerror})") from exc
    if len(data) > max_bytes:  # it grew while being read
        raise _too_large(path, what, len(data), limit, lim)
    return data


def _too_large(path: Path | str, what: str, size: int, limit: str, lim: Limits) -> InputLimitError:
    return InputLimitError(
        f"{path}: the {what} has {size / (1024 * 1024):.1f} MiB, more than the limit "
        f"{limit}={getattr(lim, limit)}; {Limits.how_to_raise(limit)}"
    )


def decode_text(data: bytes, path: Path | str, *, what: str = "file") -> str:
    """Decode ``data`` as UTF-8 (or UTF-16/32 when it starts with their byte-order mark).

    Raises
    ------
    InputFileError
        The bytes are not valid text in that encoding; the message gives the byte offset and
        never the content.
    """
    encoding = "utf-8"
    start = 0
    for bom, name in _BOMS:
        if data.startswith(bom):
            encoding, start = name, len(bom)
            break
    try:
        return data[start:].decode(encoding)
    except UnicodeDecodeError as exc:
        raise InputFileError(
            f"{path}: the {what} is not {encoding.upper()} text (invalid byte at offset "
            f"{start + exc.start}); save it as UTF-8"
        ) from None


def read_text(
    path: Path | str,
    limit: str = "max_text_mb",
    *,
    folder: Path | str | None = None,
    what: str = "file",
    limits: Limits | None = None,
) -> str:
    """:func:`read_bytes` then :func:`decode_text`."""
    return decode_text(
        read_bytes(path, limit, folder=folder, what=what, limits=limits), path, what=what
    )


def _reject_constant(name: str) -> Any:
    raise ValueError(f"non-finite number {name}")


def parse_json(
    text: str | bytes,
    path: Path | str,
    *,
    what: str = "JSON file",
    limits: Limits | None = None,
) -> Any:
    """Parse JSON strictly: finite numbers only, nesting at most ``max_json_depth``.

    Raises
    ------
    InputLimitError
        Nested deeper than the limit.
    ValueError
        Not valid JSON, or ``NaN``/``Infinity``; a :class:`json.JSONDecodeError` (a
        ``ValueError``) whose message gives line and column.  Callers wrap it into their own
        error with the file name.
    """
    lim = _limits(limits)
    if isinstance(text, bytes):
        text = decode_text(text, path, what=what)
    check_containers(text, path, what=what, limits=lim)
    try:
        value = json.loads(text, parse_constant=_reject_constant)
    except RecursionError:
        raise _too_deep(path, what, "max_json_depth", lim) from None
    check_depth(value, lim.max_json_depth, path, what=what, limit="max_json_depth")
    return value


def parse_toml(
    text: str, path: Path | str, *, what: str = "TOML file", limits: Limits | None = None
) -> dict[str, Any]:
    """Parse TOML with nesting at most ``max_toml_depth`` and no RecursionError.

    Raises
    ------
    InputLimitError
        More objects and arrays than ``max_json_containers``, or nested deeper than the limit.
    tomllib.TOMLDecodeError
        Not valid TOML (a ``ValueError`` whose message gives line and column); callers wrap
        it into their own error with the file name.
    """
    lim = _limits(limits)
    check_containers(text, path, what=what, limits=lim)
    try:
        data = tomllib.loads(text)
    except RecursionError:
        raise _too_deep(path, what, "max_toml_depth", lim) from None
    check_depth(data, lim.max_toml_depth, path, what=what, limit="max_toml_depth")
    return data


def check_containers(
    text: str | bytes, path: Path | str, *, what: str = "document", limits: Limits | None = None
) -> None:
    """Refuse a JSON/TOML text with more ``{``/``[`` than ``max_json_containers``, unparsed.

    Each is at most one object or array once parsed (a few bytes of text can become kilobytes
    of Python objects), so counting them first bounds the memory of parsing; brackets inside
    strings only make the count an over-estimate.
    """
    lim = _limits(limits)
    if isinstance(text, bytes):
        count = text.count(b"{") + text.count(b"[")
    else:
        count = text.count("{") + text.count("[")
    if count > lim.max_json_containers:
        raise InputLimitError(
            f"{path}: the {what} has up to {count} objects and arrays, more than the limit "
            f"max_json_containers={lim.max_json_containers}; "
            + Limits.how_to_raise("max_json_containers")
        )


def check_depth(
    value: Any,
    max_depth: int,
    path: Path | str,
    *,
    what: str = "document",
    limit: str = "max_json_depth",
) -> None:
    """Raise :class:`InputLimitError` when lists/dicts in ``value`` nest deeper than ``max_depth``.

    Iterative (no recursion), linear in the number of containers.
    """
    stack: list[tuple[Any, int]] = [(value, 1)]
    while stack:
        item, depth = stack.pop()
        if isinstance(item, dict):
            children: Any = item.values()
        elif isinstance(item, list | tuple):
            children = item
        else:
            continue
        if depth > max_depth:
            raise _too_deep(path, what, limit, _limits(None), max_depth)
        stack.extend((child, depth + 1) for child in children if isinstance(child, dict | list))


def _too_deep(
    path: Path | str, what: str, limit: str, lim: Limits, max_depth: int | None = None
) -> InputLimitError:
    depth = max_depth if max_depth is not None else getattr(lim, limit)
    return InputLimitError(
        f"{path}: the {what} nests deeper than the limit {limit}={depth}; "
        + Limits.how_to_raise(limit)
    )
