"""glTF 2.0 container plumbing: GLB/JSON parsing, buffers and accessors (formats.md §1.1).

:class:`GltfDocument` holds the JSON as plain dicts (so VRM and other extension objects are kept
exactly as written) and reads accessors into numpy arrays: interleaved buffer views, sparse
accessors, accessors without a buffer view (zeros), normalised integers.  Every problem raises
:class:`~woz_app.character.errors.CharacterError` naming the file and the offending field.

Hostile files (:mod:`woz_app.limits`)
-------------------------------------
The file is read with :func:`woz_app.safe_files.read_bytes` (regular files only, at most
``max_model_mb``), its JSON with :func:`~woz_app.safe_files.parse_json` (no ``NaN``, at most
``max_json_depth`` levels).  Buffer and image URIs must name files inside the model's folder
(symlinks resolved; ``allow_outside_files`` lifts it).  Every top-level array has at most
``max_nodes`` entries.  Before an accessor allocates anything its count, its buffer view and
byte stride are checked against the buffer's ``byteLength`` and the bytes actually there, and its
decoded size against ``max_array_mb`` (one accessor) and ``max_model_arrays_mb`` (all accessors
read from the file and all external files together, so a file cannot multiply one buffer by
referring to it many times, nor name many large files).  Float accessors must hold finite
values of magnitude at most ``max_coordinate``.  Limits raise
:class:`~woz_app.errors.InputLimitError`, a URI outside the folder
:class:`~woz_app.errors.OutsideFolderError`; both name the file, the field and how to raise the
limit.

pygltflib is not used for parsing: its dataclasses drop the structure of unknown extension
objects and report malformed input as ``KeyError``/``UnicodeDecodeError``; the GLB layout is
simple enough to read here with exact error messages.
"""

from __future__ import annotations

import base64
import binascii
import math
import os
import struct
import urllib.parse
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from woz_app.character.errors import CharacterError, CharacterFileError
from woz_app.errors import InputFileError, InputLimitError, OutsideFolderError
from woz_app.limits import Limits, current_limits
from woz_app.safe_files import parse_json, read_bytes

__all__ = ["SUPPORTED_EXTENSIONS", "GltfDocument", "describe"]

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
_MAX_STRIDE = 252
"""The largest ``byteStride`` glTF allows."""
_READ_OVERHEAD = 1024
"""Bytes an accessor read counts beyond its data: the arrays and objects made from it, so that
millions of reads of tiny (or shared) accessors meet the budget too."""

SUPPORTED_EXTENSIONS: frozenset[str] = frozenset(
    {
        "VRM",
        "VRMC_vrm",
        "VRMC_vrm_animation",
        "VRMC_springBone",
        "VRMC_node_constraint",
        "VRMC_materials_mtoon",
        "KHR_materials_unlit",
        "KHR_texture_transform",
        "KHR_materials_emissive_strength",
        "KHR_mesh_quantization",
    }
)
"""Extensions a file may list in ``extensionsRequired`` and still load.

The glTF rule is followed strictly: a file that *requires* an extension this loader does not
implement is refused (e.g. Draco, meshopt, ``VRMC_materials_hdr_emissiveMultiplier``).  Such
extensions are fine in ``extensionsUsed`` (they are then ignored).  Spring bones, node
constraints and MToon are implemented (:mod:`~woz_app.character.spring_bones`,
:mod:`~woz_app.character.node_constraints`, :mod:`~woz_app.character.mtoon`), approximately
where their modules say so.  Texture transforms are accepted but not applied.
``KHR_mesh_quantization`` needs nothing extra: integer and
normalised-integer vertex attributes and morph deltas are read like any accessor."""


