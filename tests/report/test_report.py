"""``woz-app report SESSION -o FILE.html`` (issue 14; DESIGN §11).

The page renders for the stored session of ``tests/data/sessions`` and for a fresh
``woz-app simulate`` run; it parses with :mod:`html.parser`, has its sections and the numbers
worked out by hand for the stored session, embeds its figures as PNG and refers to nothing
outside itself.  A session without tracker, blinks or speech reads "n/a — no … in this
session"; bad input exits 1 with one line naming the file; the output is never overwritten
without ``--force``.
"""

from __future__ import annotations

import base64
import json
import re
from html.parser import HTMLParser
from pathlib import Path

import pytest

from tests.paths import TESTDATA
from tests.scenario_logs import run_scenario
from woz_app.cli import main
from woz_app.session import Event, Source

STORED = TESTDATA / "sessions" / "20261217-112914_Zoe_7"
SECTIONS = {"summary", "numbers", "timeline", "geometry", "operator", "definitions"}
PNG = b"\x89PNG\r\n\x1a\n"


class Page(HTMLParser):
    """What a browser would fetch or run, and the page's text and section ids."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.ids: set[str] = set()
        self.sources: list[str] = []
        self.references: list[tuple[str, str, str]] = []
        self.tags: list[str] = []
        self.text: list[str] = []
        self.open = 0

    def handle_starttag(self, tag, attrs):
        self.tags.append(tag)
        self.open += 1
        for name, value in attrs:
            if name == "id":
                self.ids.add(value or "")
            if tag == "img" and name == "src":
                self.sources.append(value or "")
            elif name in ("href", "src", "action", "srcset", "poster", "data"):
                self.references.append((tag, name, value or ""))

    def handle_data(self, data):
        self.text.append(data)

    @property
    def plain(self) -> str:
        return " ".join(" ".join(self.text).split())


def parse(path: Path) -> Page:
    page = Page()
    page.feed(path.read_text(encoding="utf-8"))
    page.close()
    return page


def report(capsys, session: Path, out: Path, *more: str) -> tuple[int, str, list[str]]:
    status = main(["report", str(session), "-o", str(out), *more])
    captured = capsys.readouterr()
    return status, captured.out, captured.err.splitlines()


def assert_self_contained(page: Page, html_text: str) -> None:
    assert not page.references, page.references
    assert "script" not in page.tags and "link" not in page.tags and "iframe" not in page.tags
    assert not re.search(r"(?i)\b(https?|ftp|file):", html_text)
    assert not re.search(r"(?i)url\(", html_text)  # no CSS fetches
    assert page.sources, "the page has no figures"
    for src in page.sources:
        prefix = "data:image/png;base64,"
        assert src.startswith(prefix)
        assert base64.b64decode(src[len(prefix) :], validate=True).startswith(PNG)


def test_the_stored_session_gives_its_numbers(capsys, tmp_path):
    out = tmp_path / "report.html"
    status, stdout, err = report(capsys, STORED, out)
    assert (status, stdout, err) == (0, f"wrote {out}\n", [])
    page = parse(out)
    assert page.ids >= SECTIONS
    assert_self_contained(page, out.read_text(encoding="utf-8"))
    text = page.plain
    # worked out by hand from tests/data/sessions/20261217-112914_Zoe_7/events.jsonl:
    # 2 blinks in 6 s; nods at 1.01, 1.495 and 5.795 s fall in the participant's 3 s of speech
    # (0.5-1.5 and 4.0-6.0); 1.5 s speech end → 2.0 s trigger; the character speaks 1.01-2.435
    # and 5.51-6.0 s (19 states), listens 0.5-1.0 and 4.0-5.5 s (22 states).
    for expected in (
        "Zoë 李 7",
        "20.0 /min",
        "2 blinks in 6.0 s",
        "60.0 /min",
        "3 nods in 3.0 s of participant speech",
        "(15 of 19 samples)",
        "100% (22 of 22 samples)",
        "median 0.50 s, IQR 0.00 s, n = 1",
        "range 0.95–1.20 m",
        "Mutual gaze",
        "within 10°",
    ):
        assert expected in text, expected
    assert "n/a" not in text
    assert len(page.sources) == 2  # the timeline and the distance/facing plots


@pytest.fixture(scope="module")
def simulated(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A fresh ``woz-app simulate`` session (in process): speech, utterances, a parameter."""
    scenario = json.loads((TESTDATA / "sessions" / "demo_scenario.json").read_text("utf-8"))
    scenario["participant"]["id"] = "sim <b>&"
    return run_scenario(scenario, 4.0, tmp_path_factory.mktemp("sim"), seed=5).folder


def test_a_simulated_session_renders(capsys, tmp_path, simulated):
    out = tmp_path / "sim.html"
    status, _, err = report(capsys, simulated, out)
    assert (status, err) == (0, [])
    html_text = out.read_text(encoding="utf-8")
    page = parse(out)
    assert page.ids >= SECTIONS
    assert_self_contained(page, html_text)
    assert "sim <b>&" in page.plain and "sim &lt;b&gt;&amp;" in html_text  # escaped
    assert "Reaction time" in page.plain and "/min" in page.plain


def write_session(folder: Path, events: list[Event], **streams: str) -> Path:
    folder.mkdir(parents=True)
    meta = {"participant": "P1", "condition": "test", "duration_s": 10.0}
    (folder / "session.json").write_text(json.dumps(meta), encoding="utf-8")
    lines = "".join(e.to_json_line() + "\n" for e in events)
    (folder / "events.jsonl").write_text(lines, encoding="utf-8")
    for name, text in streams.items():
        (folder / f"{name}.tsv").write_text(text, encoding="utf-8")
    return folder


