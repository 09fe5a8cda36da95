"""Fuzzing the readers of untrusted character files: a load or a ``WozError``, nothing else.

Hypothesis mutates real files from ``tests/data`` (and the bundled character's
``character.toml`` and clip JSON) at the byte level (flips, insertions, truncations, splices of
random bytes) and at the JSON level (a value replaced by junk: wrong types, huge or negative
numbers, deep nesting, long strings), and also feeds plain random bytes.  Each mutant is read
by the glTF/GLB/VRM container reader (then summarised like ``woz-app inspect``), by the
``character.toml`` reader or by the clip JSON reader.  The outcome must be a clean load or a
:class:`~woz_app.errors.WozError` whose message is one line; any other exception type is a bug.
The limits are lowered (:func:`~woz_app.limits.use_limits`) so a mutant that asks for a lot
fails fast and the test's memory stays small.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.paths import TESTDATA
from woz_app.character.character_file import read_character_file
from woz_app.character.gltf import load_model
from woz_app.character.summary import summarise
from woz_app.errors import WozError
from woz_app.limits import Limits, use_limits
from woz_app.motion.clip import load_clip_json

REPO = Path(__file__).resolve().parents[2]
ADA = REPO / "characters" / "ada"

SMALL = Limits(
    max_model_mb=4.0,
    max_text_mb=1.0,
    max_array_mb=16.0,
    max_model_arrays_mb=64.0,
    max_nodes=5_000,
    max_vertices=200_000,
    max_clip_keys=200_000,
    max_json_depth=48,
)
"""Low enough that a mutant asking for much fails in milliseconds."""

MODELS = [
    "gltf/SimpleSkin.gltf",
    "gltf/SimpleSparseAccessor.gltf",
    "gltf/RiggedSimple.glb",
    "gltf/AnimatedMorphCube.glb",
    "gltf/SimpleMorph/SimpleMorph.gltf",
    "vrm/vrm1/modifier_shapekey_vrm1.vrm",
    "vrm/vrm0/simple_morph.vrm",
    "vrm/vrma/nop.vrma",
]
JSON_MODELS = [m for m in MODELS if m.endswith(".gltf")]

JUNK = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.sampled_from([0, -1, 1, 3, 2**31, 10**12, 1e308, -1e308, 1e-320, 0.5]),
    st.text(max_size=20),
    st.lists(st.integers(-3, 3), max_size=5),
    st.dictionaries(st.text(max_size=5), st.integers(-3, 3), max_size=3),
    st.integers(1, 200).map(lambda n: "[" * n + "]" * n),  # marker: deep nesting, see below
)


def _read(path: Path) -> bytes:
    if not path.is_file():
        pytest.fail(f"test data missing: {path}")
    return path.read_bytes()


def _mutate_bytes(data: bytes, edits: list[tuple[int, int, bytes]]) -> bytes:
    """Apply ``(position, kind, payload)`` edits: 0 flip, 1 insert, 2 delete, 3 truncate."""
    out = bytearray(data)
    for pos, kind, payload in edits:
        if not out:
            out.extend(payload)
            continue
        at = pos % len(out)
        if kind == 0:
            out[at] ^= payload[0] if payload else 0xFF
        elif kind == 1:
            out[at:at] = payload
        elif kind == 2:
            del out[at : at + 1 + len(payload)]
        else:
            del out[at:]
    return bytes(out)


EDITS = st.lists(
    st.tuples(st.integers(0, 2**31), st.integers(0, 3), st.binary(min_size=1, max_size=16)),
    min_size=1,
    max_size=6,
)


def _json_paths(obj: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out = [prefix] if prefix else []
    if isinstance(obj, dict):
        for k, v in obj.items():
            if not (k == "uri" and isinstance(v, str) and v.startswith("data:")):
                out.extend(_json_paths(v, (*prefix, k)))
    elif isinstance(obj, list):
        for i, v in enumerate(obj[:20]):
            out.extend(_json_paths(v, (*prefix, i)))
    return out


def _set(doc: Any, path: tuple[Any, ...], value: Any) -> None:
    for key in path[:-1]:
        doc = doc[key]
    doc[path[-1]] = value


def _dump(doc: Any, deep: dict[str, int]) -> str:
    """JSON text; a junk string ``"[[[…]]]"`` becomes real nesting of that depth."""
    text = json.dumps(doc)
    for marker, depth in deep.items():
        text = text.replace(json.dumps(marker), "[" * depth + "]" * depth)
    return text


def _outcome(load: Any) -> Any:
    """Run ``load()``: return its result, or ``None`` after a clean ``WozError``."""
    try:
        return load()
    except WozError as exc:
        message = str(exc)
        assert message, type(exc).__name__
        assert "\n" not in message, message
        return None


def _load_and_inspect(path: Path) -> None:
    with use_limits(SMALL):
        try:
            character = load_model(path)
        except WozError as exc:
            message = str(exc)
            assert message and "\n" not in message, message
            # the loader's last-resort wrapper of a stray TypeError/KeyError…: every problem
            # should be caught by a check that names the field instead
            assert "malformed glTF (" not in message, message
            return
        _outcome(lambda: summarise(character))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(name=st.sampled_from(MODELS), edits=EDITS)
def test_byte_mutated_models_load_or_fail_cleanly(
    tmp_path_factory: pytest.TempPathFactory, name: str, edits: list[tuple[int, int, bytes]]
) -> None:
    src = TESTDATA / name
    folder = tmp_path_factory.mktemp("model")
    for sibling in src.parent.iterdir():  # external buffers and images travel along
        if sibling.is_file() and sibling != src and sibling.stat().st_size < 2_000_000:
            shutil.copy(sibling, folder / sibling.name)
    target = folder / src.name
    target.write_bytes(_mutate_bytes(_read(src), edits))
    _load_and_inspect(target)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    name=st.sampled_from(JSON_MODELS),
    picks=st.lists(st.tuples(st.integers(0, 10**6), JUNK), min_size=1, max_size=3),
)
def test_json_mutated_models_load_or_fail_cleanly(
    tmp_path_factory: pytest.TempPathFactory, name: str, picks: list[tuple[int, Any]]
) -> None:
    src = TESTDATA / name
    folder = tmp_path_factory.mktemp("model")
    for sibling in src.parent.iterdir():
        if sibling.is_file() and sibling != src:
            shutil.copy(sibling, folder / sibling.name)
    doc = json.loads(_read(src))
    paths = _json_paths(doc)
    deep: dict[str, int] = {}
    for index, value in picks:
        if isinstance(value, str) and value.startswith("[["):
            deep[value] = len(value) // 2
        try:
            _set(doc, paths[index % len(paths)], value)
        except (KeyError, IndexError, TypeError):
            continue  # an earlier pick replaced the container of this path
    target = folder / src.name
    target.write_text(_dump(doc, deep))
    _load_and_inspect(target)


@settings(max_examples=100, deadline=None)
@given(data=st.binary(max_size=4096), suffix=st.sampled_from([".glb", ".gltf", ".vrm"]))
def test_random_bytes_are_not_a_model(
    tmp_path_factory: pytest.TempPathFactory, data: bytes, suffix: str
) -> None:
    target = tmp_path_factory.mktemp("model") / f"junk{suffix}"
    # half of the cases start like a GLB, so the chunk reader sees them too
    target.write_bytes((b"glTF\x02\x00\x00\x00" + data) if len(data) % 2 else data)
    _load_and_inspect(target)


def _character_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("character")
    shutil.copy(ADA / "ada.glb", folder / "ada.glb")
    return folder


@settings(max_examples=150, deadline=None)
@given(edits=EDITS)
def test_mutated_character_toml_reads_or_fails_cleanly(
    tmp_path_factory: pytest.TempPathFactory, edits: list[tuple[int, int, bytes]]
) -> None:
    folder = tmp_path_factory.mktemp("character")
    target = folder / "character.toml"
    target.write_bytes(_mutate_bytes(_read(ADA / "character.toml"), edits))
    with use_limits(SMALL):
        _outcome(lambda: read_character_file(target))


TOML_VALUES = st.one_of(
    st.sampled_from(
        [
            '"ada.glb"',
            '"../ada.glb"',
            '"/etc/passwd"',
            "[1, 2]",
            "{ aa = 1.0 }",
            "{ aa = nan }",
            "{ aa = inf }",
            "{ aa = 1e308 }",
            "{ aa = { bb = 1 } }",
            "1979-05-27T07:32:00Z",
            "true",
            "-1",
            "'x'",
            "[[1], [2]]",
        ]
    ),
    st.integers(1, 300).map(lambda n: "[" * n + "]" * n),
    st.integers(1, 300).map(lambda n: "{ a = " * n + "1" + " }" * n),
)


@settings(max_examples=150, deadline=None)
@given(
    key=st.sampled_from(
        ["model", "name", "behaviour", "facing", "visemes", "gaze", "clips", "humanoid", "x"]
    ),
    value=TOML_VALUES,
)
def test_character_toml_values_of_any_type_read_or_fail_cleanly(
    tmp_path_factory: pytest.TempPathFactory, key: str, value: str
) -> None:
    folder = _character_folder(tmp_path_factory)
    text = 'model = "ada.glb"\n' if key != "model" else ""
    target = folder / "character.toml"
    target.write_text(f"{text}{key} = {value}\n")
    with use_limits(SMALL):
        _outcome(lambda: read_character_file(target))


CLIPS = sorted((ADA / "clips").glob("*.clip.json"))[:6]


@settings(max_examples=150, deadline=None)
@given(index=st.integers(0, len(CLIPS) - 1), edits=EDITS)
def test_byte_mutated_clip_json_loads_or_fails_cleanly(
    tmp_path_factory: pytest.TempPathFactory, index: int, edits: list[tuple[int, int, bytes]]
) -> None:
    target = tmp_path_factory.mktemp("clip") / CLIPS[index].name
    target.write_bytes(_mutate_bytes(_read(CLIPS[index]), edits))
    with use_limits(SMALL):
        _outcome(lambda: load_clip_json(target))


@settings(max_examples=150, deadline=None)
@given(
    index=st.integers(0, len(CLIPS) - 1),
    picks=st.lists(st.tuples(st.integers(0, 10**6), JUNK), min_size=1, max_size=3),
)
def test_json_mutated_clip_json_loads_or_fails_cleanly(
    tmp_path_factory: pytest.TempPathFactory, index: int, picks: list[tuple[int, Any]]
) -> None:
    doc = json.loads(_read(CLIPS[index]))
    paths = _json_paths(doc)
    deep: dict[str, int] = {}
    for at, value in picks:
        if isinstance(value, str) and value.startswith("[["):
            deep[value] = len(value) // 2
        try:
            _set(doc, paths[at % len(paths)], value)
        except (KeyError, IndexError, TypeError):
            continue
    target = tmp_path_factory.mktemp("clip") / CLIPS[index].name
    target.write_text(_dump(doc, deep))
    with use_limits(SMALL):
        _outcome(lambda: load_clip_json(target))


def test_the_real_files_load_under_the_default_limits() -> None:
    """The fuzz baseline: every unmutated input above loads cleanly."""
    for name in MODELS:
        summarise(load_model(TESTDATA / name))
    read_character_file(ADA / "character.toml")
    for clip in CLIPS:
        load_clip_json(clip)
