"""Hostile session folders for ``woz-app report`` (issue 9's policy, issue 14's command).

Extreme but valid numbers and a flood of operator events still give a page (bounded in size:
the operator table keeps :data:`~woz_app.report.page.MAX_OPERATOR_ROWS` rows); a log or
stream that is a FIFO gives one clean line naming it, never a hang.  All cases run in one
bounded child (:func:`tests.hostile.bounded.run_batch`).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from tests.hostile.bounded import assert_clean_error, run_batch, woz_app_case
from woz_app.report.page import MAX_OPERATOR_ROWS
from woz_app.session import Event, Source


def write_session(folder: Path, events: list[Event], tracker: str | None = None) -> Path:
    folder.mkdir(parents=True)
    meta = {"participant": "P", "duration_s": 5.0}
    (folder / "session.json").write_text(json.dumps(meta), encoding="utf-8")
    with (folder / "events.jsonl").open("w", encoding="utf-8") as f:
        for e in events:
            f.write(e.to_json_line() + "\n")
    if tracker is not None:
        (folder / "tracker.tsv").write_text(tracker, encoding="utf-8")
    return folder


@pytest.mark.slow
def test_hostile_sessions(tmp_path):
    huge = 1e300
    extreme = write_session(
        tmp_path / "extreme",
        [
            Event(
                k / 10,
                "character_state",
                Source.AUTO,
                {"root": [huge, -huge, huge], "heading_deg": huge, "gaze": [1e-300, 0, 0]},
            )
            for k in range(40)
        ]
        + [Event(4.0, "gaze", Source.AUTO, {"target": "x" * 5000})],
        tracker=f"t\tx\ty\tz\n0\t{-huge}\t{huge}\t{-huge}\n1\tnan\tinf\t-inf\n",
    )
    flood = write_session(
        tmp_path / "flood",
        [Event(k * 1e-4, "marker", Source.OPERATOR, {"text": "m" * 200}) for k in range(20000)],
    )
    fifo_log = write_session(tmp_path / "fifo_log", [])
    (fifo_log / "events.jsonl").unlink()
    os.mkfifo(fifo_log / "events.jsonl")
    fifo_tracker = write_session(tmp_path / "fifo_tracker", [Event(1.0, "blink", Source.AUTO)])
    os.mkfifo(fifo_tracker / "tracker.tsv")
    out = tmp_path / "out"
    out.mkdir()
    cases = {
        name: woz_app_case("report", str(folder), "-o", str(out / f"{name}.html"))
        for name, folder in [
            ("extreme", extreme),
            ("flood", flood),
            ("fifo_log", fifo_log),
            ("fifo_tracker", fifo_tracker),
        ]
    }
    outcomes = run_batch(cases, timeout_s=240.0)
    for name in ("extreme", "flood"):
        assert outcomes[name].returncode == 0, outcomes[name].stderr[-2000:]
        assert outcomes[name].stderr == ""
    flood_page = (out / "flood.html").read_text(encoding="utf-8")
    assert flood_page.count("<td>marker</td>") == MAX_OPERATOR_ROWS
    assert f"and {20000 - MAX_OPERATOR_ROWS} more" in flood_page
    assert (out / "flood.html").stat().st_size < 3_000_000  # the log is 5 MB
    extreme_page = (out / "extreme.html").read_text(encoding="utf-8")
    assert 'id="geometry"' in extreme_page and "data:image/png;base64," in extreme_page
    assert_clean_error(outcomes["fifo_log"], "events.jsonl")
    assert_clean_error(outcomes["fifo_tracker"], "tracker.tsv")
    assert not (out / "fifo_log.html").exists() and not (out / "fifo_tracker.html").exists()
