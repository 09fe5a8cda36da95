r"""Scenario files for ``woz-app simulate``: what the participant does, and when (DESIGN §8).

A scenario is a JSON object::

    {"participant": {"path": [[t, x, y, z], ...]},
     "speaking": [[t_start, t_end], ...],
     "utterances": [[t, "utterance_id"], ...],
     "parameters": [[t, "name", value], ...]}

with times in seconds from the start and positions in metres in scene space (the
participant's head; the character starts at the origin facing +Z).  Every key is optional.
Optional extras: ``"description"`` (free text), ``participant.id`` (the participant ID of
the session folder, default ``sim``) and ``participant.absent`` (``[[t_start, t_end], …]``:
the tracker sends nothing then, so the input goes stale).  Any other key is an error, so a
misspelt key is not silently ignored.

Rules: path times non-decreasing (two equal times make a jump); speaking and absent intervals
in order, each ending at or after its start and starting at or after the previous one's end;
utterance and parameter times non-decreasing.  Times are at most ``max_duration_s``,
coordinates at most ``max_coordinate`` in magnitude, all lists together at most
``max_scenario_entries`` entries (:mod:`woz_app.limits`).  Each problem is a
:class:`ScenarioError` (or :class:`~woz_app.errors.InputLimitError`) with one line naming the
file and the JSON path::

    scenario.json: participant.path[3]: t must be a finite number >= the previous entry

Parameter names and utterance ids are checked against the behaviour and the library by
:func:`check_scenario` once those are loaded.

The path is linearly interpolated and holds before its first and after its last entry
(:func:`interpolate_path`, :class:`ParticipantPath`); an interval contains ``t`` when
``t_start <= t < t_end`` (:class:`Intervals`).

>>> path = ((0.0, 0.0, 1.6, 3.0), (2.0, 0.0, 1.6, 1.0))
>>> interpolate_path(path, 1.0), interpolate_path(path, -1.0), interpolate_path(path, 9.0)
((0.0, 1.6, 2.0), (0.0, 1.6, 3.0), (0.0, 1.6, 1.0))
"""

from __future__ import annotations

import math
from bisect import bisect_right
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

from woz_app.errors import InputFileError, InputLimitError, WozError
from woz_app.limits import Limits, current_limits
from woz_app.safe_files import parse_json, read_bytes
from woz_app.session import SessionError, sanitise_participant

__all__ = [
    "DEFAULT_PARTICIPANT",
    "Interval",
    "Intervals",
    "ParticipantPath",
    "PathPoint",
    "Scenario",
    "ScenarioError",
    "ScenarioParameter",
    "ScenarioUtterance",
    "check_scenario",
    "interpolate_path",
    "load_scenario",
    "parse_scenario",
]

DEFAULT_PARTICIPANT: Final = "sim"
"""The participant ID of a simulated session when the scenario names none."""

PathPoint = tuple[float, float, float, float]
"""``(t, x, y, z)``: seconds, metres."""
Interval = tuple[float, float]
"""``(t_start, t_end)`` seconds."""

_KEYS: Final = ("participant", "speaking", "utterances", "parameters", "description")
_PARTICIPANT_KEYS: Final = ("path", "id", "absent")
_SHOWN: Final = 60  # characters of a value quoted in a message


class ScenarioError(WozError, ValueError):
    """A scenario file is invalid; the message is one line: ``file: json.path: problem``."""


@dataclass(frozen=True, slots=True)
class ScenarioUtterance:
    """``utterances[index]``: play utterance ``id`` at ``t`` seconds."""

    t: float
    id: str
    index: int


@dataclass(frozen=True, slots=True)
class ScenarioParameter:
    """``parameters[index]``: set ``name`` (``<behaviour>.<parameter>``) to ``value`` at ``t``."""

    t: float
    name: str
    value: float
    index: int


