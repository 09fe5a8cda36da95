"""Hostile events: what the log accepts (and how it writes it) and what it refuses, up front."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from woz_app.limits import Limits, use_limits
from woz_app.session import (
    Event,
    EventLogWriter,
    SessionLogError,
    Source,
    marker,
    read_events,
)
from woz_app.session.encode import encode_event, repair_surrogates


def _nested(depth: int) -> object:
    value: object = 0
    for _ in range(depth):
        value = [value]
    return value


def _cycle() -> list[object]:
    loop: list[object] = []
    loop.append(loop)
    return loop


def _event(value: object) -> Event:
    return Event(1.0, "probe", Source.SYSTEM, {"value": value})  # type: ignore[dict-item]


# (event, expected "value" as read back, expected replaced paths)
ACCEPTED = [
    pytest.param(_event("\ud800"), "\ufffd", (), id="lone-high-surrogate"),
    pytest.param(_event("a\udcffb"), "a\ufffdb", (), id="lone-low-surrogate"),
    pytest.param(_event("a\ud83d\ude00b"), "a😀b", (), id="surrogate-pair-joined"),
    pytest.param(_event({"k\ud800": 1}), {"k\ufffd": 1}, (), id="surrogate-in-key"),
    pytest.param(_event(math.nan), None, ("value",), id="nan"),
    pytest.param(_event([0.0, math.inf, -math.inf]), [0.0, None, None], ("value[1]", "value[2]")),
    pytest.param(
        _event({"a": [1, {"b": math.nan}], "c": "fine"}),
        {"a": [1, {"b": None}], "c": "fine"},
        ("value.a[1].b",),
        id="nan-nested",
    ),
    pytest.param(
        _event([math.nan] * 20),
        [None] * 20,
        (*(f"value[{i}]" for i in range(8)), "…"),
        id="many-nan-listed-briefly",
    ),
    pytest.param(_event("line\nbreak\r\x00\u2028"), "line\nbreak\r\x00\u2028", (), id="controls"),
    pytest.param(_event("[" * 5000), "[" * 5000, (), id="brackets-in-a-string"),
    pytest.param(_event(_nested(63)), _nested(63), (), id="depth-64-with-the-record"),
    pytest.param(_event((1, 2)), [1, 2], (), id="tuple-as-list"),
    pytest.param(_event({1: "int key"}), {"1": "int key"}, (), id="int-key"),
    pytest.param(_event(10**300), 10**300, (), id="big-int"),
]


@pytest.mark.parametrize(("event", "value", "replaced"), ACCEPTED)
def test_accepted_hostile_events_are_written_as_valid_utf8_json(tmp_path, event, value, replaced):
    encoded = encode_event(event)
    assert encoded.replaced == replaced
    record = json.loads(encoded.data.decode("utf-8"))  # strict UTF-8: no surrogates left
    assert b"\n" not in encoded.data
    with EventLogWriter(tmp_path / "e.jsonl") as writer:
        writer.write(event)
    log = read_events(tmp_path / "e.jsonl")
    assert log.events[0].fields["value"] == value == record["value"]
    if replaced:
        assert [e.type for e in log] == [event.type, "warning"]
        assert all(p in str(log.events[1].fields["message"]) for p in replaced)
    else:
        assert len(log) == 1


REFUSED = [
    pytest.param(_event("x" * (1024 * 1024)), "max_event_line_kb", id="huge-string"),
    pytest.param(_event(_nested(64)), "max_json_depth", id="depth-65"),
    pytest.param(_event(_nested(100_000)), "max_json_depth", id="depth-100000"),
    pytest.param(_event(_cycle()), "max_json_depth", id="cycle"),
    pytest.param(_event({1, 2}), "set is not JSON", id="set"),
    pytest.param(_event(b"bytes"), "bytes is not JSON", id="bytes"),
    pytest.param(_event(object()), "object is not JSON", id="object"),
    pytest.param(_event(1j), "complex is not JSON", id="complex"),
    pytest.param(_event({(1, 2): 3}), "keys must be", id="tuple-key"),
    pytest.param(_event(10**5000), "cannot be written", id="int-beyond-4300-digits"),
]


@pytest.mark.parametrize(("event", "needle"), REFUSED)
def test_refused_events_fail_in_log_and_leave_the_writer_alive(tmp_path, event, needle):
    with EventLogWriter(tmp_path / "e.jsonl") as writer:
        with pytest.raises(SessionLogError, match=needle):
            writer.write(event)
        writer.write(marker(2.0, "still writing"))
    assert [e.type for e in read_events(tmp_path / "e.jsonl")] == ["marker"]


def test_the_line_limit_is_exact_and_raisable():
    limits = Limits.from_text("max_event_line_kb=1")
    base = len(encode_event(marker(0.0, "")).data)
    fits = marker(0.0, "x" * (1024 - base))
    assert len(encode_event(fits, limits).data) == 1024
    with pytest.raises(SessionLogError, match="WOZ_APP_LIMITS=max_event_line_kb"):
        encode_event(marker(0.0, "x" * (1025 - base)), limits)
    with use_limits(limits):
        writer = EventLogWriter(Path("/nonexistent/e.jsonl"))  # limits taken at construction
    with pytest.raises(SessionLogError):
        writer.write(marker(0.0, "x" * 2000))


@pytest.mark.parametrize(
    ("t", "needle"),
    [
        (math.nan, "finite"),
        (math.inf, "finite"),
        (-1.0, ">= 0"),
        (10**400, "finite"),
        (True, "number"),
    ],
)
def test_event_times_must_be_finite(t, needle):
    with pytest.raises(SessionLogError, match=needle):
        marker(t, "x")


def test_repair_surrogates_keeps_valid_text():
    assert repair_surrogates("plain é 😀") == "plain é 😀"
    assert repair_surrogates("\udc80\udc81") == "\ufffd\ufffd"


JSONISH = st.recursive(
    st.none()
    | st.booleans()
    | st.integers()
    | st.floats()  # nan and inf included
    | st.text(st.characters(exclude_categories=())),  # surrogates included
    lambda inner: (
        st.lists(inner, max_size=4)
        | st.dictionaries(
            st.text(st.characters(exclude_categories=()), max_size=4), inner, max_size=4
        )
    ),
    max_leaves=20,
)


def _refuse(name: str) -> object:
    raise AssertionError(f"{name} written")


def _expected(value: object) -> object:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, str):
        return repair_surrogates(value)
    if isinstance(value, list):
        return [_expected(v) for v in value]
    if isinstance(value, dict):
        out: dict[str, object] = {}
        for k, v in value.items():
            out[repair_surrogates(k)] = _expected(v)  # later keys win, as in the JSON
        return out
    return value


@settings(max_examples=300, deadline=None)
@given(JSONISH)
def test_any_json_like_event_is_written_readably_or_refused(value):
    try:
        encoded = encode_event(_event(value))
    except SessionLogError:
        return
    record = json.loads(encoded.data.decode("utf-8"), parse_constant=_refuse)
    event = Event.from_record(record)
    assert event.fields["value"] == _expected(value)
