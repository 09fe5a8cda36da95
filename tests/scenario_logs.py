"""Run scenarios through ``woz-app simulate`` in-process and read the session folder back.

The statistical behaviour tests (issue 11) judge the character by its *log*, as a
researcher would: :func:`run_scenario` simulates a scenario into a temporary folder and
returns a :class:`SimRun` built from what the session folder holds, read with the session
reader (``events.jsonl``) and from ``tracker.tsv``.  Nothing here looks inside the running
tree.

Analysis (all times session seconds, lengths metres, angles degrees):

* :class:`StateSeries`: the ``character_state`` events as arrays (``t``, ``root``,
  ``heading_deg``, unit ``gaze``), with the eye point :func:`eye_points` puts on them;
* :class:`ParticipantTrack`: the tracker stream, :meth:`ParticipantTrack.at` gives the
  newest sample at or before a time and its age (what the character could know);
* :func:`gaze_error_deg` (angle between the logged gaze and the line from the character's
  eyes to the participant's head), :func:`mutual_share`, :func:`horizontal_distance`,
  :func:`facing_error_deg` (participant bearing minus heading, wrapped to (-180, 180]);
* :func:`spans` / :func:`utterance_spans` / :func:`participant_speech_spans` and
  :func:`inside` for who is speaking when.
"""

from __future__ import annotations

import io
import json
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any, Final

import numpy as np
import numpy.typing as npt

from woz_app.commands.simulate import SimulateOptions, simulate
from woz_app.session import Event, load_session

__all__ = [
    "ADA_EYES",
    "SCENARIOS",
    "ParticipantTrack",
    "SimRun",
    "StateSeries",
    "eye_points",
    "facing_error_deg",
    "gaze_error_deg",
    "horizontal_distance",
    "inside",
    "mutual_share",
    "participant_speech_spans",
    "run_scenario",
    "spans",
    "utterance_spans",
]

SCENARIOS: Final = Path(__file__).resolve().parent / "data" / "scenarios"
"""The test scenarios (``tests/data/scenarios/*.json``)."""

ADA_EYES: Final = (0.0, 1.578, 0.0555)
"""Midpoint of Ada's eyes in her rest pose, in the character's frame (m): from her skeleton
(``leftEye``/``rightEye`` at x = ±0.0315, 1.578 m up, 5.55 cm in front of the root)."""

FloatArray = npt.NDArray[np.float64]
Span = tuple[float, float]


# ------------------------------------------------------------------------------ the run


@dataclass(frozen=True)
class StateSeries:
    """The ``character_state`` events of a run as arrays (one row per event, in order)."""

    t: FloatArray
    """Session times (s), shape ``(n,)``."""
    root: FloatArray
    """Root positions (m, scene space), shape ``(n, 3)``."""
    heading_deg: FloatArray
    """Headings about +Y (deg, 0 = facing +Z), shape ``(n,)``."""
    gaze: FloatArray
    """Unit look directions of the eyes (scene space), shape ``(n, 3)``."""

    @classmethod
    def of(cls, events: Iterable[Event]) -> StateSeries:
        """Build the series from ``character_state`` events (other types are skipped)."""
        rows = [e for e in events if e.type == "character_state"]
        return cls(
            np.array([e.t for e in rows], dtype=np.float64),
            np.array([e.fields["root"] for e in rows], dtype=np.float64).reshape(-1, 3),
            np.array([e.fields["heading_deg"] for e in rows], dtype=np.float64),
            np.array([e.fields["gaze"] for e in rows], dtype=np.float64).reshape(-1, 3),
        )

    def __len__(self) -> int:
        return int(self.t.size)

    def index_at(self, t: float) -> int:
        """Return the index of the last state at or before ``t`` (0 before the first)."""
        return max(0, int(np.searchsorted(self.t, t + 1e-9, side="right")) - 1)