@dataclass(frozen=True, slots=True)
class Scenario:
    """A validated scenario (see the module docstring).

    Attributes
    ----------
    file
        The file as named by the user (for messages).
    path
        The participant's head, ``(t, x, y, z)`` in time order (empty: no tracker at all).
    speaking
        When the participant speaks.
    utterances, parameters
        What the wizard does, in time order.
    absent
        When the tracker sends nothing.
    participant
        The participant ID of the session (``None``: :data:`DEFAULT_PARTICIPANT`).
    description
        Free text.
    """

    file: str
    path: tuple[PathPoint, ...] = ()
    speaking: tuple[Interval, ...] = ()
    utterances: tuple[ScenarioUtterance, ...] = ()
    parameters: tuple[ScenarioParameter, ...] = ()
    absent: tuple[Interval, ...] = ()
    participant: str | None = None
    description: str = ""

    @property
    def participant_id(self) -> str:
        """The participant ID to use."""
        return self.participant if self.participant is not None else DEFAULT_PARTICIPANT


# ---------------------------------------------------------------------- interpolation
class ParticipantPath:
    """A path's position at any time: linear between entries, held outside them.

    Parameters
    ----------
    points
        ``(t, x, y, z)`` entries with non-decreasing ``t`` (at least one).  At two equal times
        the later entry wins from that time on (a jump).
    """

    def __init__(self, points: Sequence[PathPoint]) -> None:
        if not points:
            raise ValueError("a path needs at least one entry")
        self._times = [p[0] for p in points]
        self._points = [(p[1], p[2], p[3]) for p in points]

    def at(self, t: float) -> tuple[float, float, float]:
        """Return the position ``(x, y, z)`` at time ``t`` (s)."""
        times = self._times
        i = bisect_right(times, t)
        if i == 0:
            return self._points[0]
        if i == len(times):
            return self._points[-1]
        t0, t1 = times[i - 1], times[i]
        a, b = self._points[i - 1], self._points[i]
        u = (t - t0) / (t1 - t0)  # t0 <= t < t1, so t1 > t0
        return (
            a[0] + (b[0] - a[0]) * u,
            a[1] + (b[1] - a[1]) * u,
            a[2] + (b[2] - a[2]) * u,
        )


def interpolate_path(path: Sequence[PathPoint], t: float) -> tuple[float, float, float] | None:
    """Return the path's position at ``t`` (see :class:`ParticipantPath`); ``None`` if empty."""
    return ParticipantPath(path).at(t) if path else None


class Intervals:
    """Ordered, non-overlapping intervals; :meth:`contains` is ``t_start <= t < t_end``."""

    def __init__(self, intervals: Sequence[Interval]) -> None:
        self._starts = [a for a, _ in intervals]
        self._ends = [b for _, b in intervals]

    def contains(self, t: float) -> bool:
        """Whether ``t`` lies in one of the intervals."""
        i = bisect_right(self._starts, t) - 1
        return i >= 0 and t < self._ends[i]


# ---------------------------------------------------------------------- loading
def load_scenario(path: Path | str, *, limits: Limits | None = None) -> Scenario:
    """Read and validate the scenario file ``path``.

    Raises
    ------
    InputFileError
        Missing, unreadable, not a regular file, or not UTF-8 text.
    InputLimitError
        Larger than ``max_text_mb``, nested deeper than ``max_json_depth``, or past another
        limit (see the module docstring).
    ScenarioError
        Not JSON, or not a valid scenario.
    """
    lim = limits if limits is not None else current_limits()
    file = str(path)
    data = read_bytes(path, "max_text_mb", what="scenario file", limits=lim)
    brackets = data.count(b"[") + data.count(b"{")
    if brackets > lim.max_scenario_entries + len(_KEYS) + len(_PARTICIPANT_KEYS):
        raise lim.exceeded(f"{file}: the scenario has up to {brackets} entries", _ENTRIES)
    try:
        parsed = parse_json(data, file, what="scenario file", limits=lim)
    except (InputFileError, InputLimitError):
        raise
    except ValueError as exc:
        raise ScenarioError(f"{file}: not valid JSON ({exc})") from None
    return parse_scenario(parsed, file, limits=lim)


_ENTRIES: Final = "max_scenario_entries"