def describe(value: Any) -> str:
    """Name the JSON type of ``value`` for an error message (never its content)."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, int | float):
        return "a number"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, list):
        return "an array"
    if isinstance(value, dict):
        return "an object"
    return type(value).__name__


class GltfDocument:
    """A parsed glTF 2.0 file (``.gltf``, ``.glb``, ``.vrm``, ``.vrma``).

    Parameters
    ----------
    path
        The file.  Relative buffer/image URIs resolve against its folder and must stay in it.
    limits
        The resource limits (default: :func:`~woz_app.limits.current_limits`).

    Raises
    ------
    CharacterFileError
        The file or a buffer it names cannot be read (missing, not a regular file).
    CharacterError
        The file is not glTF 2.0, is truncated, or requires an unsupported extension.
    InputLimitError
        The file, its JSON nesting or an array in it is larger than a limit allows.
    """

    def __init__(self, path: Path, *, limits: Limits | None = None) -> None:
        self.path = Path(path)
        self.limits = limits if limits is not None else current_limits()
        self.warnings: list[str] = []
        try:
            raw = read_bytes(self.path, "max_model_mb", what="model file", limits=self.limits)
        except InputLimitError:
            raise
        except InputFileError as exc:
            raise CharacterFileError(str(exc)) from exc
        self._bin: memoryview | None = None
        if raw[:4] == struct.pack("<I", _GLB_MAGIC):
            text = self._parse_glb(memoryview(raw))
        else:
            text = raw
        try:
            doc = parse_json(text, self.path, what="glTF JSON", limits=self.limits)
        except InputLimitError:
            raise
        except InputFileError:
            raise CharacterError(
                f"{self.path}: not a glTF file (its JSON is not UTF-8 text)"
            ) from None
        except ValueError as exc:
            raise CharacterError(f"{self.path}: not a glTF file (invalid JSON: {exc})") from None
        if not isinstance(doc, dict):
            raise CharacterError(f"{self.path}: not a glTF file (JSON is not an object)")
        self.json: dict[str, Any] = doc
        version = self._dict("asset").get("version", "")
        if not isinstance(version, str) or not version.startswith("2."):
            shown = version if isinstance(version, str) else describe(version)
            raise CharacterError(
                f"{self.path}: asset.version is '{shown[:20]}', only glTF 2.x is supported"
            )
        required = doc.get("extensionsRequired", []) or []
        if not isinstance(required, list) or not all(isinstance(e, str) for e in required):
            raise CharacterError(f"{self.path}: extensionsRequired must be an array of names")
        unsupported = [e for e in required if e not in SUPPORTED_EXTENSIONS]
        if unsupported:
            raise CharacterError(
                f"{self.path}: requires unsupported glTF extension(s) {', '.join(unsupported)}"
            )
        self._buffers: dict[int, memoryview] = {}
        self._arrays: dict[str, list[dict[str, Any]]] = {}
        self._decoded_bytes = 0

    # ------------------------------------------------------------------ GLB
    def _parse_glb(self, raw: memoryview) -> bytes:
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
        text: memoryview | None = None
        while offset + 8 <= length:
            chunk_len, chunk_type = struct.unpack_from("<II", raw, offset)
            start = offset + 8
            end = start + chunk_len
            if end > length:
                raise CharacterError(f"{self.path}: GLB chunk at byte {offset} runs past the end")
            if chunk_type == _CHUNK_JSON and text is None:
                text = raw[start:end]
            elif chunk_type == _CHUNK_BIN and self._bin is None:
                self._bin = raw[start:end]
            offset = end + (-chunk_len % 4)
        if text is None:
            raise CharacterError(f"{self.path}: GLB file has no JSON chunk")
        return bytes(text).rstrip(b" \x00")

    # ------------------------------------------------------------------ errors and values
    def error(self, message: str) -> CharacterError:
        """Return a :class:`CharacterError` ``"<file>: <message>"``."""
        return CharacterError(f"{self.path}: {message}")

    def limit_error(self, message: str, name: str) -> InputLimitError:
        """Return an :class:`InputLimitError` naming the file, ``message`` and limit ``name``."""
        return self.limits.exceeded(f"{self.path}: {message}", name)

    def integer(
        self, value: Any, where: str, *, minimum: int = 0, maximum: int | None = None
    ) -> int:
        """Return ``value`` checked to be a whole number in ``[minimum, maximum]``."""
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(f"{where} must be a whole number, not {describe(value)}")
        if value < minimum or (maximum is not None and value > maximum):
            top = f" to {maximum}" if maximum is not None else " or more"
            raise self.error(f"{where} is {value}; it must be {minimum}{top}")
        return value

    def number(self, value: Any, where: str) -> float:
        """Return ``value`` checked to be a finite number of magnitude ≤ ``max_coordinate``."""
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.error(f"{where} must be a number, not {describe(value)}")
        try:
            x = float(value)
        except OverflowError:
            x = math.inf
        if not math.isfinite(x):
            raise self.error(f"{where} has a non-finite value")
        if abs(x) > self.limits.max_coordinate:
            raise self.limit_error(f"{where} has the value {x:g}", "max_coordinate")
        return x

    def numbers(self, value: Any, where: str, size: int | None = None) -> list[float]:
        """Return an array of numbers (exactly ``size`` when given), each as :meth:`number`."""
        if not isinstance(value, list) or (size is not None and len(value) != size):
            want = f"{size} numbers" if size is not None else "numbers"
            raise self.error(f"{where} must be an array of {want}")
        return [self.number(v, f"{where}[{i}]") for i, v in enumerate(value)]

    def unit_quaternions(self, q: npt.NDArray[np.float64], where: str) -> npt.NDArray[np.float64]:
        """Return ``(…, 4)`` quaternions normalised; a zero or far-from-unit one is an error.

        Lengths within ``[0.5, 1.5]`` are normalised (quantised and rounded files are slightly
        off); anything else (a zero quaternion, ``[0, 0, 0, 9]``) is not a rotation.
        """
        q = np.asarray(q, dtype=np.float64)
        norms = np.linalg.norm(q, axis=-1)
        bad = ~((norms >= 0.5) & (norms <= 1.5))
        if np.any(bad):
            length = float(norms[bad].reshape(-1)[0])
            raise self.error(
                f"{where} has a rotation that is not a unit quaternion (length {length:g})"
            )
        return np.asarray(q / norms[..., None], dtype=np.float64)

    # ------------------------------------------------------------------ JSON helpers
    def _dict(self, key: str) -> dict[str, Any]:
        value = self.json.get(key, {})
        return value if isinstance(value, dict) else {}

    def items(self, key: str) -> list[dict[str, Any]]:
        """Return the top-level array ``key`` (``[]`` if absent); non-objects are an error.

        Raises
        ------
        InputLimitError
            More than ``max_nodes`` entries.
        """
        cached = self._arrays.get(key)
        if cached is not None:
            return cached
        value = self.json.get(key, [])
        if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
            raise self.error(f"'{key}' must be an array of objects")
        if len(value) > self.limits.max_nodes:
            raise self.limit_error(f"'{key}' has {len(value)} entries", "max_nodes")
        self._arrays[key] = value
        return value

    def item(self, key: str, index: Any, where: str) -> dict[str, Any]:
        """Return ``json[key][index]``; an invalid index raises, naming ``where``."""
        arr = self.items(key)
        if not isinstance(index, int) or isinstance(index, bool) or not 0 <= index < len(arr):
            shown = index if isinstance(index, int) else describe(index)
            raise self.error(f"{where} refers to {key}[{shown}], but there are {len(arr)}")
        return arr[index]

    @property
    def extensions(self) -> dict[str, Any]:
        """The top-level ``extensions`` object."""
        return self._dict("extensions")

    # ------------------------------------------------------------------ buffers
    def buffer(self, index: Any, where: str = "a bufferView") -> memoryview:
        """Return ``buffers[index]``'s bytes (GLB BIN chunk, data URI or external file).

        The result has exactly ``byteLength`` bytes; a source with fewer is an error.
        """
        buf = self.item("buffers", index, where)
        cached = self._buffers.get(index)
        if cached is not None:
            return cached
        name = f"buffers[{index}]"
        max_bytes = self.limits.bytes_limit("max_model_mb")
        declared = buf.get("byteLength")
        length = None if declared is None else self.integer(declared, f"{name}.byteLength")
        if length is not None and length > max_bytes:
            raise self.limit_error(f"{name}.byteLength is {length} bytes", "max_model_mb")
        uri = buf.get("uri")
        data = self._load_uri(uri, name, "buffer") if uri is not None else self._bin
        if data is None:
            raise self.error(f"{name} has no uri and no GLB BIN chunk")
        if length is None:
            length = len(data)
        if len(data) < length:
            raise self.error(f"{name} has {len(data)} bytes, byteLength says {length}")
        view = data[:length]
        self._buffers[index] = view
        return view

    def _load_uri(self, uri: Any, where: str, what: str) -> memoryview:
        if not isinstance(uri, str):
            raise self.error(f"{where}.uri is not a string")
        if uri.startswith("data:"):
            header, _, payload = uri.partition(",")
            try:
                if header.endswith(";base64"):
                    return memoryview(base64.b64decode(payload, validate=False))
                return memoryview(urllib.parse.unquote_to_bytes(payload))
            except (ValueError, binascii.Error) as exc:
                raise self.error(f"{where} has a bad data URI ({exc})") from None
        target = self.path.parent / urllib.parse.unquote(uri)
        shown = uri if len(uri) <= 200 else uri[:200] + "…"
        try:
            size = os.stat(target).st_size if os.path.isfile(target) else 0
        except OSError:
            size = 0  # read_bytes below says what is wrong with it
        # every external file counts against the model's budget before it is read
        self._charge(size, f"{where}.uri '{shown}'", single="max_model_mb")
        try:
            return memoryview(
                read_bytes(
                    target,
                    "max_model_mb",
                    folder=self.path.parent,
                    what=f"{what} file",
                    limits=self.limits,
                )
            )
        except (OutsideFolderError, InputLimitError) as exc:
            raise type(exc)(f"{self.path}: {where}.uri '{shown}': {exc}") from None
        except (InputFileError, OSError) as exc:
            raise CharacterFileError(
                f"{self.path}: {where} refers to '{shown}', which cannot be read ({exc})"
            ) from None

    def buffer_view(self, index: Any, where: str) -> tuple[memoryview, int, int, int | None]:
        """Return ``(buffer bytes, byteOffset, byteLength, byteStride)`` of a buffer view.

        The range lies inside the buffer; ``byteStride`` is ``None`` or 1–252.
        """
        view = self.item("bufferViews", index, where)
        name = f"bufferViews[{index}]"
        data = self.buffer(view.get("buffer"), f"{name}.buffer")
        offset = self.integer(view.get("byteOffset", 0), f"{name}.byteOffset")
        length = self.integer(view.get("byteLength"), f"{name}.byteLength")
        if offset + length > len(data):
            raise self.error(
                f"{name} (bytes {offset}..{offset + length}) "
                f"runs past the end of its buffer ({len(data)} bytes)"
            )
        stride = view.get("byteStride")
        if stride is not None:
            stride = self.integer(stride, f"{name}.byteStride", minimum=1, maximum=_MAX_STRIDE)
        return data, offset, length, stride

    def image_bytes(self, index: int) -> tuple[bytes, str]:
        """Return ``(encoded bytes, mime type)`` of ``images[index]``."""
        image = self.item("images", index, "a texture")
        mime = image.get("mimeType", "")
        if not isinstance(mime, str):
            raise self.error(f"images[{index}].mimeType must be a string")
        if "bufferView" in image:
            data, offset, length, _ = self.buffer_view(image["bufferView"], f"images[{index}]")
            blob = bytes(data[offset : offset + length])
        else:
            uri = image.get("uri")
            blob = bytes(self._load_uri(uri, f"images[{index}]", "image"))
            if not mime and isinstance(uri, str):
                if uri.startswith("data:"):
                    mime = uri[5:].split(";", 1)[0].split(",", 1)[0]
                else:
                    low = uri.lower()
                    mime = "image/png" if low.endswith(".png") else "image/jpeg"
        return blob, mime or "image/png"

    # ------------------------------------------------------------------ accessors
    def accessor_count(self, index: Any, where: str) -> int:
        """Return an accessor's ``count`` (checked) without reading it."""
        acc = self.item("accessors", index, where)
        return self.integer(acc.get("count"), f"accessors[{index}].count")

    def _charge(self, size: int, what: str, single: str = "max_array_mb") -> None:
        """Count ``size`` bytes against the limit ``single`` and ``max_model_arrays_mb``.

        ``max_model_arrays_mb`` bounds everything a file makes the loader hold: the decoded
        accessors (each read counts, however often one is shared) and the external files.
        """
        if size > self.limits.bytes_limit(single):
            raise self.limit_error(f"{what} has {size} bytes", single)
        self._decoded_bytes += size
        if self._decoded_bytes > self.limits.bytes_limit("max_model_arrays_mb"):
            raise self.limit_error(
                f"{what}: the buffers and accessors read so far have {self._decoded_bytes} bytes",
                "max_model_arrays_mb",
            )

    def accessor(
        self, index: Any, where: str, *, bound: str = "max_coordinate"
    ) -> npt.NDArray[Any]:
        """Read an accessor as an ``(count, width)`` array.

        Float accessors and normalised integers come back as float32 (normalised per
        formats.md §1.1); plain integers keep their integer dtype.  Matrices are
        ``(count, 16)`` / ``(count, 9)`` / ``(count, 4)`` in column-major order.  Sizes are
        checked before anything is allocated (module notes); float values must be finite and
        at most the limit ``bound`` in magnitude (``max_duration_s`` for times).
        """
        acc = self.item("accessors", index, where)
        what = f"accessors[{index}] ({where})"
        ctype = self.integer(acc.get("componentType"), f"{what}.componentType")
        dtype = _COMPONENT.get(ctype)
        type_name = acc.get("type")
        width = _WIDTH.get(type_name) if isinstance(type_name, str) else None
        count = self.integer(acc.get("count"), f"{what}.count")
        if dtype is None:
            raise self.error(f"{what}: unknown componentType {ctype}")
        if width is None or not isinstance(type_name, str):
            raise self.error(f"{what}: unknown type (expected SCALAR, VEC2..4 or MAT2..4)")
        normalized = acc.get("normalized", False)
        if not isinstance(normalized, bool):
            raise self.error(f"{what}.normalized must be true or false")
        if normalized and ctype not in _NORMALISE:
            raise self.error(f"{what}: normalized is only allowed on 8- and 16-bit integers")
        out_size = 4 if (dtype.kind == "f" or normalized) else dtype.itemsize
        self._charge(count * width * (dtype.itemsize + out_size) + _READ_OVERHEAD, what)
        if "bufferView" in acc:
            byte_offset = self.integer(acc.get("byteOffset", 0), f"{what}.byteOffset")
            out = self._strided(
                acc["bufferView"], byte_offset, dtype, width, count, type_name, what
            )
        else:
            out = np.zeros((count, width), dtype=dtype)
        sparse = acc.get("sparse")
        if sparse is not None:
            if not isinstance(sparse, dict):
                raise self.error(f"{what}.sparse must be an object")
            out = np.array(out)  # writable copy
            self._apply_sparse(out, sparse, dtype, width, what)
        if dtype.kind == "f":
            result = np.asarray(out, dtype=np.float32)
            self._check_finite(result, what, bound)
            return result
        if normalized:
            res = out.astype(np.float32) / np.float32(_NORMALISE[ctype])
            return np.maximum(res, np.float32(-1.0)) if dtype.kind == "i" else res
        return out

    def _check_finite(self, values: npt.NDArray[Any], what: str, bound: str) -> None:
        if values.size == 0:
            return
        if not np.all(np.isfinite(values)):
            raise self.error(f"{what} has a non-finite value")
        top = float(np.max(np.abs(values)))
        if top > getattr(self.limits, bound):
            raise self.limit_error(f"{what} has the value {top:g}", bound)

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
        if stride is not None and stride < elem:
            raise self.error(
                f"{what}: its bufferView's byteStride {stride} is smaller than one element "
                f"({elem} bytes)"
            )
        stride = stride or elem
        needed = (count - 1) * stride + elem if count else 0
        if byte_offset + needed > view_length:
            raise self.error(
                f"{what}: {count} elements need {byte_offset + needed} bytes, "
                f"bufferView has {view_length}"
            )
        if count == 0:
            return np.zeros((0, width), dtype=dtype)
        raw = np.frombuffer(data, dtype=np.uint8, count=needed, offset=view_offset + byte_offset)
        # one row of `elem` bytes per element, `stride` apart: a view, no index arrays
        table = np.lib.stride_tricks.as_strided(
            raw, shape=(count, elem), strides=(stride, 1), writeable=False
        )
        if type_name in ("MAT2", "MAT3") and size < 4:
            cols = [
                np.ascontiguousarray(table[:, c * col_bytes : c * col_bytes + rows * size])
                .view(dtype)
                .reshape(count, rows)
                for c in range(rows)
            ]
            return np.concatenate(cols, axis=1)
        out: npt.NDArray[Any] = np.array(table).view(dtype).reshape(count, width)
        return out

    def _apply_sparse(
        self,
        out: npt.NDArray[Any],
        sparse: dict[str, Any],
        dtype: np.dtype[Any],
        width: int,
        what: str,
    ) -> None:
        n = self.integer(sparse.get("count", 0), f"{what}.sparse.count", maximum=out.shape[0])
        if n == 0:
            return
        ind = sparse.get("indices")
        val = sparse.get("values")
        if not isinstance(ind, dict) or not isinstance(val, dict):
            raise self.error(f"{what}.sparse needs 'indices' and 'values' objects")
        itype = ind.get("componentType")
        idtype = _COMPONENT.get(itype) if isinstance(itype, int) else None
        if idtype is None or idtype.kind != "u":
            raise self.error(f"{what}: sparse.indices componentType invalid")
        self._charge(n * (idtype.itemsize + 8 + width * dtype.itemsize), what + " sparse")
        indices = self._strided(
            ind.get("bufferView"),
            self.integer(ind.get("byteOffset", 0), f"{what}.sparse.indices.byteOffset"),
            idtype,
            1,
            n,
            "SCALAR",
            what + " sparse.indices",
        ).reshape(-1)
        values = self._strided(
            val.get("bufferView"),
            self.integer(val.get("byteOffset", 0), f"{what}.sparse.values.byteOffset"),
            dtype,
            width,
            n,
            "VEC",
            what + " sparse.values",
        )
        if indices.size and int(indices.max()) >= out.shape[0]:
            raise self.error(f"{what}: sparse index {int(indices.max())} >= count {out.shape[0]}")
        out[indices.astype(np.intp)] = values