def ev(t: float, kind: str, source: Source = Source.OPERATOR, **fields: object) -> Event:
    return Event(t, kind, source, fields)  # type: ignore[arg-type]


def test_missing_data_reads_n_a_never_a_crash(capsys, tmp_path):
    session = write_session(
        tmp_path / "bare",
        [
            ev(0.0, "session_start", Source.SYSTEM),
            ev(2.0, "marker", text="<script>alert(1)</script>"),
            ev(10.0, "session_end", Source.SYSTEM),
        ],
    )
    out = tmp_path / "bare.html"
    status, _, err = report(capsys, session, out)
    assert (status, err) == (0, [])
    page = parse(out)
    text = page.plain
    for expected in (
        "n/a — no blinks in this session",
        "n/a — no participant speech in this session",
        "n/a — no tracker in this session",
        "n/a — no participant speech end followed by an utterance trigger in this session",
    ):
        assert expected in text, expected
    assert "script" not in page.tags and "<script>alert(1)</script>" in text
    assert_self_contained(page, out.read_text(encoding="utf-8"))
    assert len(page.sources) == 1  # the timeline; no geometry figure without a tracker


def test_a_tracker_without_character_state_says_so(capsys, tmp_path):
    session = write_session(
        tmp_path / "s",
        [ev(1.0, "blink", Source.AUTO), ev(10.0, "session_end", Source.SYSTEM)],
        tracker="t\tx\ty\tz\n0.0\t0.0\t1.6\t1.2\n",
    )
    status, _, _ = report(capsys, session, tmp_path / "s.html")
    text = parse(tmp_path / "s.html").plain
    assert status == 0 and "6.0 /min" in text
    assert "n/a — no character_state in this session" in text


def test_the_output_is_not_overwritten_without_force(capsys, tmp_path):
    out = tmp_path / "report.html"
    out.write_text("keep me", encoding="utf-8")
    status, stdout, err = report(capsys, STORED, out)
    assert (status, stdout) == (1, "")
    assert err == [f"woz-app report: {out}: already exists (give --force to overwrite it)"]
    assert out.read_text(encoding="utf-8") == "keep me"
    status, _, err = report(capsys, STORED, out, "--force")
    assert (status, err) == (0, [])
    assert out.read_text(encoding="utf-8").startswith("<!DOCTYPE html>")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report.html"]  # no temporary left


def corrupt_log(folder: Path) -> Path:
    write_session(folder, [ev(1.0, "marker", text="a")])
    with (folder / "events.jsonl").open("a", encoding="utf-8") as f:
        f.write("{not json\n" + ev(2.0, "marker", text="b").to_json_line() + "\n")
    return folder


ERRORS = [
    pytest.param(lambda tmp: tmp / "nowhere", "nowhere: no such session folder", id="missing"),
    pytest.param(
        lambda tmp: (tmp / "file.txt", (tmp / "file.txt").write_text("x"))[0],
        "file.txt: not a folder",
        id="not-a-folder",
    ),
    pytest.param(
        lambda tmp: (tmp / "empty", (tmp / "empty").mkdir())[0], "session.json", id="no-json"
    ),
    pytest.param(lambda tmp: corrupt_log(tmp / "bad"), "events.jsonl:2", id="corrupt-log"),
    pytest.param(
        lambda tmp: write_session(tmp / "trk", [ev(1.0, "blink")], tracker="t\tx\n0.0\n1\t2\t3\n"),
        "tracker.tsv:2",
        id="corrupt-tracker",
    ),
]


@pytest.mark.parametrize(("make", "needle"), ERRORS)
def test_bad_sessions_exit_1_with_one_line_naming_the_file(capsys, tmp_path, make, needle):
    session = make(tmp_path)
    out = tmp_path / "out.html"
    status, stdout, err = report(capsys, session, out)
    assert (status, stdout) == (1, "")
    assert len(err) == 1 and err[0].startswith("woz-app report: ") and needle in err[0], err
    assert not out.exists()


@pytest.mark.parametrize(
    ("target", "needle"),
    [
        pytest.param("no/such/dir/r.html", "no such folder", id="missing-folder"),
        pytest.param(".", "is a folder", id="a-folder"),
    ],
)
def test_bad_outputs_exit_1(capsys, tmp_path, monkeypatch, target, needle):
    monkeypatch.chdir(tmp_path)
    status, _, err = report(capsys, STORED, Path(target), "--force")
    assert status == 1 and len(err) == 1 and needle in err[0], err


def test_a_crashed_session_says_its_log_is_incomplete(capsys, tmp_path):
    session = write_session(
        tmp_path / "crash",
        [
            ev(0.0, "session_start", Source.SYSTEM),
            ev(1.0, "blink", Source.AUTO),
            ev(30.0, "blink", Source.AUTO),
        ],
    )
    meta = json.loads((session / "session.json").read_text(encoding="utf-8"))
    del meta["duration_s"]  # never closed
    (session / "session.json").write_text(json.dumps(meta), encoding="utf-8")
    with (session / "events.jsonl").open("a", encoding="utf-8") as f:
        f.write('{"t": 31.0, "type": "bl')  # the line being written when it died
    status, _, err = report(capsys, session, tmp_path / "crash.html")
    text = parse(tmp_path / "crash.html").plain
    assert (status, err) == (0, [])
    assert "The log is incomplete" in text
    assert "30.0 s" in text and "4.0 /min" in text  # 2 blinks in 30 s (up to the last event)