@dataclass(slots=True)
class _Reader:
    file: str
    lim: Limits
    entries: int = 0

    def fail(self, where: str, problem: str) -> ScenarioError:
        return ScenarioError(f"{self.file}: {where}: {problem}")

    def count(self, n: int) -> None:
        self.entries += n
        if self.entries > self.lim.max_scenario_entries:
            raise self.lim.exceeded(
                f"{self.file}: the scenario has more than {self.lim.max_scenario_entries} entries",
                _ENTRIES,
            )

    def number(self, value: Any) -> float | None:
        if isinstance(value, bool) or not isinstance(value, int | float):
            return None
        try:
            number = float(value)
        except OverflowError:
            return None
        return number if math.isfinite(number) else None

    def time(self, value: Any, where: str, name: str, minimum: float, after: str) -> float:
        t = self.number(value)
        if t is None or t < minimum:
            raise self.fail(where, f"{name} must be a finite number >= {after}")
        if t > self.lim.max_duration_s:
            raise self.lim.exceeded(f"{self.file}: {where}: {name} is {t:g} s", "max_duration_s")
        return t

    def coordinate(self, value: Any, where: str, name: str) -> float:
        x = self.number(value)
        if x is None:
            raise self.fail(where, f"{name} must be a finite number (metres)")
        if abs(x) > self.lim.max_coordinate:
            raise self.lim.exceeded(f"{self.file}: {where}: {name} is {x:g}", "max_coordinate")
        return x

    def entries_of(self, value: Any, where: str, shape: str) -> list[Any]:
        if not isinstance(value, list):
            raise self.fail(where, f"must be a list of {shape}")
        self.count(len(value))
        return value

    def entry(self, value: Any, where: str, shape: str, size: int) -> list[Any]:
        if not isinstance(value, list) or len(value) != size:
            raise self.fail(where, f"must be {shape}")
        return value


def _shown(value: str) -> str:
    return repr(value[:_SHOWN] + ("…" if len(value) > _SHOWN else ""))


def _keys(r: _Reader, value: dict[str, Any], allowed: Sequence[str], where: str | None) -> None:
    for key in value:
        if key not in allowed:
            problem = f"unknown key {_shown(str(key))} (expected {', '.join(allowed)})"
            if where is None:
                raise ScenarioError(f"{r.file}: {problem}")
            raise r.fail(where, problem)


def _intervals(r: _Reader, value: Any, where: str) -> tuple[Interval, ...]:
    out: list[Interval] = []
    previous_end = 0.0
    for i, item in enumerate(r.entries_of(value, where, "[t_start, t_end]")):
        here = f"{where}[{i}]"
        pair = r.entry(item, here, "[t_start, t_end]", 2)
        after = "0" if i == 0 else "the previous interval's end"
        start = r.time(pair[0], here, "t_start", previous_end, after)
        end = r.time(pair[1], here, "t_end", start, "t_start")
        out.append((start, end))
        previous_end = end
    return tuple(out)


def _path(r: _Reader, value: Any) -> tuple[PathPoint, ...]:
    where = "participant.path"
    out: list[PathPoint] = []
    previous = 0.0
    for i, item in enumerate(r.entries_of(value, where, "[t, x, y, z]")):
        here = f"{where}[{i}]"
        entry = r.entry(item, here, "[t, x, y, z]", 4)
        t = r.time(entry[0], here, "t", previous, "0" if i == 0 else "the previous entry")
        x, y, z = (r.coordinate(entry[k], here, "xyz"[k - 1]) for k in (1, 2, 3))
        out.append((t, x, y, z))
        previous = t
    return tuple(out)


def _participant(
    r: _Reader, value: Any
) -> tuple[tuple[PathPoint, ...], tuple[Interval, ...], str | None]:
    if not isinstance(value, dict):
        raise r.fail("participant", 'must be an object such as {"path": [[t, x, y, z], ...]}')
    _keys(r, value, _PARTICIPANT_KEYS, "participant")
    path = _path(r, value["path"]) if "path" in value else ()
    absent = _intervals(r, value["absent"], "participant.absent") if "absent" in value else ()
    ident = value.get("id")
    if ident is not None:
        if not isinstance(ident, str) or not ident.strip():
            raise r.fail("participant.id", "must be a non-empty string")
        try:
            sanitise_participant(ident)
        except SessionError:
            raise r.fail(
                "participant.id", "has no characters usable in a folder name; use letters"
            ) from None
        ident = ident.strip()
    return path, absent, ident