@dataclass(frozen=True)
class ParticipantTrack:
    """The tracker stream (``tracker.tsv``): the participant's head over time."""

    t: FloatArray
    """Sample times (s), shape ``(m,)``, non-decreasing."""
    position: FloatArray
    """Head positions (m, scene space), shape ``(m, 3)``."""

    @classmethod
    def read(cls, path: Path) -> ParticipantTrack:
        """Read ``tracker.tsv`` (header ``t x y z qx qy qz qw``; orientation ignored)."""
        lines = path.read_text(encoding="utf-8").splitlines()
        if not lines or lines[0].split("\t")[:4] != ["t", "x", "y", "z"]:
            raise ValueError(f"{path}: not a tracker stream")
        rows = [[float(c) for c in line.split("\t")[:4]] for line in lines[1:] if line]
        data = np.array(rows, dtype=np.float64).reshape(-1, 4)
        return cls(data[:, 0].copy(), data[:, 1:4].copy())

    def at(self, times: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Return the newest sample at or before each time, and its age (s).

        Before the first sample the position is NaN and the age infinite.
        """
        ts = np.asarray(times, dtype=np.float64).reshape(-1)
        idx = np.searchsorted(self.t, ts + 1e-9, side="right") - 1
        pos = np.full((ts.size, 3), np.nan)
        age = np.full(ts.size, np.inf)
        ok = idx >= 0
        pos[ok] = self.position[idx[ok]]
        age[ok] = ts[ok] - self.t[idx[ok]]
        return pos, age


@dataclass(frozen=True)
class SimRun:
    """One simulated session, read back from its folder.

    Attributes
    ----------
    folder
        The session folder ``simulate`` wrote.
    events
        Every event of ``events.jsonl`` (read with :func:`woz_app.session.load_session`).
    metadata
        ``session.json``.
    seconds, wall_s
        Simulated and wall-clock seconds of the run.
    """

    folder: Path
    events: tuple[Event, ...]
    metadata: Mapping[str, Any]
    seconds: float
    wall_s: float

    @property
    def speed(self) -> float:
        """Simulated seconds per wall-clock second."""
        return self.seconds / self.wall_s if self.wall_s > 0 else math.inf

    def of_type(self, kind: str) -> list[Event]:
        """Return the events of type ``kind``, in log order."""
        return [e for e in self.events if e.type == kind]

    def times(self, kind: str, **where: object) -> list[float]:
        """Return the times of the events of type ``kind`` whose fields match ``where``."""
        return [
            e.t
            for e in self.events
            if e.type == kind and all(e.fields.get(k) == v for k, v in where.items())
        ]

    @cached_property
    def states(self) -> StateSeries:
        """The ``character_state`` series."""
        return StateSeries.of(self.events)

    @cached_property
    def participant(self) -> ParticipantTrack:
        """The participant's head path as the tracker delivered it."""
        return ParticipantTrack.read(self.folder / "tracker.tsv")


def run_scenario(
    scenario: Path | str | Mapping[str, Any],
    seconds: float,
    out: Path,
    *,
    seed: int | None = None,
) -> SimRun:
    """Simulate ``scenario`` for ``seconds`` into ``out`` (in-process ``woz-app simulate``).

    ``scenario`` is a file, the name of one in :data:`SCENARIOS` (``"listening"``), or a
    scenario object (written to ``out/scenario.json`` first).  The bundled character, its
    behaviour and ``utterances/demo`` run; ``seed`` overrides the behaviour file's.
    """
    out.mkdir(parents=True, exist_ok=True)
    if isinstance(scenario, Mapping):
        path = out / "scenario.json"
        path.write_text(json.dumps(scenario), encoding="utf-8")
    else:
        path = Path(scenario)
        if not path.suffix:
            path = SCENARIOS / f"{path}.json"
    result = simulate(
        SimulateOptions(path, float(seconds), out / "sessions", seed=seed),
        progress_stream=io.StringIO(),
    )
    loaded = load_session(result.folder)
    return SimRun(result.folder, tuple(loaded.events), loaded.metadata, seconds, result.wall_s)


# ------------------------------------------------------------------------------ who speaks


def spans(events: Iterable[Event], start: str, end: str, *, limit: float = math.inf) -> list[Span]:
    """Pair each ``start`` event with the next ``end`` event; an open span ends at ``limit``."""
    out: list[Span] = []
    opened: float | None = None
    for e in events:
        if e.type == start and opened is None:
            opened = e.t
        elif e.type == end and opened is not None:
            out.append((opened, e.t))
            opened = None
    if opened is not None:
        out.append((opened, limit))
    return out


def utterance_spans(run: SimRun) -> list[Span]:
    """When the character's speech is heard: ``utterance_start`` → ``utterance_end``, merged.

    An interrupted sound's end can come after its successor's start; overlapping spans are
    merged, so the result is ordered and disjoint.
    """
    starts = run.of_type("utterance_start")
    ends = run.of_type("utterance_end")
    raw: list[Span] = []
    pending = list(ends)
    for s in starts:
        uid = s.fields.get("id")
        match = next((e for e in pending if e.fields.get("id") == uid and e.t >= s.t), None)
        if match is None:
            raw.append((s.t, run.seconds))
        else:
            pending.remove(match)
            raw.append((s.t, match.t))
    merged: list[Span] = []
    for a, b in sorted(raw):
        if merged and a <= merged[-1][1]:
            merged[-1] = (merged[-1][0], max(merged[-1][1], b))
        else:
            merged.append((a, b))
    return merged


def participant_speech_spans(run: SimRun) -> list[Span]:
    """When the participant speaks, from the ``participant_speaking`` events."""
    out: list[Span] = []
    opened: float | None = None
    for e in run.of_type("participant_speaking"):
        if e.fields.get("speaking") is True and opened is None:
            opened = e.t
        elif e.fields.get("speaking") is False and opened is not None:
            out.append((opened, e.t))
            opened = None
    if opened is not None:
        out.append((opened, run.seconds))
    return out


def inside(
    times: npt.ArrayLike, intervals: Sequence[Span], *, pad: float = 0.0
) -> npt.NDArray[np.bool_]:
    """Return whether each time lies in one of ``intervals`` (``a - pad <= t <= b + pad``)."""
    ts = np.asarray(times, dtype=np.float64).reshape(-1)
    mask = np.zeros(ts.size, dtype=bool)
    for a, b in intervals:
        mask |= (ts >= a - pad) & (ts <= b + pad)
    return mask


# ------------------------------------------------------------------------------ geometry


def _heading_rotate(heading_deg: FloatArray, v: Sequence[float]) -> FloatArray:
    """Rotate the character-frame vector ``v`` by each heading about +Y; shape ``(n, 3)``."""
    h = np.radians(heading_deg)
    c, s = np.cos(h), np.sin(h)
    x, y, z = v
    return np.stack([c * x + s * z, np.full_like(h, y), -s * x + c * z], axis=1)


def eye_points(states: StateSeries, eyes: Sequence[float] = ADA_EYES) -> FloatArray:
    """Return where the eyes are at each state: root + heading-rotated ``eyes`` (m)."""
    return states.root + _heading_rotate(states.heading_deg, eyes)


def gaze_error_deg(
    states: StateSeries, heads: FloatArray, eyes: Sequence[float] = ADA_EYES
) -> FloatArray:
    """Angle (deg) between the logged gaze and the direction from the eyes to ``heads``.

    ``heads`` is ``(n, 3)``, one participant head per state; NaN rows give NaN.
    """
    to = heads - eye_points(states, eyes)
    norm = np.linalg.norm(to, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        cos = np.sum(to * states.gaze, axis=1) / (norm * np.linalg.norm(states.gaze, axis=1))
    angles: FloatArray = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
    return angles


def mutual_share(
    errors_deg: FloatArray, mask: npt.NDArray[np.bool_], threshold_deg: float
) -> float:
    """Fraction of the masked samples whose gaze error is below ``threshold_deg`` (NaN: none)."""
    chosen = errors_deg[mask & np.isfinite(errors_deg)]
    return float(np.mean(chosen < threshold_deg)) if chosen.size else math.nan


def horizontal_distance(states: StateSeries, heads: FloatArray) -> FloatArray:
    """Horizontal distance (m) from each root to the participant's head (up component dropped)."""
    d = heads - states.root
    return np.hypot(d[:, 0], d[:, 2])


def facing_error_deg(states: StateSeries, heads: FloatArray) -> FloatArray:
    """Participant bearing minus heading (deg, (-180, 180]; + = participant to the left, +X)."""
    d = heads - states.root
    bearing = np.degrees(np.arctan2(d[:, 0], d[:, 2]))
    return -((states.heading_deg - bearing + 180.0) % 360.0 - 180.0)
