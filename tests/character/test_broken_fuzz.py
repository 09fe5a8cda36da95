"""Broken input never escapes as a traceback: only a ``WozError`` (with a message).

``CharacterError`` for what is wrong, ``InputLimitError`` for what is too large (a count of
10**9 keys, say).

Each case takes a real glTF file, replaces one value somewhere in its JSON with junk (wrong type,
out-of-range index, huge number, null) and loads it, then inspects it.
"""

from __future__ import annotations

import json
import random
from pathlib import Path
from typing import Any

import pytest

from tests.paths import TESTDATA
from woz_app.character.character_file import load_character
from woz_app.character.summary import summarise
from woz_app.errors import WozError

JUNK: list[Any] = [None, -1, 10**9, "x", [], {}, 0.5, [1, 2], {"a": 1}, True]


def _paths(obj: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out = [prefix] if prefix else []
    if isinstance(obj, dict):
        for k, v in obj.items():
            if k != "uri":  # keep buffers readable so the mutation reaches deeper code
                out.extend(_paths(v, (*prefix, k)))
    elif isinstance(obj, list) and len(obj) < 50:
        for i, v in enumerate(obj):
            out.extend(_paths(v, (*prefix, i)))
    return out


def _set(obj: Any, path: tuple[Any, ...], value: Any) -> None:
    for key in path[:-1]:
        obj = obj[key]
    obj[path[-1]] = value


@pytest.mark.parametrize("name", ["SimpleSkin.gltf", "SimpleSparseAccessor.gltf"])
def test_mutated_json_gives_character_errors_only(tmp_path: Path, name: str) -> None:
    src = TESTDATA / "gltf" / name
    if not src.is_file():
        pytest.fail("test data missing from tests/data")
    original = json.loads(src.read_text())
    paths = _paths(original)
    rng = random.Random(1234)
    target = tmp_path / name
    failures = 0
    for _ in range(150):
        doc = json.loads(json.dumps(original))
        _set(doc, rng.choice(paths), rng.choice(JUNK))
        target.write_text(json.dumps(doc))
        try:
            summarise(load_character(target))
        except WozError as exc:
            assert str(exc)
            failures += 1
    assert failures > 10  # the mutations do break things
