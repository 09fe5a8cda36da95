"""glTF 2.0 container plumbing: GLB/JSON parsing, buffers and accessors (formats.md §1.1).

:class:`GltfDocument` holds the JSON as plain dicts (so VRM and other extension objects are kept
exactly as written) and reads accessors into numpy arrays: interleaved buffer views, sparse
accessors, accessors without a buffer view (zeros), normalised integers.  Every problem raises
:class:`~woz_app.character.errors.CharacterError` naming the file and the offending field.

pygltflib is not used for parsing: its dataclasses drop the structure of unknown extension
objects and report malformed input as ``KeyError``/``UnicodeDecodeError``; the GLB layout is
simple enough to read here with exact error messages.
"""

from __future__ import annotations

import base64
import json
import struct
import urllib.parse
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from woz_app.character.errors import CharacterError, CharacterFileError

__all__ = ["SUPPORTED_EXTENSIONS", "GltfDocument"]

_GLB_MAGIC = 0x46546C67
_CHUNK_JSON = 0x4E4F534A
_CHUNK_BIN = 0x004E4942

_COMPONENT: dict[int, np.dtype[Any]] = {
    5120: np.dtype("<i1"),
    5121: np.dtype("<u1"),
    5122: np.dtype("<i2"),
    5123: np.dtype("<u2"),
    5125: np.dtype("<u4"),
    5126: np.dtype("<f4"),
}
_NORMALISE: dict[int, float] = {5120: 127.0, 5121: 255.0, 5122: 32767.0, 5123: 65535.0}
_WIDTH: dict[str, int] = {
    "SCALAR": 1,
    "VEC2": 2,
    "VEC3": 3,
    "VEC4": 4,
    "MAT2": 4,
    "MAT3": 9,
    "MAT4": 16,
}

SUPPORTED_EXTENSIONS: frozenset[str] = frozenset(
    {
        "VRM",
        "VRMC_vrm",
        "VRMC_vrm_animation",
        "KHR_materials_unlit",
        "KHR_texture_transform",
        "KHR_materials_emissive_strength",
        "KHR_mesh_quantization",
    }
)
"""Extensions a file may list in ``extensionsRequired`` and still load.

The glTF rule is followed strictly: a file that *requires* an extension this loader does not
implement is refused (e.g. ``VRMC_springBone``, ``VRMC_node_constraint``,
``VRMC_materials_mtoon``, Draco, meshopt).  Such extensions are fine in ``extensionsUsed``
(they are then ignored: no spring bones, constraints or MToon shading).  Texture transforms are
accepted but not applied.  ``KHR_mesh_quantization`` needs nothing extra: integer and
normalised-integer vertex attributes and morph deltas are read like any accessor."""


