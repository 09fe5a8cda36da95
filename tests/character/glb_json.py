"""Edit the glTF JSON of a .glb/.vrm copy (synthetic VRM variants for the stage tests).

A GLB is a 12-byte header (``glTF``, version 2, total length), a JSON chunk (padded with
spaces to 4 bytes) and an optional BIN chunk; :func:`edited_copy` rewrites the JSON and keeps
the BIN chunk as it is.
"""

from __future__ import annotations

import json
import struct
from collections.abc import Callable
from pathlib import Path
from typing import Any

_JSON = 0x4E4F534A
_BIN = 0x004E4942


def read_glb(path: Path) -> tuple[dict[str, Any], bytes | None]:
    """Return ``(json, bin chunk or None)`` of a GLB file."""
    data = path.read_bytes()
    magic, version, _ = struct.unpack_from("<4sII", data, 0)
    assert magic == b"glTF" and version == 2, path
    length, kind = struct.unpack_from("<II", data, 12)
    assert kind == _JSON
    doc = json.loads(data[20 : 20 + length])
    rest = 20 + length
    blob = None
    if rest + 8 <= len(data):
        blen, bkind = struct.unpack_from("<II", data, rest)
        assert bkind == _BIN
        blob = data[rest + 8 : rest + 8 + blen]
    return doc, blob


def write_glb(path: Path, doc: dict[str, Any], blob: bytes | None) -> Path:
    """Write ``doc`` (and ``blob``) as a GLB file at ``path``; return ``path``."""
    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    parts = [struct.pack("<II", len(text), _JSON), text]
    if blob is not None:
        padded = blob + b"\0" * (-len(blob) % 4)
        parts += [struct.pack("<II", len(padded), _BIN), padded]
    body = b"".join(parts)
    path.write_bytes(struct.pack("<4sII", b"glTF", 2, 12 + len(body)) + body)
    return path


def edited_copy(src: Path, dst: Path, edit: Callable[[dict[str, Any]], None]) -> Path:
    """Write a copy of ``src`` to ``dst`` with ``edit(json)`` applied to its JSON."""
    doc, blob = read_glb(src)
    edit(doc)
    return write_glb(dst, doc, blob)