def _utterances(r: _Reader, value: Any) -> tuple[ScenarioUtterance, ...]:
    out: list[ScenarioUtterance] = []
    previous = 0.0
    shape = '[t, "utterance_id"]'
    for i, item in enumerate(r.entries_of(value, "utterances", shape)):
        here = f"utterances[{i}]"
        entry = r.entry(item, here, shape, 2)
        t = r.time(entry[0], here, "t", previous, "0" if i == 0 else "the previous entry")
        uid = entry[1]
        if not isinstance(uid, str) or not uid:
            raise r.fail(here, "the utterance id must be a non-empty string")
        out.append(ScenarioUtterance(t, uid, i))
        previous = t
    return tuple(out)


def _parameters(r: _Reader, value: Any) -> tuple[ScenarioParameter, ...]:
    out: list[ScenarioParameter] = []
    previous = 0.0
    shape = '[t, "name", value]'
    for i, item in enumerate(r.entries_of(value, "parameters", shape)):
        here = f"parameters[{i}]"
        entry = r.entry(item, here, shape, 3)
        t = r.time(entry[0], here, "t", previous, "0" if i == 0 else "the previous entry")
        name = entry[1]
        if not isinstance(name, str) or "." not in name.strip(".") or name != name.strip():
            raise r.fail(here, 'the name must be "<behaviour>.<parameter>"')
        number = r.number(entry[2])
        if number is None:
            raise r.fail(here, f"the value of {_shown(name)} must be a finite number")
        out.append(ScenarioParameter(t, name, number, i))
        previous = t
    return tuple(out)


def parse_scenario(data: Any, file: str, *, limits: Limits | None = None) -> Scenario:
    """Validate parsed JSON ``data`` as a scenario (``file`` names it in messages).

    Raises
    ------
    ScenarioError, InputLimitError
        See the module docstring.
    """
    r = _Reader(file, limits if limits is not None else current_limits())
    if not isinstance(data, dict):
        raise ScenarioError(f"{file}: the scenario must be a JSON object")
    _keys(r, data, _KEYS, None)
    path: tuple[PathPoint, ...] = ()
    absent: tuple[Interval, ...] = ()
    ident: str | None = None
    if "participant" in data:
        path, absent, ident = _participant(r, data["participant"])
    speaking = _intervals(r, data["speaking"], "speaking") if "speaking" in data else ()
    utterances = _utterances(r, data["utterances"]) if "utterances" in data else ()
    parameters = _parameters(r, data["parameters"]) if "parameters" in data else ()
    description = data.get("description", "")
    if not isinstance(description, str):
        raise r.fail("description", "must be a string")
    return Scenario(file, path, speaking, utterances, parameters, absent, ident, description)


# ---------------------------------------------------------------------- run-time checks
def check_scenario(
    scenario: Scenario,
    check_parameter: Callable[[str, float], object],
    utterance_problem: Callable[[str], str],
) -> None:
    """Check the scenario's parameter names and values and its utterance ids.

    Parameters
    ----------
    check_parameter
        Raises ``ValueError`` (a :class:`~woz_app.behaviour.automatic.ParameterError`) for an
        unknown name or a bad value, with a message that lists the known names.
    utterance_problem
        Returns why an utterance id cannot play (``""`` when it can).

    Raises
    ------
    ScenarioError
        The first problem, with the entry's JSON path.
    """
    for p in scenario.parameters:
        try:
            check_parameter(p.name, p.value)
        except ValueError as exc:
            raise ScenarioError(f"{scenario.file}: parameters[{p.index}]: {exc}") from None
    for u in scenario.utterances:
        problem = utterance_problem(u.id)
        if problem:
            raise ScenarioError(f"{scenario.file}: utterances[{u.index}]: {problem}")
