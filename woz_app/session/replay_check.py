"""Comparing a replayed session's ``character_state`` events with the logged ones (DESIGN §11).

``woz-app replay SESSION --check`` re-runs a session and hands both sequences of
``character_state`` events here.  :func:`compare_states` pairs them in order (the *k*-th
logged state with the *k*-th replayed one) and compares, per pair, the session time ``t`` and
the fields ``root`` [x, y, z] m, ``heading_deg``, ``facing`` [x, y, z] and ``gaze`` [x, y, z]
(DESIGN §7), each component by its absolute difference.  A pair *diverges* when a time or a
component differs by more than ``tolerance`` (default :data:`TOLERANCE`, 1e-6), when a field
is missing or not a number (or a vector of the wrong length) on either side, or when one side
has a state the other lacks.  The result counts diverging pairs and keeps the *first*
divergence (the earliest in log order; within a pair, ``t`` first, then the fields in the
order above).

Pure: no files, no clock; the caller reads the events.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Final

from woz_app.session.events import Event, JsonValue

__all__ = [
    "STATE_FIELDS",
    "TOLERANCE",
    "Divergence",
    "StateComparison",
    "compare_states",
]

TOLERANCE: Final = 1e-6
"""Largest absolute difference of a time or a component that still counts as equal."""

STATE_FIELDS: Final = (("root", 3), ("heading_deg", 1), ("facing", 3), ("gaze", 3))
"""The compared fields of a ``character_state`` event and their number of components."""


@dataclass(frozen=True, slots=True)
class Divergence:
    """Where a replayed state first differs from the logged one.

    Attributes
    ----------
    index
        Position of the state in the sequence (0 = the first ``character_state``).
    t
        Session time (s) of the logged state (the replayed one's when the log has none).
    field
        ``t``, ``root``, ``heading_deg``, ``facing``, ``gaze``, or ``state`` when one side has
        no state at this position.
    logged, replayed
        The two values as they appear in the events (``None``: absent).
    difference
        Largest absolute difference of a component (s, m, degrees or unit), ``math.inf`` when
        the values cannot be compared (absent, not numbers, different lengths).
    """

    index: int
    t: float
    field: str
    logged: JsonValue
    replayed: JsonValue
    difference: float

    def describe(self) -> str:
        """Return a one-line description (``t=2.3 s: gaze logged [...], replayed [...]``)."""
        if self.field == "state":
            side = "the replay has no" if self.replayed is None else "the log has no"
            return f"t={self.t:g} s: {side} character_state #{self.index + 1} (the other has)"
        diff = "" if math.isinf(self.difference) else f" (difference {self.difference:.3g})"
        return (
            f"t={self.t:g} s: {self.field} logged {_show(self.logged)}, "
            f"replayed {_show(self.replayed)}{diff}"
        )


@dataclass(frozen=True, slots=True)
class StateComparison:
    """The outcome of :func:`compare_states`.

    Attributes
    ----------
    states
        Pairs compared (the longer sequence's length).
    max_difference
        Largest absolute difference of any comparable component (0.0 for no pairs); it
        includes diverging pairs, not values that could not be compared.
    divergences
        Pairs that diverge.
    first
        The first divergence, or ``None`` when the sequences agree.
    """

    states: int
    max_difference: float
    divergences: int
    first: Divergence | None

    @property
    def equal(self) -> bool:
        """Whether no pair diverges."""
        return self.divergences == 0


def _show(value: JsonValue) -> str:
    """Return ``value`` for a message: numbers as ``repr``, lists of them, at most 80 chars."""
    if isinstance(value, bool) or value is None:
        text = str(value).lower() if value is not None else "nothing"
    elif isinstance(value, int | float):
        text = repr(value)  # shortest round-trip form: no digit that differs is hidden
    elif isinstance(value, list):
        text = "[" + ", ".join(_show(v) for v in value) + "]"
    else:  # a string or an object where numbers belong: named, never quoted
        text = "a string" if isinstance(value, str) else "an object"
    return text if len(text) <= 80 else text[:77] + "..."


def _components(value: JsonValue, n: int) -> tuple[float, ...] | None:
    """Return the ``n`` finite numbers of ``value`` (a number when ``n == 1``), else ``None``."""
    items: Sequence[JsonValue] = value if isinstance(value, list) else [value]
    if n == 1 and isinstance(value, list):
        return None
    if len(items) != n:
        return None
    out: list[float] = []
    for item in items:
        if isinstance(item, bool) or not isinstance(item, int | float):
            return None
        number = float(item)
        if not math.isfinite(number):
            return None
        out.append(number)
    return tuple(out)


def _pair(
    index: int,
    logged: Mapping[str, JsonValue],
    replayed: Mapping[str, JsonValue],
    t_logged: float,
    t_replayed: float,
    tolerance: float,
) -> tuple[float, Divergence | None]:
    """Compare one pair; return (largest comparable difference, first divergence or None)."""
    largest = 0.0
    first: Divergence | None = None
    dt = abs(t_logged - t_replayed) if math.isfinite(t_logged - t_replayed) else math.inf
    if math.isfinite(dt):
        largest = dt
    if not dt <= tolerance:
        first = Divergence(index, t_logged, "t", t_logged, t_replayed, dt)
    for name, n in STATE_FIELDS:
        a, b = logged.get(name), replayed.get(name)
        ca, cb = _components(a, n), _components(b, n)
        if ca is None or cb is None:
            diff = math.inf
        else:
            diff = max(abs(x - y) for x, y in zip(ca, cb, strict=True))
            largest = max(largest, diff)
        if first is None and not diff <= tolerance:
            first = Divergence(index, t_logged, name, a, b, diff)
    return largest, first


def compare_states(
    logged: Sequence[Event], replayed: Sequence[Event], *, tolerance: float = TOLERANCE
) -> StateComparison:
    """Compare logged and replayed ``character_state`` events, pair by pair, in order.

    Parameters
    ----------
    logged, replayed
        The ``character_state`` events of the log and of the replay, in log order (events
        of other types are skipped).
    tolerance
        Largest absolute difference that counts as equal (s, m, degrees, unit vector
        components); must be >= 0.

    Returns
    -------
    StateComparison
        Pairs compared, largest difference, diverging pairs and the first divergence.  A
        length mismatch counts each unpaired state as a divergence (``field="state"``).

    Raises
    ------
    ValueError
        ``tolerance`` negative or not finite.
    """
    if not (math.isfinite(tolerance) and tolerance >= 0):
        raise ValueError(f"tolerance must be a finite number >= 0, got {tolerance}")
    a = [e for e in logged if e.type == "character_state"]
    b = [e for e in replayed if e.type == "character_state"]
    largest = 0.0
    count = 0
    first: Divergence | None = None
    for index, (x, y) in enumerate(zip(a, b, strict=False)):
        diff, found = _pair(index, x.fields, y.fields, float(x.t), float(y.t), tolerance)
        largest = max(largest, diff)
        if found is not None:
            count += 1
            if first is None:
                first = found
    for index in range(min(len(a), len(b)), max(len(a), len(b))):
        count += 1
        if first is None:
            there = a[index] if index < len(a) else b[index]
            first = Divergence(
                index,
                float(there.t),
                "state",
                "character_state" if index < len(a) else None,
                "character_state" if index < len(b) else None,
                math.inf,
            )
    return StateComparison(max(len(a), len(b)), largest, count, first)
