"""``woz-app replay SESSION [--check]``: a simulated session re-runs to the same character_state.

The command end to end (simulate, then replay the folder), the hash checks on the files the
session read, hand-edited logs reported at their first divergence, the honest refusal of live
desk sessions, bad folders; and :func:`woz_app.session.replay_check.compare_states` as a table.
"""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from woz_app.cli import main
from woz_app.commands.simulate import SimulateOptions, simulate
from woz_app.session import Event, Source
from woz_app.session.replay_check import TOLERANCE, compare_states

pytestmark = pytest.mark.audio  # simulate runs the audio engine on a hand-stepped null backend

REPO = Path(__file__).resolve().parents[2]
CONVERSATION = REPO / "scenarios" / "conversation.json"
ADA = REPO / "characters" / "ada"


def _simulate(out: Path, scenario: Path = CONVERSATION, seconds: float = 2.0, **kw) -> Path:
    return simulate(SimulateOptions(scenario, seconds, out, **kw)).folder


def _replay(capsys, *args: str) -> tuple[int, list[str], list[str]]:
    status = main(["replay", *args])
    out = capsys.readouterr()
    return status, out.out.splitlines(), out.err.splitlines()


def _lines(folder: Path) -> list[dict]:
    return [json.loads(x) for x in (folder / "events.jsonl").read_text().splitlines()]


def _write_lines(folder: Path, events: list[dict]) -> None:
    text = "".join(json.dumps(e, ensure_ascii=False) + "\n" for e in events)
    (folder / "events.jsonl").write_text(text, encoding="utf-8")


@pytest.fixture(scope="module")
def session(tmp_path_factory) -> Path:
    """A 2 s simulated conversation (read-only: tests that edit it copy it)."""
    return _simulate(tmp_path_factory.mktemp("sim"))


def _copy(session: Path, tmp_path: Path) -> Path:
    return Path(shutil.copytree(session, tmp_path / session.name))


# ------------------------------------------------------------------------------ the command


def test_a_simulated_session_replays_with_no_divergence(session: Path, tmp_path, capsys) -> None:
    before = sorted(session.parent.iterdir())
    status, out, err = _replay(capsys, str(session), "--check")
    assert (status, err) == (0, [])
    assert out == ["replay: 21 states, max difference 0, 0 divergences"]
    assert sorted(session.parent.iterdir()) == before  # --check alone writes no session folder


def test_without_check_the_replay_is_written_into_out(session: Path, tmp_path, capsys) -> None:
    status, out, err = _replay(capsys, str(session), "--out", str(tmp_path))
    assert (status, err) == (0, [])
    (made,) = tmp_path.iterdir()
    assert out[0] == f"wrote {made}" and out[1].startswith("replayed 2 s in ")

    def states(folder: Path) -> list[dict]:
        return [e for e in _lines(folder) if e["type"] == "character_state"]

    assert states(made) == states(session) and len(states(made)) == 21
    kinds = [e["type"] for e in _lines(made)]
    assert kinds == [e["type"] for e in _lines(session)]  # the whole log, not only the states


def test_check_with_out_keeps_the_replayed_folder(session: Path, tmp_path, capsys) -> None:
    status, out, _ = _replay(capsys, str(session), "--check", "--out", str(tmp_path))
    assert status == 0 and out[1] == "replay: 21 states, max difference 0, 0 divergences"
    assert len(list(tmp_path.iterdir())) == 1


def test_out_is_required_without_check(session: Path, capsys) -> None:
    status, out, err = _replay(capsys, str(session))
    assert status == 1 and out == []
    assert err == [
        "woz-app replay: --out DIR is required without --check (the replayed session goes there)"
    ]


def test_a_relative_scenario_path_resolves_where_simulate_ran(
    tmp_path: Path, capsys, monkeypatch
) -> None:
    run_dir = tmp_path / "lab"
    run_dir.mkdir()
    shutil.copy(CONVERSATION, run_dir / "talk.json")
    monkeypatch.chdir(run_dir)
    folder = _simulate(Path("out"), Path("talk.json"), 1.0)
    meta = json.loads((run_dir / folder / "session.json").read_text())
    assert meta["scenario"]["path"] == "talk.json"  # as typed
    monkeypatch.chdir(tmp_path)  # elsewhere: the files list says where it ran
    status, out, err = _replay(capsys, str(run_dir / folder), "--check")
    assert (status, err) == (0, [])
    assert out == ["replay: 11 states, max difference 0, 0 divergences"]


