"""Session tables, paired events and ``woz-app export`` (issue 14; DESIGN §7, §11).

Specifications as tables: event logs → expected table columns, expected intervals
(``trial_type``, onset, duration, ``ended_by``), stream files → parsed rows; the BIDS
structure rules a validator checks for events files (first columns, numeric and sorted onsets,
durations ≥ 0 or ``n/a``, no empty cells, a sidecar that describes every column) checked on a
real ``woz-app simulate`` session, on the stored one in ``tests/data/sessions`` and on
hostile logs; CSV files read back with the :mod:`csv` module; the command's error paths.

pandas is not installed in this project's environment (and must not be a run-time
dependency), so ``to_frame`` is tested with a stand-in ``pandas`` module that records what it
is given, and by its error when pandas cannot be imported.
"""

from __future__ import annotations

import csv
import doctest
import gzip
import json
import math
import re
import sys
import types
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.paths import TESTDATA
from tests.scenario_logs import run_scenario
from woz_app.cli import main
from woz_app.session import (
    Event,
    LoadedSession,
    SessionError,
    SessionFileError,
    Source,
    bids_label,
    cells,
    event_table,
    export_bids,
    export_csv,
    load_session,
    pair_events,
    pairing,
    read_stream,
    tables,
)
from woz_app.session import export as export_module
from woz_app.session.cells import csv_cell, escape_text, tsv_cell
from woz_app.session.tables import flatten, parse_stream

STORED = TESTDATA / "sessions" / "20261217-112914_Zoe_7"
"""A real session folder from ``woz-app simulate`` (tests/data/sessions/README.md)."""

OP, A, IN, S = Source.OPERATOR, Source.AUTO, Source.INPUT, Source.SYSTEM


def ev(t: float, kind: str, source: Source = OP, **fields: object) -> Event:
    return Event(t, kind, source, fields)  # type: ignore[arg-type]


def write_session(folder: Path, events: list[Event], meta: dict | None = None, **files: str):
    """A hand-built session folder: session.json, events.jsonl and any stream files."""
    folder.mkdir(parents=True)
    meta = {"participant": "P1", "condition": "test", "duration_s": 10.0, **(meta or {})}
    (folder / "session.json").write_text(json.dumps(meta), encoding="utf-8")
    lines = "".join(e.to_json_line() + "\n" for e in events)
    (folder / "events.jsonl").write_text(lines, encoding="utf-8")
    for name, text in files.items():
        (folder / f"{name}.tsv").write_text(text, encoding="utf-8")
    return folder


