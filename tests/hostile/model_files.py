"""Small glTF models and character folders for the hostile-input tests, changed at will.

:func:`write_model` writes a skinned triangle with one rotation animation (one data-URI buffer;
accessors 0 POSITION, 1 JOINTS_0, 2 WEIGHTS_0, 3 the inverse bind matrix, 4 the key times, 5
the key rotations); ``arrays`` replaces any of them, ``change`` edits the JSON, ``replace`` the
JSON text (for what ``json.dumps`` cannot write, such as ``1e400``).
"""

from __future__ import annotations

import base64
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["F32", "default_arrays", "model_doc", "set_value", "write_character", "write_model"]

F32, U8, U16 = 5126, 5121, 5123


def default_arrays() -> dict[str, np.ndarray]:
    """The default arrays of the model: a skinned triangle with one rotation animation."""
    return {
        "POSITION": np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32),
        "JOINTS_0": np.zeros((3, 4), np.uint8),
        "WEIGHTS_0": np.tile(np.array([1, 0, 0, 0], np.float32), (3, 1)),
        "IBM": np.eye(4, dtype=np.float32).reshape(1, 16),
        "TIMES": np.array([[0.0], [1.0]], np.float32),
        "ROTATIONS": np.array([[0, 0, 0, 1], [0, 0.7071068, 0, 0.7071068]], np.float32),
    }


_LAYOUT = [  # accessor index = position in this list
    ("POSITION", F32, "VEC3"),
    ("JOINTS_0", U8, "VEC4"),
    ("WEIGHTS_0", F32, "VEC4"),
    ("IBM", F32, "MAT4"),
    ("TIMES", F32, "SCALAR"),
    ("ROTATIONS", F32, "VEC4"),
]


def model_doc(arrays: dict[str, np.ndarray] | None = None) -> dict[str, Any]:
    """Return the glTF JSON of the test model (one data-URI buffer)."""
    data = {**default_arrays(), **(arrays or {})}
    blob = b""
    views: list[dict[str, Any]] = []
    accessors: list[dict[str, Any]] = []
    for i, (name, ctype, type_) in enumerate(_LAYOUT):
        raw = np.ascontiguousarray(data[name]).tobytes()
        views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": len(raw)})
        blob += raw + b"\0" * (-len(raw) % 4)
        accessors.append(
            {"bufferView": i, "componentType": ctype, "count": len(data[name]), "type": type_}
        )
    return {
        "asset": {"version": "2.0"},
        "scenes": [{"nodes": [0, 1]}],
        "nodes": [
            {"name": "hips", "translation": [0, 1, 0]},
            {"name": "body", "mesh": 0, "skin": 0},
        ],
        "skins": [{"joints": [0], "inverseBindMatrices": 3}],
        "meshes": [
            {
                "primitives": [{"attributes": {"POSITION": 0, "JOINTS_0": 1, "WEIGHTS_0": 2}}],
                "extras": {"targetNames": []},
            }
        ],
        "animations": [
            {
                "name": "turn",
                "samplers": [{"input": 4, "output": 5, "interpolation": "LINEAR"}],
                "channels": [{"sampler": 0, "target": {"node": 0, "path": "rotation"}}],
            }
        ],
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [
            {
                "byteLength": len(blob),
                "uri": "data:application/octet-stream;base64," + base64.b64encode(blob).decode(),
            }
        ],
    }


def write_model(
    folder: Path,
    change: Callable[[dict[str, Any]], object] | None = None,
    *,
    arrays: dict[str, np.ndarray] | None = None,
    name: str = "model.gltf",
    replace: tuple[str, str] | None = None,
) -> Path:
    """Write the test model, changed by ``change(doc)``; ``replace`` edits the JSON text."""
    doc = model_doc(arrays)
    if change is not None:
        change(doc)
    text = json.dumps(doc)
    if replace is not None:
        text = text.replace(*replace)
    path = folder / name
    path.write_text(text)
    return path


def write_character(folder: Path, toml: str | bytes, model: bool = True) -> Path:
    """A character folder with ``character.toml`` (text or raw bytes) and the test model."""
    if model:
        write_model(folder)
    target = folder / "character.toml"
    if isinstance(toml, bytes):
        target.write_bytes(toml)
    else:
        target.write_text(toml)
    return folder


def set_value(path: str, value: Any) -> Callable[[dict[str, Any]], None]:
    """A change that sets ``doc[a][b]…`` (``path`` like ``"nodes.0.rotation"``)."""

    def change(doc: dict[str, Any]) -> None:
        keys: list[Any] = [int(k) if k.isdigit() else k for k in path.split(".")]
        obj = doc
        for key in keys[:-1]:
            obj = obj[key]
        obj[keys[-1]] = value

    return change