# ------------------------------------------------------------------------------ hashes


def test_a_changed_scenario_is_detected_by_its_hash(tmp_path: Path, capsys) -> None:
    scenario = tmp_path / "scenario.json"
    shutil.copy(CONVERSATION, scenario)
    folder = _simulate(tmp_path / "out", scenario, 1.0)
    scenario.write_text(scenario.read_text().replace('"speaking"', ' "speaking"', 1))
    status, out, err = _replay(capsys, str(folder), "--check")
    assert status == 1 and out == [] and len(err) == 1
    assert err[0].startswith(f"woz-app replay: {scenario}: scenario file: hash no longer matches")


def test_a_missing_scenario_is_named(tmp_path: Path, capsys) -> None:
    scenario = tmp_path / "scenario.json"
    shutil.copy(CONVERSATION, scenario)
    folder = _simulate(tmp_path / "out", scenario, 1.0)
    scenario.unlink()
    status, _, err = _replay(capsys, str(folder), "--check")
    assert status == 1 and len(err) == 1
    assert err[0] == (
        f"woz-app replay: {scenario}: the scenario file the session ran with is not found"
    )


@pytest.mark.parametrize(
    ("name", "role"),
    [
        ("behaviour.xml", "behaviour"),
        ("clips/idle.clip.json", "clip"),
        ("character.toml", "character"),
    ],
)
def test_a_changed_character_file_is_detected_by_its_hash(
    tmp_path: Path, capsys, name: str, role: str
) -> None:
    ada = Path(shutil.copytree(ADA, tmp_path / "ada"))
    folder = _simulate(tmp_path / "out", CONVERSATION, 1.0, character=ada)
    with (ada / name).open("a", encoding="utf-8") as fh:
        fh.write("\n")  # same meaning, other bytes: the hash tells
    status, out, err = _replay(capsys, str(folder), "--check")
    assert status == 1 and out == [] and len(err) == 1
    assert err[0].startswith(f"woz-app replay: {ada / name}: {role} file: hash no longer matches")


def test_a_deleted_clip_is_named_with_its_role(tmp_path: Path, capsys) -> None:
    ada = Path(shutil.copytree(ADA, tmp_path / "ada"))
    folder = _simulate(tmp_path / "out", CONVERSATION, 1.0, character=ada)
    (ada / "clips" / "idle.clip.json").unlink()
    status, _, err = _replay(capsys, str(folder), "--check")
    assert status == 1 and len(err) == 1
    assert err[0].startswith(
        f"woz-app replay: {ada / 'clips' / 'idle.clip.json'}: clip file is missing or not a "
        "regular file; hash no longer matches"
    )


# ------------------------------------------------------------------------------ divergences


def _edit(events: list[dict], t: float, name: str, index: int | None, delta: float) -> None:
    (event,) = [e for e in events if e["type"] == "character_state" and e["t"] == t]
    if index is None:
        event[name] = round(event[name] + delta, 6)
    else:
        event[name][index] = round(event[name][index] + delta, 6)


@pytest.mark.parametrize(
    ("t", "name", "index", "delta"),
    [
        (1.3, "gaze", 0, 0.01),
        (0.7, "root", 2, -0.002),
        (1.8, "heading_deg", None, 0.5),
        (0.0, "facing", 1, 1e-5),
    ],
)
def test_a_hand_edited_state_is_the_first_divergence(
    session: Path, tmp_path: Path, capsys, t: float, name: str, index: int | None, delta: float
) -> None:
    folder = _copy(session, tmp_path)
    events = _lines(folder)
    before = next(e for e in events if e["type"] == "character_state" and e["t"] == t)[name]
    before = before if index is None else before[index]
    _edit(events, t, name, index, delta)
    _edit(events, 2.0, "gaze", 1, 0.05)  # a later one: counted, not the first
    _write_lines(folder, events)
    status, out, err = _replay(capsys, str(folder), "--check")
    assert status == 1
    (summary,) = out
    assert summary.startswith("replay: 21 states, max difference ")
    assert summary.endswith(", 2 divergences")
    assert float(summary.split("max difference ")[1].split(",")[0]) == pytest.approx(
        0.5 if name == "heading_deg" else 0.05, rel=1e-3
    )
    (line,) = err
    prefix = f"woz-app replay: {folder / 'events.jsonl'}: first divergence at t={t:g} s: {name} "
    assert line.startswith(prefix), line
    assert f"(difference {abs(delta):.3g})" in line
    assert repr(before) in line.split("replayed")[1]  # the replayed value is the original one


