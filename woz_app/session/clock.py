"""The session clock: monotonic seconds since the session started, with its wall-clock epoch.

This is the **only** class in the pure packages that reads a clock, and only when a caller asks
it to (:meth:`SessionClock.start`, :meth:`SessionClock.now`).  The clock functions are
injected, so tests drive it with fakes; the composition root (``woz_app.app``) and the GUI frame
tick are the callers in live use (DESIGN §9).  Everything else in the pure packages receives
``t`` as a parameter.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

from woz_app.session.errors import SessionStateError

__all__ = ["Clock", "ClockEpoch", "ManualClock", "SessionClock"]


@dataclass(frozen=True, slots=True)
class ClockEpoch:
    """Where a session clock's zero lies.

    Attributes
    ----------
    wall_time_s
        Wall-clock time at ``t = 0``, seconds since the Unix epoch (``time.time()``).
    monotonic_ns
        Reading of the monotonic counter at ``t = 0`` (nanoseconds, arbitrary origin).
    """

    wall_time_s: float
    monotonic_ns: int


class Clock(Protocol):
    """What the session and the desk controller need from a clock."""

    def start(self) -> ClockEpoch:
        """Set ``t = 0`` to now and return the epoch."""
        ...

    def now(self) -> float:
        """Return seconds since :meth:`start` (monotonic, never decreasing)."""
        ...


class SessionClock:
    """Monotonic session time in seconds, zero at :meth:`start`.

    Parameters
    ----------
    monotonic_ns
        Monotonic counter in nanoseconds (default ``time.perf_counter_ns``).
    wall_time_s
        Wall clock in seconds since the Unix epoch (default ``time.time``); read once, at start.
    """

    def __init__(
        self,
        monotonic_ns: Callable[[], int] = time.perf_counter_ns,
        wall_time_s: Callable[[], float] = time.time,
    ) -> None:
        self._monotonic_ns = monotonic_ns
        self._wall_time_s = wall_time_s
        self._epoch: ClockEpoch | None = None

    def start(self) -> ClockEpoch:
        """Set ``t = 0`` to now; return the epoch.  Restarting moves the zero."""
        zero = self._monotonic_ns()
        self._epoch = ClockEpoch(wall_time_s=self._wall_time_s(), monotonic_ns=zero)
        return self._epoch

    @property
    def epoch(self) -> ClockEpoch | None:
        """The epoch of the last :meth:`start`, or ``None`` before the first."""
        return self._epoch

    @property
    def started(self) -> bool:
        """Whether :meth:`start` has been called."""
        return self._epoch is not None

    def now(self) -> float:
        """Return seconds since :meth:`start`.

        Raises
        ------
        SessionStateError
            If the clock was never started.
        """
        if self._epoch is None:
            raise SessionStateError("the session clock has not been started")
        return (self._monotonic_ns() - self._epoch.monotonic_ns) * 1e-9


class ManualClock:
    """A clock that only moves when told to: for tests and headless simulation.

    Parameters
    ----------
    wall_time_s
        The wall-clock time reported as the epoch at :meth:`start`.
    """

    def __init__(self, wall_time_s: float = 1_700_000_000.0) -> None:
        self.wall_time_s = wall_time_s
        self.t = 0.0
        self.epoch: ClockEpoch | None = None

    def start(self) -> ClockEpoch:
        """Set ``t = 0``; return an epoch with the configured wall time."""
        self.t = 0.0
        self.epoch = ClockEpoch(wall_time_s=self.wall_time_s, monotonic_ns=0)
        return self.epoch

    def advance(self, dt_s: float) -> None:
        """Move time forward by ``dt_s`` seconds (negative steps are rejected)."""
        if dt_s < 0:
            raise ValueError("ManualClock cannot go backwards")
        self.t += dt_s

    def now(self) -> float:
        """Return the current time in seconds."""
        return self.t
