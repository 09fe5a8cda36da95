from __future__ import annotations

import json
import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from woz_app.session import (
    EVENT_TYPES,
    Event,
    SessionLogError,
    Source,
    error,
    marker,
    parameter,
    session_end,
    session_start,
    warning,
)

CONSTRUCTED = [
    (session_start(0.0, participant="P1"), "session_start", "system", {"participant": "P1"}),
    (session_end(12.5), "session_end", "system", {"reason": "operator"}),
    (marker(3.25, "laughs"), "marker", "operator", {"text": "laughs"}),
    (
        parameter(1.0, "gaze_rate", 0.4),
        "parameter",
        "operator",
        {"name": "gaze_rate", "value": 0.4},
    ),
    (error(2.0, "boom", "render"), "error", "system", {"message": "boom", "where": "render"}),
    (warning(2.0, "slow", source=Source.AUTO), "warning", "auto", {"message": "slow", "where": ""}),
]


@pytest.mark.parametrize(("event", "kind", "source", "fields"), CONSTRUCTED)
def test_constructors_write_the_section_7_schema(event, kind, source, fields):
    record = json.loads(event.to_json_line())
    assert list(record)[:3] == ["t", "type", "source"]
    assert record["type"] == kind and kind in EVENT_TYPES
    assert record["source"] == source
    assert {k: v for k, v in record.items() if k not in ("t", "type", "source")} == fields
    assert Event.from_record(record) == event


@pytest.mark.parametrize("t", [-0.001, math.nan, math.inf, "1.0", True])
def test_bad_times_are_rejected(t):
    with pytest.raises(SessionLogError):
        Event(t, "marker", Source.OPERATOR)


@pytest.mark.parametrize("kind", ["", "two words", "a-b"])
def test_bad_types_are_rejected(kind):
    with pytest.raises(SessionLogError):
        Event(0.0, kind, Source.SYSTEM)


def test_reserved_field_names_and_unserialisable_values_are_rejected():
    with pytest.raises(SessionLogError):
        Event(0.0, "marker", Source.OPERATOR, {"t": 1})
    with pytest.raises(SessionLogError, match="JSON"):
        Event(0.0, "marker", Source.OPERATOR, {"x": object()}).to_json_line()  # type: ignore[dict-item]
    with pytest.raises(SessionLogError, match="JSON"):
        parameter(0.0, "x", math.nan).to_json_line()


def test_fields_are_read_only_and_a_source_string_is_coerced():
    e = Event(1.0, "marker", "operator", {"text": "x"})  # type: ignore[arg-type]
    assert e.source is Source.OPERATOR
    with pytest.raises(TypeError):
        e.fields["text"] = "y"  # type: ignore[index]


@pytest.mark.parametrize(
    "record",
    [
        {"type": "marker", "source": "operator"},
        {"t": 0, "source": "operator", "type": 3},
        {"t": 0, "type": "marker", "source": "wizard"},
    ],
)
def test_from_record_rejects_incomplete_records(record):
    with pytest.raises(SessionLogError):
        Event.from_record(record)


@given(t=st.floats(0, 1e6), text=st.text())
def test_marker_round_trips_through_json(t, text):
    e = marker(t, text)
    assert Event.from_record(json.loads(e.to_json_line())) == e
