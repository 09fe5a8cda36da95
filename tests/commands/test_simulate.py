"""``woz-app simulate``: the shipped scenarios run into session folders, deterministically."""

from __future__ import annotations

import io
import json
from pathlib import Path

import pytest

from tests.control.automatic_fakes import fake_tags
from woz_app.cli import main
from woz_app.commands.simulate import SimulateOptions, simulate
from woz_app.control.scenario import load_scenario
from woz_app.session import file_sha256, load_session

pytestmark = pytest.mark.audio  # the audio engine, on a hand-stepped null backend

REPO = Path(__file__).resolve().parents[2]
CONVERSATION = REPO / "scenarios" / "conversation.json"
PROXEMICS = REPO / "scenarios" / "proxemics_change.json"


def _events(folder: Path) -> list[dict]:
    return [json.loads(line) for line in (folder / "events.jsonl").read_text().splitlines()]


def _one_session(out: Path) -> Path:
    folders = [p for p in out.iterdir() if p.is_dir()]
    assert len(folders) == 1, folders
    return folders[0]


def _tsv(path: Path) -> list[list[str]]:
    return [line.split("\t") for line in path.read_text().splitlines()]


# ------------------------------------------------------------------------------ the command


def test_the_conversation_runs_into_a_session_folder(tmp_path: Path, capsys) -> None:
    status = main(
        ["simulate", "--scenario", str(CONVERSATION), "--seconds", "12", "--out", str(tmp_path)]
    )
    out = capsys.readouterr()
    assert status == 0, out.err
    folder = _one_session(tmp_path)
    lines = out.out.splitlines()
    assert lines[0] == f"wrote {folder}"
    assert lines[1].startswith("simulated 12 s in ") and "× real time" in lines[1]
    assert out.err == ""  # no terminal: no progress bar

    meta = json.loads((folder / "session.json").read_text())
    assert meta["participant"] == "sim-conversation" and folder.name.endswith("_sim-conversation")
    assert meta["condition"] == "simulate"
    assert meta["scenario"] == {"path": str(CONVERSATION), "sha256": file_sha256(CONVERSATION)}
    assert meta["seed"] == 7  # the bundled behaviour file's own seed
    assert meta["behaviour"]["path"].endswith("behaviour.xml") and meta["utterances"]["sha256"]
    assert meta["duration_s"] == 12.0 and meta["log_complete"] is True

    events = _events(folder)
    assert events[0]["type"] == "session_start" and events[0]["t"] == 0.0
    assert events[-1] == {
        "t": 12.0,
        "type": "session_end",
        "source": "system",
        "reason": "simulation_end",
    }
    # character_state at exact ticks k/10 s, 10 Hz
    states = [e["t"] for e in events if e["type"] == "character_state"]
    assert states == [k / 10 for k in range(121)]
    # the scenario's participant: untracked for 1 s, then tracked every frame as they walk up
    tracker = _tsv(folder / "tracker.tsv")
    assert tracker[0] == ["t", "x", "y", "z", "qx", "qy", "qz", "qw"]
    assert len(tracker) - 1 == 12 * 90 + 1 - 90
    assert [float(c) for c in tracker[1][:4]] == [1.0, 0.0, 1.62, 3.5]
    assert [float(c) for c in tracker[451][:4]] == pytest.approx([6.0, 0.0, 1.62, 1.3])
    mic = _tsv(folder / "mic.tsv")
    assert mic[0] == ["t", "level_db", "voice", "speaking", "noise_floor_db"]
    assert {row[3] for row in mic[1:]} == {"0"}
    # greet_hello at 6.5 s plays with its real audio timing
    trigger = next(e for e in events if e["type"] == "utterance_trigger")
    start = next(e for e in events if e["type"] == "utterance_start")
    end = next(e for e in events if e["type"] == "utterance_end")
    assert (trigger["id"], trigger["t"]) == ("greet_hello", 6.5)
    assert start["id"] == "greet_hello" and 0.0 < start["t"] - 6.5 <= 0.0201
    assert end["reason"] == "finished"
    assert end["t"] - start["t"] == pytest.approx(start["audio_s"], abs=0.011)
    # the same folder format a live session has: the session reader takes it
    loaded = load_session(folder)
    assert len(loaded.events) == len(events)


def test_the_same_seed_gives_the_same_events(tmp_path: Path) -> None:
    runs = []
    for name in ("a", "b"):
        result = simulate(
            SimulateOptions(CONVERSATION, 15.0, tmp_path / name, seed=3),
            progress_stream=io.StringIO(),
        )
        runs.append(result.folder)
    a, b = runs
    assert (a / "events.jsonl").read_bytes() == (b / "events.jsonl").read_bytes()
    assert (a / "tracker.tsv").read_bytes() == (b / "tracker.tsv").read_bytes()
    assert json.loads((a / "session.json").read_text())["seed"] == 3
    kinds = {e["type"] for e in _events(a)}
    assert {"utterance_start", "utterance_end", "participant_speaking"} <= kinds


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_a_progress_bar_is_drawn_on_a_terminal(tmp_path: Path) -> None:
    stream = Terminal()
    result = simulate(SimulateOptions(CONVERSATION, 3.0, tmp_path), progress_stream=stream)
    text = stream.getvalue()
    assert "[##############################] 3/3 simulated seconds" in text
    assert text.endswith("\n")
    assert result.frames == 3 * 90 + 1 and result.speed > 0


# ------------------------------------------------------------------------------ with behaviours

FAKE_BEHAVIOUR = """<?xml version="1.0" encoding="utf-8"?>
<Behaviour version="1" seed="5">
  <Add name="main">
    <Probe/>
    <FakeProxemics/>
  </Add>
</Behaviour>
"""


