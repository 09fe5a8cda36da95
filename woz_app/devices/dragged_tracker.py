"""The desk's simulated participant: dragged in the top-down view, or following a script.

Two modes, switched at any time:

* **dragged**: the GUI thread calls :meth:`DraggedTracker.set_position` while the wizard drags
  the participant; the source's thread repeats the last position at ``rate_hz`` so it never
  goes stale while the wizard's hand rests (a participant standing still is still present);
* **scripted**: :meth:`DraggedTracker.play_path` takes ``[t, x, y, z]`` keyframes (s from the
  moment it is called, or from ``start_t`` on the desk clock; metres, scene space), and the
  thread samples the linear interpolation at ``rate_hz``, holding the first position before
  the first key and the last after the last one (as a scenario's path does, DESIGN §8).
  A drag stops the path: the wizard's hand wins.

Positions are scene space already: this source takes no calibration.

>>> path = ScriptedPath.from_keys([[0, 0, 1.6, 2], [2, 1, 1.6, 2]])
>>> path.position_at(-1.0), path.position_at(1.0), path.position_at(5.0)
((0.0, 1.6, 2.0), (0.5, 1.6, 2.0), (1.0, 1.6, 2.0))
"""

from __future__ import annotations

import bisect
import math
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from woz_app.control.input_samples import Vec3
from woz_app.devices.tracker_source import (
    DEFAULT_CAPACITY,
    DEFAULT_STALE_AFTER_S,
    DropReason,
    TrackerSource,
)
from woz_app.limits import current_limits

__all__ = ["DEFAULT_RATE_HZ", "DraggedTracker", "ScriptedPath"]

DEFAULT_RATE_HZ = 30.0
"""How often (Hz) the simulated source repeats or samples its position."""
_BAD_VALUE = (DropReason.MALFORMED, DropReason.NAN, DropReason.OUT_OF_RANGE)


@dataclass(frozen=True, slots=True)
class ScriptedPath:
    """Keyframes ``(t, position)`` in increasing time, linearly interpolated, held outside.

    Attributes
    ----------
    times
        Key times (s, strictly increasing).
    positions
        Key positions (m, scene space).
    """

    times: tuple[float, ...]
    positions: tuple[Vec3, ...]

    @classmethod
    def from_keys(cls, keys: Sequence[Sequence[float]]) -> ScriptedPath:
        """Build a path from ``[[t, x, y, z], ...]``.

        Raises
        ------
        ValueError
            No keys, a key that is not four finite numbers, times that do not increase, or a
            time or coordinate beyond the limits ``max_duration_s`` / ``max_coordinate``.
        """
        limits = current_limits()
        times: list[float] = []
        positions: list[Vec3] = []
        if not keys:
            raise ValueError("a path needs at least one [t, x, y, z] key")
        for index, key in enumerate(keys):
            values = tuple(key)
            if len(values) != 4 or not all(
                isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
                for v in values
            ):
                raise ValueError(f"path key {index}: expected four finite numbers [t, x, y, z]")
            t, x, y, z = (float(v) for v in values)
            if (
                abs(t) > limits.max_duration_s
                or max(abs(x), abs(y), abs(z)) > limits.max_coordinate
            ):
                raise ValueError(f"path key {index}: beyond max_duration_s or max_coordinate")
            if times and t <= times[-1]:
                raise ValueError(f"path key {index}: times must increase")
            times.append(t)
            positions.append((x, y, z))
        return cls(tuple(times), tuple(positions))

    def position_at(self, t: float) -> Vec3:
        """Return the position at path time ``t`` (s): interpolated, held before and after."""
        times = self.times
        if t <= times[0]:
            return self.positions[0]
        if t >= times[-1]:
            return self.positions[-1]
        i = bisect.bisect_right(times, t)
        t0, t1 = times[i - 1], times[i]
        (x0, y0, z0), (x1, y1, z1) = self.positions[i - 1], self.positions[i]
        w = (t - t0) / (t1 - t0)
        return (x0 + (x1 - x0) * w, y0 + (y1 - y0) * w, z0 + (z1 - z0) * w)


class DraggedTracker(TrackerSource):
    """A simulated tracker the wizard drags, or that follows a scripted path.

    Parameters
    ----------
    now
        The desk clock (s).
    rate_hz
        How often (Hz, positive) the thread repeats the dragged position or samples the path.
    initial_position
        Where the participant stands before the first drag (m), or ``None``: no samples
        (stale) until the first :meth:`set_position` or :meth:`play_path`.
    capacity, stale_after_s
        As for :class:`~woz_app.devices.tracker_source.TrackerSource`.
    """

    def __init__(
        self,
        now: Callable[[], float],
        *,
        rate_hz: float = DEFAULT_RATE_HZ,
        initial_position: Vec3 | None = None,
        capacity: int = DEFAULT_CAPACITY,
        stale_after_s: float = DEFAULT_STALE_AFTER_S,
    ) -> None:
        super().__init__("simulated", now, capacity=capacity, stale_after_s=stale_after_s)
        if not (math.isfinite(rate_hz) and rate_hz > 0):
            raise ValueError(f"rate_hz must be positive, not {rate_hz!r}")
        self.rate_hz = float(rate_hz)
        self._mode_lock = threading.Lock()
        self._position: Vec3 | None = initial_position
        self._path: ScriptedPath | None = None
        self._path_start_t = 0.0

    @property
    def position(self) -> Vec3 | None:
        """The last dragged position (m), or ``None`` (also while a path plays)."""
        with self._mode_lock:
            return None if self._path is not None else self._position

    @property
    def path(self) -> ScriptedPath | None:
        """The path that plays, or ``None``."""
        with self._mode_lock:
            return self._path

    def set_position(self, x: float, y: float, z: float) -> None:
        """Move the participant to ``(x, y, z)`` (m), as the wizard dragged it; stops a path.

        Called from the GUI thread; the sample is stamped now.  A coordinate that is not a
        finite number is counted by the gate (``nan``, ``malformed``) and the last good
        position stays.
        """
        with self._mode_lock:
            dropped = self._offer((x, y, z))
            self._path = None
            if dropped not in _BAD_VALUE:
                self._position = (float(x), float(y), float(z))

    def play_path(self, keys: Sequence[Sequence[float]], start_t: float | None = None) -> None:
        """Follow ``[[t, x, y, z], ...]`` (see :class:`ScriptedPath`), time 0 at ``start_t``.

        ``start_t`` is on the desk clock (default: now).

        Raises
        ------
        ValueError
            Keys that :meth:`ScriptedPath.from_keys` refuses.
        """
        path = ScriptedPath.from_keys(keys)
        begin = self._now() if start_t is None else float(start_t)
        with self._mode_lock:
            self._path = path
            self._path_start_t = begin
        self._tick()

    def _tick(self) -> None:
        # Under the mode lock, so a drag and a repeat cannot overtake each other.
        with self._mode_lock:
            if self._path is not None:
                t = self._now()
                self._offer(self._path.position_at(t - self._path_start_t), t=t)
            elif self._position is not None:
                self._offer(self._position)

    def _run(self, stop: threading.Event) -> None:
        period = 1.0 / self.rate_hz
        self._tick()
        while not stop.wait(period):
            self._tick()