def test_a_change_within_the_tolerance_is_no_divergence(
    session: Path, tmp_path: Path, capsys
) -> None:
    folder = _copy(session, tmp_path)
    events = _lines(folder)
    (event,) = [e for e in events if e["type"] == "character_state" and e["t"] == 1.0]
    event["gaze"][0] = event["gaze"][0] + 5e-7
    _write_lines(folder, events)
    status, out, _ = _replay(capsys, str(folder), "--check")
    assert status == 0
    (summary,) = out
    assert summary.startswith("replay: 21 states, max difference 5e-07")
    assert summary.endswith(", 0 divergences")


def test_a_dropped_state_shifts_the_times(session: Path, tmp_path: Path, capsys) -> None:
    folder = _copy(session, tmp_path)
    events = [e for e in _lines(folder) if not (e["type"] == "character_state" and e["t"] == 1.5)]
    _write_lines(folder, events)
    status, out, err = _replay(capsys, str(folder), "--check")
    assert status == 1 and out[0].startswith("replay: 21 states, ")
    assert err[0].endswith(
        "first divergence at t=1.6 s: t logged 1.6, replayed 1.5 (difference 0.1)"
    )


# ------------------------------------------------------------------------------ refusals


def test_a_live_session_is_refused_honestly(session: Path, tmp_path: Path, capsys) -> None:
    folder = _copy(session, tmp_path)
    meta = json.loads((folder / "session.json").read_text())
    del meta["simulate"]
    (folder / "session.json").write_text(json.dumps(meta))
    status, out, err = _replay(capsys, str(folder), "--check")
    assert status == 1 and out == []
    assert err == [
        f'woz-app replay: {folder / "session.json"}: a live desk session (no "simulate" '
        "settings); replaying live sessions is not built yet, only sessions written by "
        "woz-app simulate"
    ]


def _meta_edit(key: str, value: object):
    def edit(meta: dict) -> None:
        meta[key] = value

    return edit


@pytest.mark.parametrize(
    ("damage", "expected"),
    [
        (lambda f: shutil.rmtree(f), "{f}: not a session folder (no such folder)"),
        (lambda f: (f / "session.json").unlink(), "{f}/session.json"),
        (lambda f: (f / "events.jsonl").unlink(), "{f}/events.jsonl"),
        (
            lambda f: (f / "session.json").write_text("{not json"),
            "{f}/session.json: not valid JSON",
        ),
        (_meta_edit("simulate", "yes"), "{f}/session.json: simulate is not an object"),
        (
            _meta_edit("simulate", {"seconds": -2}),
            "{f}/session.json: simulate.seconds is not a positive number",
        ),
        (
            _meta_edit("simulate", {"seconds": 2, "rate_hz": 60}),
            "{f}/session.json: simulate.rate_hz is 60; this woz-app simulates at 90 Hz",
        ),
        (
            _meta_edit("simulate", {"seconds": 1e9}),
            "{f}/session.json: simulate.seconds is 1e+09, more than the limit max_duration_s=",
        ),
        (_meta_edit("seed", "7"), "{f}/session.json: seed is not a whole number >= 0"),
        (_meta_edit("files", [{"path": "x"}]), "{f}/session.json: files[0] is not a {path"),
        (_meta_edit("scenario", None), "{f}/session.json: no scenario recorded"),
        (_meta_edit("behaviour", {"path": 3}), "{f}/session.json: behaviour is not a {path"),
    ],
)
def test_bad_folders_exit_1_with_one_line(
    session: Path, tmp_path: Path, capsys, damage, expected: str
) -> None:
    folder = _copy(session, tmp_path)
    if isinstance(damage, type(_meta_edit)) and damage.__name__ == "edit":
        meta = json.loads((folder / "session.json").read_text())
        damage(meta)
        (folder / "session.json").write_text(json.dumps(meta))
    else:
        damage(folder)
    status, out, err = _replay(capsys, str(folder), "--check")
    assert status == 1 and out == [] and len(err) == 1, err
    assert err[0].startswith("woz-app replay: " + expected.replace("{f}", str(folder))), err[0]


