"""Reading damaged or hostile session files: tolerated where a crash leaves damage, else errors."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from woz_app.limits import Limits, use_limits
from woz_app.session import (
    SessionFileError,
    SessionLogError,
    load_session,
    read_events,
    read_session_json,
)

GOOD = b'{"t": 0.0, "type": "session_start", "source": "system"}\n'
MARK = b'{"t": 1.0, "type": "marker", "source": "operator", "text": "a\xc3\xa9"}\n'
CUT = b'{"t": 2.0, "type": "mar'
SECRET = "s3cr3t-content"

# (file content, events read, truncated line or None)
TOLERATED = [
    pytest.param(GOOD + MARK + CUT, 2, CUT.decode(), id="cut-last-line"),
    pytest.param(GOOD + MARK + CUT + b"\n\n \n", 2, CUT.decode(), id="cut-line-then-blank-lines"),
    pytest.param(GOOD + MARK[:-3], 1, MARK[:-3].decode(), id="cut-after-a-character"),
    pytest.param(
        GOOD + MARK[:-4], 1, MARK[:-4].decode("utf-8", "replace"), id="cut-inside-e-acute"
    ),
    pytest.param(GOOD + MARK.rstrip(b"\n"), 2, None, id="complete-but-unterminated"),
    pytest.param(GOOD.replace(b"\n", b"\r\n") + MARK, 2, None, id="crlf"),
    pytest.param(b"\n\n" + GOOD + b"\n\n" + MARK + b"\n\n", 2, None, id="blank-lines"),
    pytest.param(b"", 0, None, id="empty"),
    pytest.param(CUT, 0, CUT.decode(), id="only-a-cut-line"),
]


@pytest.mark.parametrize(("content", "n", "truncated"), TOLERATED)
def test_crash_damage_is_tolerated(tmp_path, content, n, truncated):
    path = tmp_path / "events.jsonl"
    path.write_bytes(content)
    log = read_events(str(path))  # str paths are accepted
    assert len(log) == n and log.truncated_line == truncated
    assert log.truncated is (truncated is not None)


DEEP = b'{"t": 1, "type": "x", "source": "auto", "v": ' + b"[" * 100_000 + b"]" * 100_000 + b"}\n"

# (file content, expected message fragment, expected line)
CORRUPT = [
    pytest.param(GOOD + b"{oops\n" + MARK, "not valid JSON", 2, id="garbage-mid-file"),
    pytest.param(GOOD + b"\xff\xfe\n" + MARK, "not UTF-8", 2, id="bad-utf8-mid-file"),
    pytest.param(
        GOOD + b'{"t": 1, "type": "x", "source": "auto", "v": "\xff"}',
        "not UTF-8",
        2,
        id="bad-utf8-in-a-complete-last-line",
    ),
    pytest.param(
        GOOD + b'{"t": 1, "type": "x", "source": "auto", "v": NaN}\n',
        "non-finite",
        2,
        id="nan-last-line",
    ),
    pytest.param(
        b'{"t": Infinity, "type": "x", "source": "auto"}\n' + GOOD, "non-finite", 1, id="infinity-t"
    ),
    pytest.param(DEEP + GOOD, "max_json_depth", 1, id="deep-nesting"),
    pytest.param(GOOD + DEEP, "max_json_depth", 2, id="deep-nesting-last-line"),
    pytest.param(GOOD + b"[1, 2]\n" + MARK, "not a JSON object", 2, id="not-an-object"),
    pytest.param(b'{"t": 1, "type": "x"}\n' + GOOD, "source", 1, id="no-source"),
    pytest.param(b'{"t": true, "type": "x", "source": "auto"}\n' + GOOD, "number", 1, id="bool-t"),
    pytest.param(
        b'{"t": ' + b"9" * 400 + b', "type": "x", "source": "auto"}\n' + GOOD,
        "finite",
        1,
        id="huge-int-t",
    ),
    pytest.param(b'{"t": 1, "type": 7, "source": "auto"}\n' + GOOD, "type", 1, id="int-type"),
    pytest.param(
        b'{"t": 1, "type": "x", "source": ["auto"]}\n' + GOOD, "Source", 1, id="list-source"
    ),
    pytest.param(
        GOOD + b'{"t": 1, "type": "x", "source": "auto"}\n' + b"x" * (1025 * 1024) + b"\n" + MARK,
        "max_event_line_kb",
        3,
        id="line-over-the-limit",
    ),
]


@pytest.mark.parametrize(("content", "needle", "line"), CORRUPT)
def test_corruption_is_a_clear_error(tmp_path, content, needle, line):
    path = tmp_path / "events.jsonl"
    path.write_bytes(content)
    with pytest.raises(SessionLogError, match=needle) as info:
        read_events(path)
    assert info.value.line == line
    assert f"{path}:{line}:" in str(info.value)
    assert "\n" not in str(info.value)


def test_the_log_size_is_bounded(tmp_path):
    path = tmp_path / "events.jsonl"
    path.write_bytes(GOOD * 100)
    with use_limits(Limits.from_text("max_log_mb=0.001")):
        with pytest.raises(SessionFileError, match="max_log_mb"):
            read_events(path)


@pytest.mark.parametrize("kind", ["folder", "fifo", "missing"])
def test_a_log_that_is_not_a_file_is_a_file_error(tmp_path, kind):
    path = tmp_path / "events.jsonl"
    if kind == "folder":
        path.mkdir()
    elif kind == "fifo":
        os.mkfifo(path)  # must not block
    with pytest.raises(SessionFileError, match=str(path)):
        read_events(path)


SESSION_JSON = [
    pytest.param(b"\x80\x81" + SECRET.encode(), "not UTF-8", id="not-utf8"),
    pytest.param(b"garbage " + SECRET.encode(), "not valid JSON", id="garbage"),
    pytest.param(b"", "not valid JSON", id="empty"),
    pytest.param(b'["' + SECRET.encode() + b'"]', "does not hold a JSON object", id="a-list"),
    pytest.param(b'"' + SECRET.encode() + b'"', "does not hold a JSON object", id="a-string"),
    pytest.param(b'{"duration_s": NaN}', "non-finite", id="nan"),
    pytest.param(b'{"a": ' + b"[" * 50_000 + b"]" * 50_000 + b"}", "max_json_depth", id="deep"),
    pytest.param(b'{"a": 1', "not valid JSON", id="cut"),
]


@pytest.mark.parametrize(("content", "needle"), SESSION_JSON)
def test_a_bad_session_json_is_a_file_error_naming_the_file(tmp_path, content, needle):
    (tmp_path / "session.json").write_bytes(content)
    (tmp_path / "events.jsonl").write_bytes(GOOD)
    with pytest.raises(SessionFileError, match=needle) as info:
        load_session(str(tmp_path))
    message = str(info.value)
    assert str(tmp_path / "session.json") in message and SECRET not in message
    assert "\n" not in message


def test_session_json_size_and_kind_are_checked(tmp_path):
    (tmp_path / "session.json").write_bytes(b'{"a": "' + b"x" * 4000 + b'"}')
    with use_limits(Limits.from_text("max_text_mb=0.001")):
        with pytest.raises(SessionFileError, match="max_text_mb"):
            read_session_json(tmp_path)
    (tmp_path / "session.json").unlink()
    (tmp_path / "session.json").symlink_to("/dev/zero")
    with pytest.raises(SessionFileError, match="not a regular file"):
        read_session_json(tmp_path)


def test_load_session_reads_a_fallback_file(tmp_path):
    (tmp_path / "session.json").write_text('{"participant": "P1", "duration_s": 2.0}')
    (tmp_path / "events.jsonl").write_bytes(GOOD)
    loaded = load_session(tmp_path)
    assert loaded.fallback is None and loaded.log_complete
    (tmp_path / "events.fallback.jsonl").write_bytes(
        b'{"t": 1.0, "type": "error", "source": "system", "message": "disk full"}\n' + MARK
    )
    loaded = load_session(Path(tmp_path))
    assert loaded.fallback is not None and [e.type for e in loaded.fallback] == ["error", "marker"]
    assert not loaded.log_complete


LINES = st.one_of(
    st.sampled_from([GOOD.rstrip(), MARK.rstrip(), CUT, b"", b"  ", b"{}", b"[]", b"null"]),
    st.binary(max_size=60),
    st.sampled_from([b"[" * 2000, b'{"t": NaN}', b'{"t": 1e999, "type": "x", "source": "auto"}']),
)


@settings(max_examples=400, deadline=None)
@given(st.lists(LINES, max_size=8), st.sampled_from([b"\n", b"\r\n"]), st.booleans())
def test_any_bytes_load_or_fail_with_a_session_error(tmp_path_factory, lines, sep, end):
    path = tmp_path_factory.mktemp("fuzz") / "events.jsonl"
    path.write_bytes(sep.join(lines) + (sep if end else b""))
    try:
        log = read_events(path)
    except (SessionLogError, SessionFileError) as exc:
        assert "\n" not in str(exc)
        return
    assert all(e.t >= 0 for e in log)


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=300))
def test_random_bytes_load_or_fail_with_a_session_error(tmp_path_factory, data):
    folder = tmp_path_factory.mktemp("fuzz")
    (folder / "events.jsonl").write_bytes(data)
    (folder / "session.json").write_bytes(data)
    try:
        load_session(folder)
    except (SessionLogError, SessionFileError):
        pass