@pytest.fixture(scope="module")
def simulated(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A fresh session folder from ``woz-app simulate`` (in process): utterances cut by the
    next, speech running past the end, a parameter change."""
    scenario = json.loads((TESTDATA / "sessions" / "demo_scenario.json").read_text("utf-8"))
    scenario["participant"]["id"] = "sim 7"
    scenario["utterances"].append([6.3, "bc_yeah"])
    run = run_scenario(scenario, 7.0, tmp_path_factory.mktemp("sim"), seed=3)
    return run.folder


# ------------------------------------------------------------------------------ loading


def test_load_session_takes_a_str_or_a_path():
    from_str = load_session(str(STORED))
    from_path = load_session(STORED)
    assert isinstance(from_str, LoadedSession) and from_str.folder == from_path.folder
    assert from_str.events == from_path.events and len(from_str.events) > 50
    assert from_str.metadata == from_path.metadata


# ------------------------------------------------------------------------------ tables

TABLES = [
    pytest.param(
        [ev(1.0, "blink", A, double=False), ev(2.0, "blink", A, cause="gaze_shift")],
        "blink",
        {
            "t": [1.0, 2.0],
            "source": ["auto", "auto"],
            "double": [False, None],
            "cause": [None, "gaze_shift"],
        },
        id="union-of-fields-none-where-missing",
    ),
    pytest.param(
        [ev(0.0, "marker", text="a"), ev(1.0, "blink", A), ev(3.0, "marker", text="b")],
        "marker",
        {"t": [0.0, 3.0], "source": ["operator", "operator"], "text": ["a", "b"]},
        id="other-types-skipped",
    ),
    pytest.param([ev(1.0, "blink", A)], "nod", {"t": [], "source": []}, id="absent-type-no-rows"),
    pytest.param(
        [ev(2.0, "parameter", name="x", value=[1, 2]), ev(1.0, "parameter", name="y", value={})],
        "parameter",
        {
            "t": [1.0, 2.0],
            "source": ["operator", "operator"],
            "name": ["y", "x"],
            "value": [{}, [1, 2]],
        },
        id="time-ordered-values-as-logged",
    ),
]


@pytest.mark.parametrize(("events", "kind", "expected"), TABLES)
def test_table_columns(tmp_path, events, kind, expected):
    session = load_session(write_session(tmp_path / "s", events))
    table = session.table(kind)
    assert table == expected
    assert list(table)[:2] == ["t", "source"]


FLAT = [
    pytest.param(
        {"t": [0.0, 0.1], "root": [[1.0, 0.0, 2.0], [1.5, 0.0, 2.5]]},
        {"t": [0.0, 0.1], "root_x": [1.0, 1.5], "root_y": [0.0, 0.0], "root_z": [2.0, 2.5]},
        id="vector-split",
    ),
    pytest.param(
        {"q": [[0, 0, 0, 1], None, [1, 2]]},
        {"q_x": [0, None, 1], "q_y": [0, None, 2], "q_z": [0, None, None], "q_w": [1, None, None]},
        id="quaternion-missing-and-short",
    ),
    pytest.param(
        {"v": [[1, 2, 3, 4, 5]], "s": [["a", "b"]], "m": [[1, "a"]], "b": [[True]]},
        {"v": [[1, 2, 3, 4, 5]], "s": [["a", "b"]], "m": [[1, "a"]], "b": [[True]]},
        id="long-text-mixed-and-bool-lists-kept",
    ),
    pytest.param(
        {"p": [[1.0, 2.0]], "p_x": [9.0]},
        {"p_x_field": [1.0], "p_y": [2.0], "p_x": [9.0]},
        id="clashing-component-renamed",
    ),
]


@pytest.mark.parametrize(("table", "expected"), FLAT)
def test_flatten(table, expected):
    assert flatten(table) == expected


def test_flat_table_and_character_state_stream_of_the_stored_session():
    session = load_session(STORED)
    flat = session.table("character_state", flat=True)
    state = session.stream_table("character_state")
    assert list(state) == [
        "t",
        "root_x",
        "root_y",
        "root_z",
        "heading_deg",
        "facing_x",
        "facing_y",
        "facing_z",
        "gaze_x",
        "gaze_y",
        "gaze_z",
    ]
    events = [e for e in session.events if e.type == "character_state"]
    assert len(state["t"]) == len(events) == 61
    assert state["t"] == [e.t for e in events] == flat["t"]
    assert state["gaze_z"] == [e.fields["gaze"][2] for e in events]  # type: ignore[index]
    steps = [round(b - a, 9) for a, b in zip(state["t"], state["t"][1:], strict=False)]
    assert set(steps) == {0.1}


def test_an_empty_character_state_stream_still_has_its_columns(tmp_path):
    session = load_session(write_session(tmp_path / "s", [ev(0.0, "session_start", S)]))
    state = session.stream_table("character_state")
    assert len(state) == 11 and all(v == [] for v in state.values())
    assert "character_state" not in session.streams


_field_names = st.sampled_from(["a", "b", "c", "text", "value", "x y", "é\t"])
_values = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**20), 10**20),
    st.floats(allow_nan=False, allow_infinity=False),
    st.text(max_size=8),
    st.lists(st.floats(-1e3, 1e3), max_size=5),
)
_events = st.lists(
    st.tuples(
        st.floats(0, 1e4),
        st.sampled_from(["blink", "marker"]),
        st.dictionaries(_field_names, _values, max_size=4),
    ),
    max_size=25,
)


@settings(max_examples=60, deadline=None)
@given(_events)
def test_table_holds_every_value_of_every_event(raw):
    events = [Event(t, kind, A, fields) for t, kind, fields in raw]
    for kind in ("blink", "marker"):
        rows = sorted((e for e in events if e.type == kind), key=lambda e: e.t)
        table = event_table(rows, kind)
        assert list(table)[:2] == ["t", "source"]
        assert {len(c) for c in table.values()} == {len(rows)}
        names = {n for e in rows for n in e.fields}
        assert set(table) == {"t", "source", *names}
        for i, e in enumerate(rows):
            assert table["t"][i] == e.t
            for name in names:
                assert table[name][i] == e.fields.get(name)


# ------------------------------------------------------------------------------ to_frame


def test_to_frame_hands_the_table_to_pandas(tmp_path, monkeypatch):
    seen: list[object] = []

    class FakeFrame:
        def __init__(self, data: object) -> None:
            seen.append(data)

    fake = types.ModuleType("pandas")
    fake.DataFrame = FakeFrame  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "pandas", fake)
    events = [ev(1.0, "marker", text="a"), ev(2.0, "marker", text="b")]
    session = load_session(write_session(tmp_path / "s", events, tracker="t\tx\n0.5\t1.0\n"))
    assert isinstance(session.to_frame("marker"), FakeFrame)
    assert isinstance(session.stream_frame("tracker"), FakeFrame)
    assert seen == [session.table("marker"), {"t": [0.5], "x": [1.0]}]


def test_to_frame_without_pandas_says_so(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "pandas", None)  # import pandas → ImportError
    session = load_session(write_session(tmp_path / "s", [ev(1.0, "marker", text="a")]))
    for call in (lambda: session.to_frame("marker"), lambda: session.stream_frame("mic")):
        with pytest.raises(SessionError, match=r"needs pandas, which is not installed"):
            call()
    assert session.table("marker")["text"] == ["a"]


def test_pandas_is_not_imported_by_loading_or_exporting(tmp_path, monkeypatch):
    monkeypatch.delitem(sys.modules, "pandas", raising=False)
    session = load_session(STORED)
    export_csv(session, tmp_path / "csv")
    session.table("blink")
    assert "pandas" not in sys.modules


# ------------------------------------------------------------------------------ streams

STREAMS = [
    pytest.param(
        "t\tx\ty\tqx\n0.0\t1.5\t-2\t\n0.25\tnan\t1e-3\tinf\n",
        {"t": [0.0, 0.25], "x": [1.5, "nan"], "y": [-2, 0.001], "qx": [None, math.inf]},
        None,
        id="numbers-ints-empty-nan-inf",
    ),
    pytest.param("t\tx\n", {"t": [], "x": []}, None, id="header-only"),
    pytest.param(
        "t\tlabel\n1.0\thello\n2.0\t1_000\n",
        {"t": [1.0, 2.0], "label": ["hello", "1_000"]},
        None,
        id="text-stays-text",
    ),
    pytest.param(
        "t\tx\n0.0\t1.0\n0.1\t2.",
        {"t": [0.0], "x": [1.0]},
        3,
        id="cut-last-line-skipped",
    ),
    pytest.param(
        "t\tx\r\n0.0\t1.0\r\n\n0.1\t2.0\r\n", {"t": [0.0, 0.1], "x": [1.0, 2.0]}, None, id="crlf"
    ),
]


@pytest.mark.parametrize(("text", "expected", "cut"), STREAMS)
def test_parse_stream(text, expected, cut):
    parsed = parse_stream(text, Path("tracker.tsv"))
    got = {k: ["nan" if isinstance(v, float) and math.isnan(v) else v for v in c]
           for k, c in parsed.table.items()}  # fmt: skip
    assert got == expected and parsed.truncated_line == cut


BAD_STREAMS = [
    pytest.param("", "tracker.tsv:1: the stream file has no header", id="empty"),
    pytest.param("t\t\tx\n", "tracker.tsv:1: the header must name", id="empty-name"),
    pytest.param("t\tt\n", "tracker.tsv:1: the header must name", id="repeated-name"),
    pytest.param("t\tx\n0\t1\n0\t1\t2\n3\t4\n", "tracker.tsv:3: 3 cells where", id="extra-cell"),
    pytest.param("t\tx\n0\n1\t2\n", "tracker.tsv:2: 1 cells where", id="missing-cell"),
]


@pytest.mark.parametrize(("text", "message"), BAD_STREAMS)
def test_malformed_stream_files_are_refused_naming_file_and_line(tmp_path, text, message):
    path = tmp_path / "tracker.tsv"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(SessionFileError, match=re.escape(message)):
        read_stream(str(path))


def test_stream_files_are_read_within_the_limits(tmp_path):
    folder = write_session(tmp_path / "s", [], tracker="t\tx\n" + "0.0\t1.0\n" * 1000)
    session = load_session(folder)
    with pytest.raises(SessionFileError, match="max_stream_mb"):
        session.stream("tracker", limits=_tiny())
    (folder / "mic.tsv").symlink_to("/dev/zero")
    with pytest.raises(SessionFileError, match="not a regular file"):
        session.stream_table("mic")
    with pytest.raises(SessionFileError, match="no stream file named 'events'"):
        session.stream("events")


def _tiny():
    from woz_app.limits import Limits

    return Limits(max_stream_mb=0.001)


def test_the_stored_session_streams():
    session = load_session(STORED)
    assert session.streams == ("tracker", "mic", "character_state")
    tracker = session.stream_table("tracker")
    assert list(tracker) == ["t", "x", "y", "z", "qx", "qy", "qz", "qw"]
    assert tracker["qw"][0] is None and tracker["x"][0] == 0.1 and len(tracker["t"]) == 541
    mic = session.stream_table("mic")
    assert list(mic) == ["t", "level_db", "voice", "speaking", "noise_floor_db"]
    assert set(mic["speaking"]) == {0, 1}


# ------------------------------------------------------------------------------ pairing

END = ev(10.0, "session_end", S, reason="operator")

# (events, expected rows as (trial_type, onset, duration, ended_by))
PAIRS = [
    pytest.param(
        [ev(1.0, "utterance_start", id="a"), ev(2.5, "utterance_end", id="a", reason="finished")],
        [("utterance", 1.0, 1.5, "utterance_end")],
        id="utterance-start-end",
    ),
    pytest.param(
        [
            ev(1.0, "utterance_start", id="a"),
            ev(1.5, "utterance_interrupt", id="a", by="b", queued=False),
            ev(1.6, "utterance_end", id="a", reason="interrupted"),
        ],
        [
            ("utterance", 1.0, 0.6000000000000001, "utterance_end"),
            ("utterance_interrupt", 1.5, 0.0, None),
        ],
        id="end-preferred-to-interrupt-which-stays-a-point",
    ),
    pytest.param(
        [ev(1.0, "utterance_start", id="a"), ev(3.0, "utterance_interrupt", id="a", queued=False)],
        [("utterance", 1.0, 2.0, "utterance_interrupt")],
        id="interrupt-when-no-end",
    ),
    pytest.param(
        [
            ev(1.0, "utterance_start", id="a"),
            ev(2.0, "utterance_interrupt", id="a", queued=True),
            ev(4.0, "utterance_end", id="a"),
        ],
        [("utterance", 1.0, 3.0, "utterance_end"), ("utterance_interrupt", 2.0, 0.0, None)],
        id="a-queued-interrupt-ends-nothing",
    ),
    pytest.param(
        [ev(4.0, "utterance_start", id="a"), END],
        [("utterance", 4.0, 6.0, "session_end"), ("session_end", 10.0, 0.0, None)],
        id="unmatched-until-session-end",
    ),
    pytest.param(
        [ev(4.0, "utterance_start", id="a"), ev(7.5, "blink", A)],
        [("utterance", 4.0, 3.5, "log_end"), ("blink", 7.5, 0.0, None)],
        id="unmatched-until-log-end-after-a-crash",
    ),
    pytest.param(
        [
            ev(1.0, "utterance_start", id="a"),
            ev(2.0, "utterance_start", id="a"),
            ev(3.0, "utterance_end", id="a"),
        ],
        [("utterance", 1.0, 1.0, "utterance_start"), ("utterance", 2.0, 1.0, "utterance_end")],
        id="a-lost-end-is-cut-by-the-same-utterance-again",
    ),
    pytest.param(
        [
            ev(1.0, "utterance_start", id="a"),
            ev(1.2, "utterance_start", id="b"),
            ev(1.3, "utterance_end", id="a"),
            ev(2.0, "utterance_end", id="b"),
        ],
        [
            ("utterance", 1.0, 0.30000000000000004, "utterance_end"),
            ("utterance", 1.2, 0.8, "utterance_end"),
        ],
        id="overlapping-ids-paired-by-id",
    ),
    pytest.param(
        [
            ev(1.0, "participant_speaking", IN, speaking=True),
            ev(2.0, "participant_speaking", IN, speaking=True),
            ev(3.0, "participant_speaking", IN, speaking=False),
            ev(4.0, "participant_speaking", IN, speaking=False),
        ],
        [
            ("participant_speaking", 1.0, 2.0, "participant_speaking"),
            ("participant_speaking", 4.0, 0.0, None),
        ],
        id="speaking-repeated-on-ignored-lone-off-a-point",
    ),
    pytest.param(
        [ev(5.0, "participant_speaking", IN, speaking=True), END],
        [("participant_speaking", 5.0, 5.0, "session_end"), ("session_end", 10.0, 0.0, None)],
        id="speaking-until-session-end",
    ),
    pytest.param(
        [
            ev(1.0, "clip_start", clip="wave"),
            ev(2.0, "clip_start", clip="nod"),
            ev(2.5, "clip_stop", clip="nod"),
            ev(3.0, "clip_end", clip="wave"),
        ],
        [
            ("clip", 1.0, 1.0, "clip_start"),
            ("clip", 2.0, 0.5, "clip_stop"),
            ("clip_end", 3.0, 0.0, None),
        ],
        id="clip-cut-by-the-next-clip",
    ),
    pytest.param(
        [ev(1.0, "clip_start", clip="wave"), ev(2.25, "clip_end", clip="wave")],
        [("clip", 1.0, 1.25, "clip_end")],
        id="clip-start-end",
    ),
    pytest.param(
        [
            ev(1.0, "smile", A, duration_s=2.5),
            ev(2.0, "proxemic_step", A, duration_s=-1.0),
            ev(3.0, "gesture", clip="nod", duration_s="long"),
            ev(3.5, "marker", text=""),
        ],
        [
            ("smile", 1.0, 2.5, None),
            ("proxemic_step", 2.0, 0.0, None),
            ("gesture", 3.0, 0.0, None),
            ("marker", 3.5, 0.0, None),
        ],
        id="point-events-with-their-own-duration",
    ),
    pytest.param(
        [
            ev(2.0, "utterance_end", id="a"),
            ev(1.0, "utterance_start", id="a"),  # logged late, with its own earlier time
            ev(0.5, "character_state", A, root=[0, 0, 0]),
        ],
        [("utterance", 1.0, 1.0, "utterance_end")],
        id="time-order-not-file-order-and-no-character-state",
    ),
    pytest.param(
        [ev(2.0, "utterance_end", id="a"), ev(3.0, "utterance_start", id="a")],
        [("utterance_end", 2.0, 0.0, None), ("utterance", 3.0, 0.0, "log_end")],
        id="an-end-before-its-start-is-a-point",
    ),
]


@pytest.mark.parametrize(("events", "expected"), PAIRS)
def test_pairing(events, expected):
    rows = pair_events(events)
    assert [(r.trial_type, r.onset, r.duration, r.ended_by) for r in rows] == expected


def test_paired_fields_merge_start_and_end():
    rows = pair_events(
        [
            ev(1.0, "utterance_start", id="a", text="Hi", audio_s=2.0),
            ev(2.0, "utterance_end", id="a", reason="finished", played_s=1.0, text="other"),
        ]
    )
    assert dict(rows[0].fields) == {
        "id": "a",
        "text": "Hi",
        "audio_s": 2.0,
        "reason": "finished",
        "played_s": 1.0,
        "end_text": "other",
    }


def test_the_stored_session_pairs_as_its_scenario_says():
    rows = [r for r in pair_events(load_session(STORED).all_events) if r.ended_by]
    got = [(r.trial_type, r.fields.get("id"), r.ended_by) for r in rows]
    assert got == [
        ("participant_speaking", None, "participant_speaking"),
        ("utterance", "bc_mm_hm", "utterance_end"),  # interrupted by emp_glad: the fade end
        ("utterance", "emp_glad", "utterance_end"),
        ("utterance", "bc_yeah", "utterance_end"),
        ("participant_speaking", None, "session_end"),  # the scenario speaks until 9 s
        ("utterance", "emp_glad", "session_end"),  # 2.5 s of audio from 5.51 s; ends at 6
    ]
    assert rows[-1].onset + rows[-1].duration == 6.0


# ------------------------------------------------------------------------------ cells

CELLS = [
    (None, "n/a", ""),
    (True, "true", "true"),
    (False, "false", "false"),
    (0, "0", "0"),
    (10**30, str(10**30), str(10**30)),
    (0.1, "0.1", "0.1"),
    (1 / 3, "0.3333333333333333", "0.3333333333333333"),
    (-0.0, "-0.0", "-0.0"),
    (1e-300, "1e-300", "1e-300"),
    (math.nan, "n/a", ""),
    (math.inf, "inf", "inf"),
    ("", "n/a", ""),
    ("a\tb\nc\rd\\e", "a\\tb\\nc\\rd\\\\e", "a\tb\nc\rd\\e"),
    ('say "hi", ok', 'say "hi", ok', 'say "hi", ok'),
    ("x\u2028y\x00z\x85", "x\\u2028y\\u0000z\\u0085", "x\u2028y\x00z\x85"),
    ([1, 2.5, "a\tb"], '[1,2.5,"a\\\\tb"]', '[1,2.5,"a\\tb"]'),
    ({"k": None}, '{"k":null}', '{"k":null}'),
]


@pytest.mark.parametrize(("value", "tsv", "csv_text"), CELLS)
def test_cells(value, tsv, csv_text):
    assert tsv_cell(value) == tsv
    assert csv_cell(value) == csv_text
    assert not re.search(r"[\t\n\r\x00-\x1f\x85\u2028\u2029]", tsv)


def unescape(cell: str) -> str:
    """The inverse of :func:`escape_text` (what a reader of the TSV does)."""
    table = {"\\": "\\", "t": "\t", "n": "\n", "r": "\r"}
    return re.sub(
        r"\\(u[0-9a-f]{4}|.)",
        lambda m: chr(int(m.group(1)[1:], 16)) if len(m.group(1)) == 5 else table[m.group(1)],
        cell,
    )


@settings(max_examples=200, deadline=None)
@given(st.text())
def test_escaped_text_has_no_tab_or_line_break_and_round_trips(text):
    escaped = escape_text(text)
    assert len(escaped.splitlines()) <= 1 and "\t" not in escaped
    assert unescape(escaped) == text


@settings(max_examples=200, deadline=None)
@given(st.floats(allow_nan=False))
def test_numbers_are_written_without_loss(value):
    assert float(tsv_cell(value)) == value and float(csv_cell(value)) == value


LABELS = [
    ("P1", "P1"),
    ("sub-07 b", "sub07b"),
    ("Zoë 李 7", "Zoe7"),
    ("Ærø_ü ß", "AErouss"),
    ("李雷", "x3a47328a"),
    ("", "xe3b0c442"),
    ("a" * 100, "a" * 64),
]


@pytest.mark.parametrize(("participant", "label"), LABELS)
def test_bids_labels_are_alphanumeric(participant, label):
    assert bids_label(participant) == label
    assert re.fullmatch(r"[A-Za-z0-9]+", label)


# ------------------------------------------------------------------------------ BIDS rules


def read_tsv(path: Path) -> tuple[list[str], list[list[str]]]:
    raw = path.read_bytes()
    assert raw.endswith(b"\n") and b"\r" not in raw, f"{path}: LF line ends"
    lines = raw.decode("utf-8").split("\n")[:-1]
    header, *rows = (line.split("\t") for line in lines)
    return header, rows


def check_bids_events(tsv: Path, sidecar: Path) -> tuple[list[str], list[list[str]]]:
    """The structure rules a BIDS validator checks for an events file and its sidecar."""
    assert re.fullmatch(r"sub-[A-Za-z0-9]+_task-[A-Za-z0-9]+_events\.tsv", tsv.name)
    assert tsv.parent.name == "beh" and tsv.parent.parent.name == tsv.name.split("_")[0]
    header, rows = read_tsv(tsv)
    assert header[:2] == ["onset", "duration"] and "trial_type" in header
    assert len(set(header)) == len(header) and all(header)
    onsets = []
    for row in rows:
        assert len(row) == len(header), row
        assert all(cell != "" for cell in row), "no empty cells (n/a for missing)"
        onset = float(row[0])
        assert math.isfinite(onset) and onset >= 0
        assert row[1] == "n/a" or (math.isfinite(float(row[1])) and float(row[1]) >= 0)
        onsets.append(onset)
    assert onsets == sorted(onsets)
    described = json.loads(sidecar.read_text(encoding="utf-8"))
    assert set(header) <= set(described), "the sidecar describes every column"
    for name in header:
        assert described[name]["Description"]
    levels = set(described["trial_type"]["Levels"])
    assert {row[header.index("trial_type")] for row in rows} == levels
    return header, rows


def check_physio(gz: Path, sidecar: Path, time: str = "t") -> list[list[float]]:
    assert re.fullmatch(
        r"sub-[A-Za-z0-9]+_task-[A-Za-z0-9]+_recording-[A-Za-z0-9]+_physio\.tsv\.gz", gz.name
    )
    meta = json.loads(sidecar.read_text(encoding="utf-8"))
    assert meta["SamplingFrequency"] > 0 and isinstance(meta["StartTime"], float)
    columns = meta["Columns"]
    assert time in columns and set(columns) <= set(meta)
    rows = []
    for line in gzip.decompress(gz.read_bytes()).decode("utf-8").split("\n")[:-1]:
        cells = line.split("\t")
        assert len(cells) == len(columns)
        rows.append([math.nan if c == "n/a" else float(c) for c in cells])
    assert rows and rows[0][columns.index(time)] == meta["StartTime"]
    return rows


def test_frames_and_streams_too_short_for_a_rate(tmp_path):
    frames = "frame\tt_swap\tt_pose\n0\t0.5\t0.5\n1\t0.55\t0.54\n2\t0.6\t0.6\n"
    mic = "t\tlevel_db\n0.5\t-60.0\n"
    folder = write_session(tmp_path / "s", [ev(0.0, "session_start", S)], frames=frames, mic=mic)
    session = load_session(folder)
    assert session.streams == ("mic", "frames")
    result = export_bids(session, tmp_path / "b")
    stem = result.folder / "sub-P1" / "beh" / "sub-P1_task-woz_recording"
    rows = check_physio(
        Path(f"{stem}-frames_physio.tsv.gz"), Path(f"{stem}-frames_physio.json"), "t_swap"
    )
    assert rows == [[0.0, 0.5, 0.5], [1.0, 0.55, 0.54], [2.0, 0.6, 0.6]]
    meta = json.loads(Path(f"{stem}-frames_physio.json").read_text("utf-8"))
    assert meta["SamplingFrequency"] == 20.0 and meta["StartTime"] == 0.5
    assert not any("mic" in f for f in result.files)
    assert [n for n in result.notes if "the mic stream is not in the BIDS export" in n]
    csv_files = export_csv(session, tmp_path / "c").files
    assert {"stream_mic.csv", "stream_frames.csv"} <= set(csv_files)


def test_bids_export_of_a_simulated_session(simulated, tmp_path):
    session = load_session(simulated)
    result = export_bids(session, tmp_path / "bids")
    root = result.folder
    label = "sim7"
    stem = root / f"sub-{label}" / "beh" / f"sub-{label}_task-woz"
    assert set(result.files) == {str(p.relative_to(root)) for p in root.rglob("*") if p.is_file()}
    description = json.loads((root / "dataset_description.json").read_text("utf-8"))
    assert description["Name"] and description["BIDSVersion"] == "1.9.0"
    header, rows = check_bids_events(Path(f"{stem}_events.tsv"), Path(f"{stem}_events.json"))
    assert header[:5] == ["onset", "duration", "trial_type", "source", "ended_by"]
    types_ = [r[2] for r in rows]
    assert "character_state" not in types_ and types_.count("utterance") == 5
    assert {"utterance_trigger", "participant_speaking", "session_start", "session_end"} <= set(
        types_
    )
    # every event but character_state and the consumed ends is a row, at its exact time
    logged = [e for e in session.all_events if e.type != "character_state"]
    consumed = sum(1 for r in rows if r[4] not in ("n/a", "session_end", "log_end"))
    assert len(rows) == len(logged) - consumed
    point_onsets = sorted(float(r[0]) for r in rows if r[4] == "n/a")
    assert set(point_onsets) <= {e.t for e in logged}
    streams = {
        name: check_physio(
            Path(f"{stem}_recording-{name}_physio.tsv.gz"),
            Path(f"{stem}_recording-{name}_physio.json"),
        )
        for name in ("tracker", "mic", "character")
    }
    state = session.stream_table("character_state")
    assert [r[0] for r in streams["character"]] == state["t"]
    assert [r[9] for r in streams["character"]] == state["gaze_y"]
    meta = json.loads(Path(f"{stem}_recording-character_physio.json").read_text("utf-8"))
    assert meta["SamplingFrequency"] == 10.0
    tracker = session.stream_table("tracker")
    assert [r[1] for r in streams["tracker"]] == tracker["x"]
    participants = read_tsv(root / "participants.tsv")
    assert participants == (
        ["participant_id", "woz_participant", "condition"],
        [[f"sub-{label}", "sim 7", "simulate"]],
    )


def test_bids_events_of_the_stored_session_match_its_log(tmp_path):
    session = load_session(STORED)
    root = export_bids(session, tmp_path / "out").folder
    stem = root / "sub-Zoe7" / "beh" / "sub-Zoe7_task-woz"
    header, rows = check_bids_events(Path(f"{stem}_events.tsv"), Path(f"{stem}_events.json"))
    utterances = [dict(zip(header, r, strict=True)) for r in rows if r[2] == "utterance"]
    starts = session.table("utterance_start")
    assert [float(u["onset"]) for u in utterances] == starts["t"]  # exact, not rounded
    assert [u["id"] for u in utterances] == starts["id"]
    assert [u["ended_by"] for u in utterances][-1] == "session_end"
    assert utterances[0]["reason"] == "interrupted" and utterances[2]["reason"] == "finished"
    assert utterances[-1]["reason"] == "n/a"
    sidecar = json.loads(Path(f"{stem}_events.json").read_text("utf-8"))
    assert sidecar["latency_ms"]["Units"] == "ms" and sidecar["audio_s"]["Units"] == "s"
    assert "session_end" in sidecar["duration"]["Description"]
    assert "session_end" in sidecar["ended_by"]["Description"]


HOSTILE_TEXT = 'tab\there\nnew "quoted", comma; back\\slash\r\u2028end \x00 李'


def test_hostile_fields_and_names_survive_the_bids_export(tmp_path):
    events = [
        ev(0.0, "session_start", S, participant="Zoë\t李\n7"),
        ev(1.0, "marker", text=HOSTILE_TEXT),
        ev(1.5, "marker", text=""),
        ev(2.0, "custom_kind", A, **{"onset": 5, "field\twith\ttabs": "v", "x\ny": [1, "a\tb"]}),
        ev(3.0, "parameter", name="n/a", value=None),
    ]
    folder = write_session(tmp_path / "s", events, meta={"participant": "Zoë\t李\n7"})
    root = export_bids(load_session(folder), tmp_path / "bids").folder
    stem = root / "sub-Zoe7" / "beh" / "sub-Zoe7_task-woz"
    header, rows = check_bids_events(Path(f"{stem}_events.tsv"), Path(f"{stem}_events.json"))
    assert "onset_2" in header and "field_with_tabs" in header and "x_y" in header
    cells = {r[2] + str(i): dict(zip(header, r, strict=True)) for i, r in enumerate(rows)}
    marker = cells["marker1"]
    assert unescape(marker["text"]) == HOSTILE_TEXT
    assert cells["marker2"]["text"] == "n/a"  # an empty text
    custom = cells["custom_kind3"]
    assert custom["onset_2"] == "5" and custom["onset"] == "2.0"
    assert json.loads(unescape(custom["x_y"])) == [1, "a\tb"]
    assert read_tsv(root / "participants.tsv")[1] == [["sub-Zoe7", "Zoë\\t李\\n7", "test"]]
    for path in root.rglob("*.json"):
        json.loads(path.read_text("utf-8"))  # every sidecar is valid JSON


# ------------------------------------------------------------------------------ CSV


def read_csv(path: Path) -> list[dict[str, str]]:
    with path.open(encoding="utf-8", newline="") as fh:
        return list(csv.DictReader(fh))


def test_csv_export_round_trips_through_the_csv_module(simulated, tmp_path):
    session = load_session(simulated)
    result = export_csv(session, tmp_path / "csv")
    kinds = [k for k in session.kinds if k != "character_state"]
    assert set(result.files) == {
        *(f"events_{k}.csv" for k in kinds),
        "intervals_utterance.csv",
        "intervals_participant_speaking.csv",
        "stream_tracker.csv",
        "stream_mic.csv",
        "stream_character.csv",
    }
    for kind in kinds:
        table = session.table(kind, flat=True)
        rows = read_csv(result.folder / f"events_{kind}.csv")
        assert len(rows) == len(table["t"]) and list(rows[0]) == list(table)
        for name, column in table.items():
            assert [r[name] for r in rows] == [csv_cell(v) for v in column]
    state = read_csv(result.folder / "stream_character.csv")
    assert [float(r["t"]) for r in state] == session.stream_table("character_state")["t"]
    mic = read_csv(result.folder / "stream_mic.csv")
    assert [int(r["speaking"]) for r in mic] == session.stream_table("mic")["speaking"]
    spans = read_csv(result.folder / "intervals_participant_speaking.csv")
    assert [r["ended_by"] for r in spans] == ["participant_speaking", "session_end"]


def test_hostile_text_round_trips_through_csv(tmp_path):
    events = [ev(1.0, "marker", text=HOSTILE_TEXT), ev(2.0, "marker", text="")]
    root = export_csv(load_session(write_session(tmp_path / "s", events)), tmp_path / "c").folder
    rows = read_csv(root / "events_marker.csv")
    assert [r["text"] for r in rows] == [HOSTILE_TEXT, ""]
    assert [float(r["t"]) for r in rows] == [1.0, 2.0]


def test_csv_file_names_never_collide(tmp_path):
    events = [ev(1.0, "Blink", A), ev(2.0, "blink", A)]
    root = export_csv(load_session(write_session(tmp_path / "s", events)), tmp_path / "c").folder
    assert sorted(p.name for p in root.iterdir()) == ["events_Blink.csv", "events_blink_2.csv"]


# ------------------------------------------------------------------------------ the command


def run_cli(capsys, *argv: str) -> tuple[int, str, list[str]]:
    status = main(["export", *argv])
    out, err = capsys.readouterr()
    return status, out, err.splitlines()


def test_the_command_writes_bids_and_csv(capsys, tmp_path):
    status, out, err = run_cli(capsys, str(STORED), "--bids", str(tmp_path / "b"))
    assert (status, out, err) == (0, f"wrote {tmp_path / 'b'} (12 files)\n", [])
    status, out, err = run_cli(capsys, str(STORED), "--csv", str(tmp_path / "c"))
    assert status == 0 and out == f"wrote {tmp_path / 'c'} (17 files)\n"
    empty = tmp_path / "empty"
    empty.mkdir()
    assert run_cli(capsys, str(STORED), "--csv", str(empty))[0] == 0  # an empty folder is fine
    assert (empty / "events_blink.csv").is_file()


def _broken_log(folder: Path) -> None:
    (folder / "events.jsonl").write_bytes(b'{"t": 0, "type": "x", "source": "auto"}\n{oops\n{}\n')


def _no_log(folder: Path) -> None:
    (folder / "events.jsonl").unlink()


def _bad_tracker(folder: Path) -> None:
    (folder / "tracker.tsv").write_text("t\tx\n0\t1\t2\n1\t2\n", encoding="utf-8")


def _bad_meta(folder: Path) -> None:
    (folder / "session.json").write_text("[1, 2]", encoding="utf-8")


# (how to break the session folder, what the one-line message names)
BROKEN = [
    pytest.param(_broken_log, ["events.jsonl:2", "not valid JSON"], id="corrupt-log"),
    pytest.param(_no_log, ["events.jsonl", "no such"], id="missing-log"),
    pytest.param(_bad_tracker, ["tracker.tsv:2", "3 cells"], id="corrupt-stream"),
    pytest.param(_bad_meta, ["session.json", "JSON object"], id="session-json-not-object"),
]


@pytest.mark.parametrize(("damage", "needles"), BROKEN)
@pytest.mark.parametrize("target", ["--bids", "--csv"])
def test_a_corrupt_session_folder_fails_in_one_line(capsys, tmp_path, damage, needles, target):
    folder = write_session(tmp_path / "s", [ev(0.0, "session_start", S)], tracker="t\tx\n")
    damage(folder)
    status, out, err = run_cli(capsys, str(folder), target, str(tmp_path / "out"))
    assert status == 1 and out == "" and len(err) == 1
    assert err[0].startswith("woz-app export: ")
    assert all(n in err[0] for n in needles), err
    assert not (tmp_path / "out").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".out.")]


def test_output_problems_fail_in_one_line_and_touch_nothing(capsys, tmp_path):
    occupied = tmp_path / "occupied"
    occupied.mkdir()
    (occupied / "mine.txt").write_text("keep", encoding="utf-8")
    a_file = tmp_path / "file.tsv"
    a_file.write_text("x", encoding="utf-8")
    session = write_session(tmp_path / "s", [ev(0.0, "session_start", S)])
    link = tmp_path / "link"
    link.symlink_to(tmp_path / "empty-target", target_is_directory=True)
    (tmp_path / "empty-target").mkdir()
    cases = [
        ([str(STORED), "--bids", str(occupied)], [str(occupied), "not empty", "never overwrites"]),
        ([str(STORED), "--csv", str(a_file)], [str(a_file), "not a folder"]),
        ([str(tmp_path / "nope"), "--csv", str(tmp_path / "o")], ["nope", "no such session"]),
        ([str(a_file), "--csv", str(tmp_path / "o")], ["file.tsv", "not a folder"]),
        ([str(session), "--csv", str(session / "x")], [str(session / "x"), "inside the session"]),
        ([str(session), "--bids", str(session)], [str(session), "inside the session"]),
        ([str(STORED), "--bids", str(link)], [str(link), "symbolic link"]),
    ]
    for argv, needles in cases:
        status, out, err = run_cli(capsys, *argv)
        assert status == 1 and out == "" and len(err) == 1, (argv, err)
        assert all(n in err[0] for n in needles), err
    assert [p.name for p in occupied.iterdir()] == ["mine.txt"]
    assert (occupied / "mine.txt").read_text("utf-8") == "keep"
    assert a_file.read_text("utf-8") == "x" and not (tmp_path / "o").exists()
    assert sorted(p.name for p in session.iterdir()) == ["events.jsonl", "session.json"]
    assert list((tmp_path / "empty-target").iterdir()) == []


def test_bids_and_csv_are_one_or_the_other(capsys, tmp_path):
    for argv in ([str(STORED)], [str(STORED), "--bids", "a", "--csv", "b"]):
        with pytest.raises(SystemExit) as stop:
            main(["export", *argv])
        assert stop.value.code == 2
    capsys.readouterr()


def test_a_failure_while_writing_leaves_no_output(tmp_path, monkeypatch):
    def fail(*args: object) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(export_module, "physio_sidecar", fail)
    with pytest.raises(SessionFileError, match="No space left on device"):
        export_bids(load_session(STORED), tmp_path / "out")
    assert list(tmp_path.iterdir()) == []


def test_an_incomplete_session_exports_with_a_note(capsys, tmp_path):
    folder = write_session(
        tmp_path / "s",
        [ev(0.0, "session_start", S), ev(1.0, "utterance_start", id="a")],
        meta={"duration_s": None},
        tracker="t\tx\n0.0\t1.0\n0.25\t1.0\n0.5\t1.",
    )
    (folder / "session.json").write_text('{"participant": "P1"}', encoding="utf-8")
    with (folder / "events.jsonl").open("a", encoding="utf-8") as fh:
        fh.write('{"t": 2.0, "type": "bli')
    status, _, err = run_cli(capsys, str(folder), "--bids", str(tmp_path / "b"))
    assert status == 0 and len(err) == 3
    assert "incomplete last line" in err[0] and "not complete" in err[1]
    assert "tracker.tsv:4: a cut-off last line skipped" in err[2]
    tsv = tmp_path / "b" / "sub-P1" / "beh" / "sub-P1_task-woz_events.tsv"
    _, rows = read_tsv(tsv)
    assert rows[1][:5] == ["1.0", "0.0", "utterance", "operator", "log_end"]


def test_fallback_events_are_exported(tmp_path):
    folder = write_session(tmp_path / "s", [ev(0.0, "session_start", S)])
    fallback = [ev(0.5, "error", S, message="disk full"), ev(1.0, "marker", text="late")]
    text = "".join(e.to_json_line() + "\n" for e in fallback)
    (folder / "events.fallback.jsonl").write_text(text, encoding="utf-8")
    result = export_csv(load_session(folder), tmp_path / "c")
    assert "events_marker.csv" in result.files and any("fallback" in n for n in result.notes)


# ------------------------------------------------------------------------------ doctests


@pytest.mark.parametrize("module", [tables, pairing, cells], ids=lambda m: m.__name__)
def test_docstring_examples(module):
    result = doctest.testmod(module, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0 and result.failed == 0