def test_a_file_that_is_not_a_folder(tmp_path: Path, capsys) -> None:
    path = tmp_path / "session.json"
    path.write_text("{}")
    status, _, err = _replay(capsys, str(path), "--check")
    assert status == 1 and err == [f"woz-app replay: {path}: not a session folder (not a folder)"]


# ------------------------------------------------------------------------------ compare_states


def _state(
    t: float, root=(0.0, 0.0, 0.0), heading=0.0, facing=(0.0, 0.0, 1.0), gaze=(0.0, 0.0, 1.0)
):
    fields = {
        "root": list(root),
        "heading_deg": heading,
        "facing": list(facing),
        "gaze": list(gaze),
    }
    return Event(t, "character_state", Source.AUTO, fields)


A = [_state(k / 10, root=(k * 0.01, 0.0, 0.0)) for k in range(5)]


@pytest.mark.parametrize(
    ("replayed", "divergences", "first"),
    [
        (A, 0, None),
        (A[:3], 2, (3, 0.3, "state")),
        ([*A, _state(0.5)], 1, (5, 0.5, "state")),
        ([*A[:2], _state(0.2, root=(0.02, 0.0, 1e-5)), *A[3:]], 1, (2, 0.2, "root")),
        ([*A[:1], _state(0.1, root=(0.01, 0, 0), gaze=(0, 1, 0)), *A[2:]], 1, (1, 0.1, "gaze")),
        ([_state(0.05), *A[1:]], 1, (0, 0.0, "t")),  # t before fields
        (
            [*A[:4], Event(0.4, "character_state", Source.AUTO, {"root": [0.04, 0, 0]})],
            1,
            (4, 0.4, "heading_deg"),
        ),
        (
            [*A[:4], _state(0.4, root=(0.04, 0.0, 0.0), heading=math.nan)],
            1,
            (4, 0.4, "heading_deg"),
        ),
        ([*A[:4], _state(0.4, root=(0.04, 0.0), heading=0.0)], 1, (4, 0.4, "root")),  # type: ignore[arg-type]
        ([Event(0.0, "blink", Source.AUTO, {}), *A], 0, None),  # other types are skipped
    ],
)
def test_compare_states_table(replayed, divergences: int, first) -> None:
    result = compare_states(A, replayed)
    assert result.divergences == divergences and result.equal == (divergences == 0)
    assert result.states == max(len(A), sum(e.type == "character_state" for e in replayed))
    if first is None:
        assert result.first is None and result.max_difference == 0.0
    else:
        assert result.first is not None
        assert (result.first.index, result.first.t, result.first.field) == first


def test_compare_states_rejects_a_bad_tolerance() -> None:
    for bad in (-1e-9, math.inf, math.nan):
        with pytest.raises(ValueError, match="tolerance must be a finite number >= 0"):
            compare_states(A, A, tolerance=bad)


def test_a_value_that_is_not_a_number_is_named_not_quoted() -> None:
    text = Event(0.2, "character_state", Source.AUTO, {**A[2].fields, "gaze": "secret words"})
    result = compare_states([*A[:2], text, *A[3:]], A)
    assert result.first is not None and result.first.field == "gaze"
    assert result.first.describe() == "t=0.2 s: gaze logged a string, replayed [0.0, 0.0, 1.0]"


def test_a_missing_state_is_described() -> None:
    result = compare_states(A[:4], A)
    assert result.first is not None
    assert result.first.describe() == "t=0.4 s: the log has no character_state #5 (the other has)"


@given(
    k=st.integers(0, 4),
    field=st.sampled_from(["root", "gaze", "facing"]),
    axis=st.integers(0, 2),
    delta=st.floats(-1.0, 1.0, allow_nan=False),
)
def test_a_perturbation_diverges_exactly_when_above_the_tolerance(k, field, axis, delta) -> None:
    values = list(A[k].fields[field])  # type: ignore[arg-type]
    values[axis] = float(values[axis]) + delta
    changed = Event(A[k].t, "character_state", Source.AUTO, {**A[k].fields, field: values})
    result = compare_states(A, [*A[:k], changed, *A[k + 1 :]])
    moved = abs(values[axis] - float(A[k].fields[field][axis]))  # type: ignore[index]
    assert result.max_difference == moved
    assert result.divergences == (1 if moved > TOLERANCE else 0)
    if moved > TOLERANCE:
        assert result.first is not None and (result.first.index, result.first.field) == (k, field)