class GltfDocument:
    """A parsed glTF 2.0 file (``.gltf``, ``.glb``, ``.vrm``, ``.vrma``).

    Parameters
    ----------
    path
        The file.  Relative buffer/image URIs resolve against its folder.

    Raises
    ------
    CharacterFileError
        The file or a buffer it names cannot be read.
    CharacterError
        The file is not glTF 2.0, is truncated, or requires an unsupported extension.
    """

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.warnings: list[str] = []
        try:
            raw = self.path.read_bytes()
        except OSError as exc:
            raise CharacterFileError(f"{self.path}: cannot read file: {exc.strerror}") from exc
        self._bin: bytes | None = None
        if raw[:4] == struct.pack("<I", _GLB_MAGIC):
            text = self._parse_glb(raw)
        else:
            text = raw
        try:
            doc = json.loads(text.decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise CharacterError(f"{self.path}: not a glTF file (invalid JSON: {exc})") from exc
        if not isinstance(doc, dict):
            raise CharacterError(f"{self.path}: not a glTF file (JSON is not an object)")
        self.json: dict[str, Any] = doc
        version = str(self._dict("asset").get("version", ""))
        if not version.startswith("2."):
            raise CharacterError(
                f"{self.path}: asset.version is '{version}', only glTF 2.x is supported"
            )
        required = [str(e) for e in doc.get("extensionsRequired", []) or []]
        unsupported = [e for e in required if e not in SUPPORTED_EXTENSIONS]
        if unsupported:
            raise CharacterError(
                f"{self.path}: requires unsupported glTF extension(s) {', '.join(unsupported)}"
            )
        self._buffers: dict[int, bytes] = {}

    # ------------------------------------------------------------------ GLB
    def _parse_glb(self, raw: bytes) -> bytes:
        if len(raw) < 20:
            raise CharacterError(f"{self.path}: GLB file truncated ({len(raw)} bytes)")
        _, version, length = struct.unpack_from("<III", raw, 0)
        if version != 2:
            raise CharacterError(f"{self.path}: GLB version {version}, only 2 is supported")
        if length > len(raw):
            raise CharacterError(
                f"{self.path}: GLB header says {length} bytes but the file has {len(raw)}"
            )
        offset = 12
        text: bytes | None = None
        while offset + 8 <= length:
            chunk_len, chunk_type = struct.unpack_from("<II", raw, offset)
            start = offset + 8
            end = start + chunk_len
            if end > length:
                raise CharacterError(f"{self.path}: GLB chunk at byte {offset} runs past the end")
            if chunk_type == _CHUNK_JSON and text is None:
                text = raw[start:end].rstrip(b" \x00")
            elif chunk_type == _CHUNK_BIN and self._bin is None:
                self._bin = raw[start:end]
            offset = end + (-chunk_len % 4)
        if text is None:
            raise CharacterError(f"{self.path}: GLB file has no JSON chunk")
        return text

    # ------------------------------------------------------------------ JSON helpers
    def _dict(self, key: str) -> dict[str, Any]:
        value = self.json.get(key, {})
        return value if isinstance(value, dict) else {}

    def items(self, key: str) -> list[dict[str, Any]]:
        """Return the top-level array ``key`` (``[]`` if absent); non-objects are an error."""
        value = self.json.get(key, [])
        if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
            raise CharacterError(f"{self.path}: '{key}' must be an array of objects")
        return value

    def item(self, key: str, index: Any, where: str) -> dict[str, Any]:
        """Return ``json[key][index]``; an invalid index raises, naming ``where``."""
        arr = self.items(key)
        if not isinstance(index, int) or isinstance(index, bool) or not 0 <= index < len(arr):
            raise CharacterError(
                f"{self.path}: {where} refers to {key}[{index}], but there are {len(arr)}"
            )
        return arr[index]

    @property
    def extensions(self) -> dict[str, Any]:
        """The top-level ``extensions`` object."""
        return self._dict("extensions")

    # ------------------------------------------------------------------ buffers
    def buffer(self, index: int) -> bytes:
        """Return the bytes of ``buffers[index]`` (GLB BIN chunk, data URI or external file)."""
        cached = self._buffers.get(index)
        if cached is not None:
            return cached
        buf = self.item("buffers", index, "a bufferView")
        uri = buf.get("uri")
        data = self._load_uri(uri, f"buffers[{index}]") if uri is not None else self._bin
        if data is None:
            raise CharacterError(f"{self.path}: buffers[{index}] has no uri and no GLB BIN chunk")
        length = int(buf.get("byteLength", len(data)))
        if len(data) < length:
            raise CharacterError(
                f"{self.path}: buffers[{index}] has {len(data)} bytes, byteLength says {length}"
            )
        self._buffers[index] = data
        return data

    def _load_uri(self, uri: Any, where: str) -> bytes:
        if not isinstance(uri, str):
            raise CharacterError(f"{self.path}: {where}.uri is not a string")
        if uri.startswith("data:"):
            header, _, payload = uri.partition(",")
            try:
                if header.endswith(";base64"):
                    return base64.b64decode(payload, validate=False)
                return urllib.parse.unquote_to_bytes(payload)
            except ValueError as exc:
                raise CharacterError(f"{self.path}: {where} has a bad data URI: {exc}") from exc
        target = self.path.parent / urllib.parse.unquote(uri)
        try:
            return target.read_bytes()
        except OSError as exc:
            raise CharacterFileError(
                f"{self.path}: {where} refers to '{uri}', which cannot be read ({exc.strerror})"
            ) from exc

    def buffer_view(self, index: Any, where: str) -> tuple[bytes, int, int, int | None]:
        """Return ``(buffer bytes, byteOffset, byteLength, byteStride)`` of a buffer view."""
        view = self.item("bufferViews", index, where)
        data = self.buffer(int(view.get("buffer", -1)))
        offset = int(view.get("byteOffset", 0))
        length = int(view.get("byteLength", 0))
        if offset < 0 or offset + length > len(data):
            raise CharacterError(
                f"{self.path}: bufferViews[{index}] (bytes {offset}..{offset + length}) "
                f"runs past the end of its buffer ({len(data)} bytes)"
            )
        stride = view.get("byteStride")
        return data, offset, length, int(stride) if stride else None

    def image_bytes(self, index: int) -> tuple[bytes, str]:
        """Return ``(encoded bytes, mime type)`` of ``images[index]``."""
        image = self.item("images", index, "a texture")
        mime = str(image.get("mimeType", ""))
        if "bufferView" in image:
            data, offset, length, _ = self.buffer_view(image["bufferView"], f"images[{index}]")
            blob = data[offset : offset + length]
        else:
            uri = image.get("uri")
            blob = self._load_uri(uri, f"images[{index}]")
            if not mime and isinstance(uri, str):
                if uri.startswith("data:"):
                    mime = uri[5:].split(";", 1)[0].split(",", 1)[0]
                else:
                    low = uri.lower()
                    mime = "image/png" if low.endswith(".png") else "image/jpeg"
        return blob, mime or "image/png"

    # ------------------------------------------------------------------ accessors
    def accessor(self, index: Any, where: str) -> npt.NDArray[Any]:
        """Read an accessor as an ``(count, width)`` array.

        Float accessors and normalised integers come back as float32 (normalised per
        formats.md §1.1); plain integers keep their integer dtype.  Matrices are
        ``(count, 16)`` / ``(count, 9)`` / ``(count, 4)`` in column-major order.
        """
        acc = self.item("accessors", index, where)
        what = f"accessors[{index}] ({where})"
        ctype = int(acc.get("componentType", 0))
        dtype = _COMPONENT.get(ctype)
        width = _WIDTH.get(str(acc.get("type", "")))
        count = int(acc.get("count", -1))
        if dtype is None:
            raise CharacterError(f"{self.path}: {what}: unknown componentType {ctype}")
        if width is None:
            raise CharacterError(f"{self.path}: {what}: unknown type {acc.get('type')!r}")
        if count < 0:
            raise CharacterError(f"{self.path}: {what}: missing count")
        if "bufferView" in acc:
            out = self._strided(
                acc["bufferView"],
                int(acc.get("byteOffset", 0)),
                dtype,
                width,
                count,
                str(acc.get("type")),
                what,
            )
        else:
            out = np.zeros((count, width), dtype=dtype)
        sparse = acc.get("sparse")
        if isinstance(sparse, dict):
            out = np.array(out)  # writable copy
            self._apply_sparse(out, sparse, dtype, width, what)
        normalized = bool(acc.get("normalized", False))
        if dtype.kind == "f":
            return np.asarray(out, dtype=np.float32)
        if normalized:
            scale = _NORMALISE.get(ctype)
            if scale is None:
                raise CharacterError(f"{self.path}: {what}: normalized u32 is not allowed")
            res = out.astype(np.float32) / np.float32(scale)
            return np.maximum(res, np.float32(-1.0)) if dtype.kind == "i" else res
        return out

    def _strided(
        self,
        view_index: Any,
        byte_offset: int,
        dtype: np.dtype[Any],
        width: int,
        count: int,
        type_name: str,
        what: str,
    ) -> npt.NDArray[Any]:
        data, view_offset, view_length, stride = self.buffer_view(view_index, what)
        size = dtype.itemsize
        # MAT2/MAT3 columns of 1- or 2-byte components are padded to 4 bytes
        if type_name in ("MAT2", "MAT3") and size < 4:
            rows = 2 if type_name == "MAT2" else 3
            col_bytes = (rows * size + 3) // 4 * 4
            elem = col_bytes * rows
        else:
            rows, col_bytes, elem = width, width * size, width * size
        stride = stride or elem
        needed = (count - 1) * stride + elem if count else 0
        if byte_offset < 0 or byte_offset + needed > view_length:
            raise CharacterError(
                f"{self.path}: {what}: {count} elements need {byte_offset + needed} bytes, "
                f"bufferView has {view_length}"
            )
        start = view_offset + byte_offset
        raw = np.frombuffer(data, dtype=np.uint8, count=needed, offset=start) if count else None
        if raw is None:
            return np.zeros((0, width), dtype=dtype)
        if type_name in ("MAT2", "MAT3") and size < 4:
            cols = []
            n_cols = rows
            for c in range(n_cols):
                idx = np.arange(count)[:, None] * stride + c * col_bytes + np.arange(rows * size)
                cols.append(raw[idx].copy().view(dtype).reshape(count, rows))
            return np.concatenate(cols, axis=1)
        if stride == elem:
            return raw.view(dtype).reshape(count, width).copy()
        idx = np.arange(count)[:, None] * stride + np.arange(elem)
        out: npt.NDArray[Any] = raw[idx].copy().view(dtype).reshape(count, width)
        return out

    def _apply_sparse(
        self,
        out: npt.NDArray[Any],
        sparse: dict[str, Any],
        dtype: np.dtype[Any],
        width: int,
        what: str,
    ) -> None:
        n = int(sparse.get("count", 0))
        if n <= 0:
            return
        ind = sparse.get("indices", {})
        val = sparse.get("values", {})
        idtype = _COMPONENT.get(int(ind.get("componentType", 0)))
        if idtype is None or idtype.kind != "u":
            raise CharacterError(f"{self.path}: {what}: sparse.indices componentType invalid")
        indices = self._strided(
            ind.get("bufferView"),
            int(ind.get("byteOffset", 0)),
            idtype,
            1,
            n,
            "SCALAR",
            what + " sparse.indices",
        ).reshape(-1)
        values = self._strided(
            val.get("bufferView"),
            int(val.get("byteOffset", 0)),
            dtype,
            width,
            n,
            "VEC",
            what + " sparse.values",
        )
        if indices.size and int(indices.max()) >= out.shape[0]:
            raise CharacterError(
                f"{self.path}: {what}: sparse index {int(indices.max())} >= count {out.shape[0]}"
            )
        out[indices.astype(np.intp)] = values
