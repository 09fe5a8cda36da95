"""Robustness: any mutation of a valid file loads or raises BehaviourError with a location —
never another exception."""

from __future__ import annotations

import re

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.motion.xml_samples import CATALOGUE
from woz_app.motion import BehaviourError, parse_behaviour

_ATTR = re.compile(r'(\w+)="([^"]*)"')
_SPOTS = [m.span(2) for m in _ATTR.finditer(CATALOGUE)]
_LINES = CATALOGUE.splitlines(keepends=True)

_VALUES = st.one_of(
    st.sampled_from(
        [
            "",
            "0",
            "-1",
            "1e999",
            "nan",
            "abc",
            "1 2",
            "1 2 3 4 5",
            "uniform(1, 0)",
            "normal(0, 1)",
            "uniform(0.1, 0.2)",
            "$x",
            "$main",
            "$nod",
            "true",
            "2",
            "*",
            "head",
            "blink",
            "main",
            "nod",
            "cubic",
            "0 0 0 0",
        ]
    ),
    st.text(alphabet="0123456789 .-,$()abcxyz", max_size=12),
)


def _check(text: str) -> None:
    try:
        parse_behaviour(text, file="fuzz.xml")
    except BehaviourError as exc:
        assert str(exc).startswith("fuzz.xml"), str(exc)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(spot=st.sampled_from(_SPOTS), value=_VALUES)
def test_changed_attribute_value(spot: tuple[int, int], value: str) -> None:
    start, end = spot
    _check(CATALOGUE[:start] + value.replace('"', "") + CATALOGUE[end:])


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(index=st.integers(1, len(_LINES) - 2))
def test_dropped_line(index: int) -> None:
    _check("".join(_LINES[:index] + _LINES[index + 1 :]))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    spot=st.sampled_from([m.span(1) for m in _ATTR.finditer(CATALOGUE)]),
    name=st.sampled_from(["name", "weight", "p", "t", "value", "joint", "x", "on"]),
)
def test_renamed_attribute(spot: tuple[int, int], name: str) -> None:
    start, end = spot
    _check(CATALOGUE[:start] + name + CATALOGUE[end:])
