"""Robustness: any mutation of a valid file loads or raises BehaviourError with a location —
never another exception, never a hang.

Reproducible and bounded: every property is derandomized (the same examples on every run),
has a fixed ``max_examples``, small inputs, and runs under small limits (analysis frames,
motion nodes) so that no mutated example can take long; the limits themselves are tested in
``tests/motion/test_xml_limits.py`` and ``tests/hostile``.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.motion.xml_samples import CATALOGUE
from woz_app.behaviour import parse_behaviour  # the language with the automatic behaviours
from woz_app.limits import Limits, use_limits
from woz_app.motion import BehaviourError, ClipLoaders

REPO = Path(__file__).resolve().parents[2]
ADA = REPO / "characters" / "ada"

_ATTR = re.compile(r'(\w+)="([^"]*)"')
_SPOTS = [m.span(2) for m in _ATTR.finditer(CATALOGUE)]
_LINES = CATALOGUE.splitlines(keepends=True)
_LIMITS = Limits.from_text(
    "max_analysis_frames=300,max_motion_nodes=5000,max_xml_elements=5000,max_duration_s=600"
)
_FAST = settings(deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])

_VALUES = st.one_of(
    st.sampled_from(
        [
            "",
            "0",
            "-1",
            "1e999",
            "1e309",
            "nan",
            "inf",
            "-inf",
            "1e300",
            "abc",
            "1 2",
            "1 2 3 4 5",
            "uniform(1, 0)",
            "normal(0, 1)",
            "uniform(0.1, 0.2)",
            "uniform(0, 1e300)",
            "normal(0, inf)",
            "$x",
            "$main",
            "$nod",
            "true",
            "2",
            "99999999999999999999",
            "*",
            "head",
            "blink",
            "main",
            "nod",
            "cubic",
            "0 0 0 0",
            "../outside.clip.json",
            "/etc/passwd",
        ]
    ),
    st.text(alphabet="0123456789 .-,$()abcxyz", max_size=12),
)


def _check(text: str | bytes, base_dir: Path | None = None, loaders: object = None) -> None:
    with use_limits(_LIMITS):
        try:
            parse_behaviour(text, base_dir, file="fuzz.xml", loaders=loaders)  # type: ignore[arg-type]
        except BehaviourError as exc:
            message = str(exc)
            assert message.startswith("fuzz.xml"), message
            assert "\n" not in message and len(message) <= 1000, message


@settings(_FAST, max_examples=150)
@given(spot=st.sampled_from(_SPOTS), value=_VALUES)
def test_changed_attribute_value(spot: tuple[int, int], value: str) -> None:
    start, end = spot
    _check(CATALOGUE[:start] + value.replace('"', "") + CATALOGUE[end:])


@settings(_FAST, max_examples=60)
@given(index=st.integers(1, len(_LINES) - 2))
def test_dropped_line(index: int) -> None:
    _check("".join(_LINES[:index] + _LINES[index + 1 :]))


@settings(_FAST, max_examples=60)
@given(
    spot=st.sampled_from([m.span(1) for m in _ATTR.finditer(CATALOGUE)]),
    name=st.sampled_from(["name", "weight", "p", "t", "value", "joint", "x", "on"]),
)
def test_renamed_attribute(spot: tuple[int, int], name: str) -> None:
    start, end = spot
    _check(CATALOGUE[:start] + name + CATALOGUE[end:])


# ---------------------------------------------------------------------- real files, bytes
_PIECES = [
    b"<",
    b">",
    b"/>",
    b"</Loop>",
    b"<Loop>",
    b'<Use name="main"/>',
    b'<Use name="idle"/>',
    b'"',
    b"=",
    b"&amp;",
    b"&x;",
    b"<!DOCTYPE x>",
    b"<![CDATA[x]]>",
    b"<?xml?>",
    b"\x00",
    b"\xff\xfe",
    b"\xef\xbb\xbf",
    b"nan",
    b"1e309",
    b"-1",
    b" ",
    b"\n",
]
_MUTATION = st.tuples(
    st.sampled_from(["insert", "replace", "delete", "duplicate_line", "drop_line"]),
    st.floats(0.0, 1.0, exclude_max=True),
    st.one_of(st.sampled_from(_PIECES), st.binary(max_size=4)),
)


def _mutate(data: bytes, mutations: list[tuple[str, float, bytes]]) -> bytes:
    for kind, where, payload in mutations:
        if kind in ("duplicate_line", "drop_line"):
            lines = data.splitlines(keepends=True)
            if lines:
                k = int(where * len(lines))
                if kind == "duplicate_line":
                    lines.insert(k, lines[k])
                else:
                    del lines[k]
            data = b"".join(lines)
            continue
        k = int(where * (len(data) + 1))
        if kind == "insert":
            data = data[:k] + payload + data[k:]
        elif kind == "replace":
            data = data[:k] + payload + data[k + len(payload) :]
        else:
            data = data[:k] + data[k + 1 + len(payload) :]
    return data


@pytest.fixture(scope="module")
def real_files(tmp_path_factory: pytest.TempPathFactory) -> list[tuple[bytes, Path]]:
    """The bundled character's behaviour and the benchmark's, each with its clip folder."""
    from woz_app.bench.engine import REFERENCE, generate_clips

    bench = tmp_path_factory.mktemp("bench")
    generate_clips(bench)
    return [
        ((ADA / "behaviour.xml").read_bytes(), ADA),
        (REFERENCE.read_bytes(), bench),
    ]


_LOADERS = ClipLoaders()  # shared cache: each clip file is read once for all examples


@settings(_FAST, max_examples=150)
@given(
    which=st.integers(0, 1),
    mutations=st.lists(_MUTATION, min_size=1, max_size=3),
)
def test_mutated_real_behaviour_files(
    real_files: list[tuple[bytes, Path]], which: int, mutations: list[tuple[str, float, bytes]]
) -> None:
    data, folder = real_files[which]
    _check(_mutate(data, mutations), folder, _LOADERS)


@settings(_FAST, max_examples=100)
@given(data=st.binary(max_size=200))
def test_random_bytes(data: bytes) -> None:
    _check(data)


def test_the_real_files_load_unmutated(real_files: list[tuple[bytes, Path]]) -> None:
    for data, folder in real_files:
        with use_limits(_LIMITS):
            assert "main" in parse_behaviour(data, folder, loaders=_LOADERS)
