"""Scenario files: the format, each problem as one exact line, interpolation and intervals."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from woz_app.behaviour.automatic import ParameterError, ParameterSpec
from woz_app.control.scenario import (
    Intervals,
    ParticipantPath,
    Scenario,
    ScenarioError,
    ScenarioParameter,
    ScenarioUtterance,
    check_scenario,
    interpolate_path,
    load_scenario,
    parse_scenario,
)
from woz_app.errors import InputFileError, InputLimitError
from woz_app.limits import Limits

REPO = Path(__file__).resolve().parents[2]
F = "scenario.json"


def test_a_full_scenario_is_read() -> None:
    s = parse_scenario(
        {
            "description": "a test",
            "participant": {
                "id": "P07",
                "path": [[0, 0, 1.6, 3], [2, 0.5, 1.6, 1.2], [2, 1, 1.6, 1.2]],
                "absent": [[5, 6]],
            },
            "speaking": [[1, 2.5], [2.5, 4]],
            "utterances": [[0.5, "greet_hello"], [0.5, "bc_yeah"]],
            "parameters": [[0, "proxemics.target_distance", 1.2], [30, "blink.rate_per_min", 20]],
        },
        F,
    )
    assert s == Scenario(
        F,
        path=((0.0, 0.0, 1.6, 3.0), (2.0, 0.5, 1.6, 1.2), (2.0, 1.0, 1.6, 1.2)),
        speaking=((1.0, 2.5), (2.5, 4.0)),
        utterances=(ScenarioUtterance(0.5, "greet_hello", 0), ScenarioUtterance(0.5, "bc_yeah", 1)),
        parameters=(
            ScenarioParameter(0.0, "proxemics.target_distance", 1.2, 0),
            ScenarioParameter(30.0, "blink.rate_per_min", 20.0, 1),
        ),
        absent=((5.0, 6.0),),
        participant="P07",
        description="a test",
    )
    assert s.participant_id == "P07"


def test_every_key_is_optional() -> None:
    s = parse_scenario({}, F)
    assert (s.path, s.speaking, s.utterances, s.parameters, s.absent) == ((),) * 5
    assert s.participant_id == "sim"
    assert parse_scenario({"participant": {}}, F).path == ()


def _path(*entries: object) -> dict[str, object]:
    return {"participant": {"path": list(entries)}}


P0 = [0, 0, 1.6, 2]

BAD = [
    ([], "scenario.json: the scenario must be a JSON object"),
    ("x", "scenario.json: the scenario must be a JSON object"),
    (
        {"speeking": []},
        "scenario.json: unknown key 'speeking' "
        "(expected participant, speaking, utterances, parameters, description)",
    ),
    (
        {"participant": []},
        'scenario.json: participant: must be an object such as {"path": [[t, x, y, z], ...]}',
    ),
    (
        {"participant": {"pth": []}},
        "scenario.json: participant: unknown key 'pth' (expected path, id, absent)",
    ),
    (
        {"participant": {"path": {}}},
        "scenario.json: participant.path: must be a list of [t, x, y, z]",
    ),
    (_path([0, 0, 1.6]), "scenario.json: participant.path[0]: must be [t, x, y, z]"),
    (_path(P0, 5), "scenario.json: participant.path[1]: must be [t, x, y, z]"),
    (_path([-1, 0, 1.6, 2]), "scenario.json: participant.path[0]: t must be a finite number >= 0"),
    (_path(["0", 0, 1.6, 2]), "scenario.json: participant.path[0]: t must be a finite number >= 0"),
    (
        _path(P0, [1, 0, 1.6, 2], [2, 0, 1.6, 2], [1.5, 0, 1.6, 2]),
        "scenario.json: participant.path[3]: t must be a finite number >= the previous entry",
    ),
    (
        _path(P0, [True, 0, 1.6, 2]),
        "scenario.json: participant.path[1]: t must be a finite number >= the previous entry",
    ),
    (
        _path([0, None, 1.6, 2]),
        "scenario.json: participant.path[0]: x must be a finite number (metres)",
    ),
    (
        _path([0, 0, "1.6", 2]),
        "scenario.json: participant.path[0]: y must be a finite number (metres)",
    ),
    (
        _path([0, 0, 1.6, 1e400]),
        "scenario.json: participant.path[0]: z must be a finite number (metres)",
    ),
    (
        _path([0, 0, 1.6, 10**400]),
        "scenario.json: participant.path[0]: z must be a finite number (metres)",
    ),
    (
        {"participant": {"absent": [[2, 1]]}},
        "scenario.json: participant.absent[0]: t_end must be a finite number >= t_start",
    ),
    (
        {"participant": {"id": ""}},
        "scenario.json: participant.id: must be a non-empty string",
    ),
    (
        {"participant": {"id": 7}},
        "scenario.json: participant.id: must be a non-empty string",
    ),
    (
        {"participant": {"id": "///"}},
        "scenario.json: participant.id: has no characters usable in a folder name; use letters",
    ),
    ({"speaking": "1-2"}, "scenario.json: speaking: must be a list of [t_start, t_end]"),
    ({"speaking": [[1, 2, 3]]}, "scenario.json: speaking[0]: must be [t_start, t_end]"),
    ({"speaking": [[1]]}, "scenario.json: speaking[0]: must be [t_start, t_end]"),
    ({"speaking": [[-0.1, 2]]}, "scenario.json: speaking[0]: t_start must be a finite number >= 0"),
    (
        {"speaking": [[1, 0.5]]},
        "scenario.json: speaking[0]: t_end must be a finite number >= t_start",
    ),
    (
        {"speaking": [[1, 3], [2, 4]]},
        "scenario.json: speaking[1]: "
        "t_start must be a finite number >= the previous interval's end",
    ),
    ({"utterances": {}}, 'scenario.json: utterances: must be a list of [t, "utterance_id"]'),
    ({"utterances": [["hi", 1]]}, "scenario.json: utterances[0]: t must be a finite number >= 0"),
    ({"utterances": [[1, "hi", 2]]}, 'scenario.json: utterances[0]: must be [t, "utterance_id"]'),
    (
        {"utterances": [[1, ""]]},
        "scenario.json: utterances[0]: the utterance id must be a non-empty string",
    ),
    (
        {"utterances": [[1, 5]]},
        "scenario.json: utterances[0]: the utterance id must be a non-empty string",
    ),
    (
        {"utterances": [[2, "a"], [1, "b"]]},
        "scenario.json: utterances[1]: t must be a finite number >= the previous entry",
    ),
    ({"parameters": [[0, "x"]]}, 'scenario.json: parameters[0]: must be [t, "name", value]'),
    (
        {"parameters": [[0, "target_distance", 1]]},
        'scenario.json: parameters[0]: the name must be "<behaviour>.<parameter>"',
    ),
    (
        {"parameters": [[0, "proxemics.", 1]]},
        'scenario.json: parameters[0]: the name must be "<behaviour>.<parameter>"',
    ),
    (
        {"parameters": [[0, " blink.rate_per_min", 1]]},
        'scenario.json: parameters[0]: the name must be "<behaviour>.<parameter>"',
    ),
    (
        {"parameters": [[0, "blink.rate_per_min", "20"]]},
        "scenario.json: parameters[0]: the value of 'blink.rate_per_min' must be a finite number",
    ),
    (
        {"parameters": [[0, "blink.enabled", False]]},
        "scenario.json: parameters[0]: the value of 'blink.enabled' must be a finite number",
    ),
    (
        {"parameters": [[5, "a.b", 1], [4, "a.b", 2]]},
        "scenario.json: parameters[1]: t must be a finite number >= the previous entry",
    ),
    ({"description": 3}, "scenario.json: description: must be a string"),
]


@pytest.mark.parametrize(("data", "message"), BAD)
def test_each_problem_is_one_exact_line(data, message) -> None:
    with pytest.raises(ScenarioError) as info:
        parse_scenario(data, F)
    assert str(info.value) == message


LIMITED = Limits(max_duration_s=100.0, max_coordinate=50.0, max_scenario_entries=5)


@pytest.mark.parametrize(
    ("data", "message"),
    [
        (
            _path([101, 0, 1.6, 2]),
            "scenario.json: participant.path[0]: t is 101 s, more than the limit "
            "max_duration_s=100.0; raise it with WOZ_APP_LIMITS=max_duration_s=…",
        ),
        (
            _path([1, -51, 1.6, 2]),
            "scenario.json: participant.path[0]: x is -51, more than the limit "
            "max_coordinate=50.0; raise it with WOZ_APP_LIMITS=max_coordinate=…",
        ),
        (
            {"speaking": [[0, 1], [1, 2], [2, 3]], "utterances": [[0, "a"]] * 3},
            "scenario.json: the scenario has more than 5 entries, more than the limit "
            "max_scenario_entries=5; raise it with WOZ_APP_LIMITS=max_scenario_entries=…",
        ),
    ],
)
def test_limits_are_named_with_how_to_raise_them(data, message) -> None:
    with pytest.raises(InputLimitError) as info:
        parse_scenario(data, F, limits=LIMITED)
    assert str(info.value) == message


# ------------------------------------------------------------------------------ files


def test_a_file_is_read_and_named_as_given(tmp_path: Path) -> None:
    path = tmp_path / "s.json"
    path.write_text(json.dumps({"speaking": [[1, 2]]}), encoding="utf-8")
    s = load_scenario(path)
    assert s.file == str(path) and s.speaking == ((1.0, 2.0),)
    path.write_bytes(b"\xef\xbb\xbf" + json.dumps({"speaking": [[1, 2]]}).encode())  # a BOM
    assert load_scenario(path).speaking == ((1.0, 2.0),)


@pytest.mark.parametrize(
    ("content", "error", "message"),
    [
        (b"{", ScenarioError, "s.json: not valid JSON (Expecting property name enclosed in"),
        (
            b'{"speaking": [[NaN, 1]]}',
            ScenarioError,
            "s.json: not valid JSON (non-finite number NaN)",
        ),
        (
            b"\xff\xfe\x00",
            InputFileError,
            "s.json: the scenario file is not UTF-16-LE text (invalid byte at offset 2)",
        ),
        (b"[" * 100 + b"]" * 100, InputLimitError, "s.json: the scenario file nests deeper"),
    ],
)
def test_unreadable_files_fail_with_one_line(tmp_path: Path, content, error, message) -> None:
    path = tmp_path / "s.json"
    path.write_bytes(content)
    with pytest.raises(error) as info:
        load_scenario(path)
    assert str(info.value).startswith(str(tmp_path / message))
    assert "\n" not in str(info.value)


def test_a_missing_file(tmp_path: Path) -> None:
    with pytest.raises(InputFileError, match="no such scenario file"):
        load_scenario(tmp_path / "nope.json")


def test_brackets_are_counted_before_parsing(tmp_path: Path) -> None:
    path = tmp_path / "s.json"
    path.write_text(json.dumps({"speaking": [[k, k + 0.5] for k in range(20)]}))
    with pytest.raises(
        InputLimitError, match="has up to 22 entries, more than the limit max_scenario_entries=5"
    ):
        load_scenario(path, limits=LIMITED)


@pytest.mark.parametrize("name", ["conversation.json", "proxemics_change.json"])
def test_the_shipped_scenarios_are_valid(name: str) -> None:
    s = load_scenario(REPO / "scenarios" / name)
    assert s.path and s.speaking and s.utterances and s.description
    assert s.path[-1][0] >= 60.0


# ------------------------------------------------------------------------------ interpolation

PATH = ((1.0, 0.0, 1.6, 3.0), (3.0, 2.0, 1.6, 1.0), (3.0, 4.0, 1.0, 1.0), (5.0, 4.0, 2.0, 1.0))


@pytest.mark.parametrize(
    ("t", "expected"),
    [
        (-5.0, (0.0, 1.6, 3.0)),  # held before the first entry
        (1.0, (0.0, 1.6, 3.0)),
        (2.0, (1.0, 1.6, 2.0)),  # linear
        (2.5, (1.5, 1.6, 1.5)),
        (3.0, (4.0, 1.0, 1.0)),  # two entries at 3 s: a jump, the later one wins
        (4.0, (4.0, 1.5, 1.0)),
        (5.0, (4.0, 2.0, 1.0)),
        (99.0, (4.0, 2.0, 1.0)),  # held after the last entry
    ],
)
def test_the_path_is_linear_between_entries_and_held_outside(t, expected) -> None:
    assert interpolate_path(PATH, t) == pytest.approx(expected)
    assert ParticipantPath(PATH).at(t) == pytest.approx(expected)


def test_an_empty_path_has_no_position() -> None:
    assert interpolate_path((), 1.0) is None
    assert interpolate_path(((2.0, 1.0, 1.6, 1.0),), 0.0) == (1.0, 1.6, 1.0)
    with pytest.raises(ValueError, match="at least one entry"):
        ParticipantPath(())


@pytest.mark.parametrize(
    ("t", "inside"),
    [
        (0.5, False),
        (1.0, True),
        (1.9, True),
        (2.0, True),
        (2.5, True),
        (3.0, False),
        (4.0, False),
        (5.0, True),
        (5.5, False),
        (100.0, False),
    ],
)
def test_intervals_contain_their_start_not_their_end(t, inside) -> None:
    intervals = Intervals(((1.0, 2.0), (2.0, 3.0), (4.0, 4.0), (5.0, 5.5)))
    assert intervals.contains(t) is inside


# ------------------------------------------------------------------------------ run-time checks

SPECS = {"proxemics.target_distance": ParameterSpec("target_distance", "", 0.3, 5.0, 1.2, "m")}


def _check_parameter(name: str, value: float) -> float:
    spec = SPECS.get(name)
    if spec is None:
        raise ParameterError(f"unknown parameter {name!r}; known parameters: {', '.join(SPECS)}")
    return spec.check(value, "proxemics")


def _problem(uid: str) -> str:
    return "" if uid == "greet_hello" else f"there is no utterance {uid!r} in utterances/demo"


@pytest.mark.parametrize(
    ("data", "message"),
    [
        (
            {
                "parameters": [[0, "proxemics.target_distance", 1.2]],
                "utterances": [[1, "greet_hello"]],
            },
            None,
        ),
        (
            {"parameters": [[0, "proxemics.target_distance", 1], [1, "blink.rate", 3]]},
            "scenario.json: parameters[1]: unknown parameter 'blink.rate'; "
            "known parameters: proxemics.target_distance",
        ),
        (
            {"parameters": [[0, "proxemics.target_distance", 9]]},
            "scenario.json: parameters[0]: proxemics.target_distance must be between 0.3 and 5 m, "
            "got 9.0",
        ),
        (
            {"utterances": [[0, "greet_hello"], [3, "greet_helo"]]},
            "scenario.json: utterances[1]: there is no utterance 'greet_helo' in utterances/demo",
        ),
    ],
)
def test_names_are_checked_against_the_behaviour_and_library(data, message) -> None:
    scenario = parse_scenario(data, F)
    if message is None:
        check_scenario(scenario, _check_parameter, _problem)
        return
    with pytest.raises(ScenarioError) as info:
        check_scenario(scenario, _check_parameter, _problem)
    assert str(info.value) == message