def test_proxemics_changes_reach_the_behaviour_at_their_times(tmp_path: Path) -> None:
    behaviour = tmp_path / "behaviour.xml"
    behaviour.write_text(FAKE_BEHAVIOUR)
    probes: list = []
    result = simulate(
        SimulateOptions(PROXEMICS, 62.0, tmp_path / "out", behaviour=behaviour),
        tags=lambda decisions: fake_tags(decisions, probes=probes),
        progress_stream=io.StringIO(),
    )
    events = _events(result.folder)
    params = [
        (e["t"], e["name"], e["value"], e["source"]) for e in events if e["type"] == "parameter"
    ]
    assert params == [
        (0.0, "proxemics.target_distance", 1.2, "operator"),
        (30.0, "proxemics.target_distance", 2.0, "operator"),
        (60.0, "proxemics.target_distance", 0.8, "operator"),
    ]
    steps = [(e["t"], e["direction"], e["source"]) for e in events if e["type"] == "proxemic_step"]
    assert steps == [(30.0, "back", "auto"), (60.0, "forward", "auto")]
    meta = json.loads((result.folder / "session.json").read_text())
    assert meta["behaviour"]["path"] == str(behaviour) and meta["seed"] == 5

    # what the behaviour saw, frame by frame, against the scenario
    (probe,) = probes
    seen = dict(probe.seen)
    scenario = load_scenario(PROXEMICS)
    assert seen[0.0]["participant.position"] == pytest.approx((0.0, 1.62, 4.0))
    assert seen[2.5]["participant.position"] == pytest.approx((0.0, 1.62, 2.75))
    assert seen[40.0]["participant.position"] == pytest.approx((0.0, 1.62, 1.5))
    assert all(v["participant.present"] == 1.0 for v in seen.values())
    for t, values in seen.items():
        speaking = any(a <= t < b for a, b in scenario.speaking)
        assert values["participant.speaking"] == (1.0 if speaking else 0.0), t
    starts = [e["t"] for e in events if e["type"] == "utterance_start"]
    ends = [e["t"] for e in events if e["type"] == "utterance_end"]
    assert len(starts) == len(ends) == 4  # greet_hello, day_how, talk_travel, talk_free_time
    for t, values in seen.items():
        heard = any(a < t <= b for a, b in zip(starts, ends, strict=True))
        near_edge = any(abs(t - x) < 0.012 for x in [*starts, *ends])
        if not near_edge:
            assert values["character.speaking"] == (1.0 if heard else 0.0), t


def test_the_shipped_proxemics_scenario_runs_with_a_proxemics_behaviour(tmp_path: Path) -> None:
    behaviour = tmp_path / "behaviour.xml"
    behaviour.write_text(FAKE_BEHAVIOUR)
    result = simulate(
        SimulateOptions(PROXEMICS, 5.0, tmp_path / "out", behaviour=behaviour),
        tags=fake_tags,
        progress_stream=io.StringIO(),
    )
    names = {f.name for f in result.folder.iterdir()}
    assert {"session.json", "events.jsonl", "tracker.tsv", "mic.tsv"} <= names


# ------------------------------------------------------------------------------ bad input


def _scenario(tmp_path: Path, data: object) -> Path:
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    return path


@pytest.mark.parametrize(
    ("make", "extra", "expected"),
    [
        (lambda d: d / "nope.json", [], "{d}/nope.json: no such scenario file"),
        (
            lambda d: _scenario(d, {"speaking": [[2, 1]]}),
            [],
            "{d}/bad.json: speaking[0]: t_end must be a finite number >= t_start",
        ),
        (
            lambda d: _scenario(d, {"parameters": [[1, "nobody.thing", 1]]}),
            [],
            "{d}/bad.json: parameters[0]: unknown parameter 'nobody.thing'; known parameters: ",
        ),
        (
            lambda d: _scenario(d, {"utterances": [[1, "greet_hello"], [2, "nope"]]}),
            [],
            "{d}/bad.json: utterances[1]: there is no utterance 'nope' in ",
        ),
        (lambda d: CONVERSATION, ["--seconds", "0"], "--seconds must be a positive number"),
        (lambda d: CONVERSATION, ["--seconds", "nan"], "--seconds must be a positive number"),
        (lambda d: CONVERSATION, ["--seconds", "inf"], "--seconds must be a positive number"),
        (
            lambda d: CONVERSATION,
            ["--seconds", "1e6"],
            "--seconds 1e+06, more than the limit max_duration_s",
        ),
        (lambda d: CONVERSATION, ["--seed", "-1"], "--seed must be a whole number >= 0, got -1"),
        (lambda d: CONVERSATION, ["--character", "{d}/none"], "{d}/none: no such character"),
        (lambda d: CONVERSATION, ["--utterances", "{d}"], "{d}: no utterances.toml in this folder"),
    ],
)
def test_bad_input_exits_1_with_one_line_and_makes_no_session(
    tmp_path: Path, capsys, make, extra, expected
) -> None:
    scenario = make(tmp_path)
    out = tmp_path / "sessions"
    args = ["simulate", "--scenario", str(scenario), "--seconds", "2", "--out", str(out)]
    args += [a.replace("{d}", str(tmp_path)) for a in extra]
    assert main(args) == 1
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1
    assert err[0].startswith("woz-app simulate: " + expected.replace("{d}", str(tmp_path))), err
    assert not out.exists()


def test_an_output_path_that_is_a_file(tmp_path: Path, capsys) -> None:
    out = tmp_path / "file"
    out.write_text("x")
    args = ["simulate", "--scenario", str(CONVERSATION), "--seconds", "1", "--out", str(out)]
    assert main(args) == 1
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith(
        "woz-app simulate: cannot create the sessions folder"
    )
