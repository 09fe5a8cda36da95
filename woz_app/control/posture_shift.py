"""Detecting the participant's posture shifts in the tracker stream (issue 11).

A *posture shift* is a quick displacement of the head: leaning in or back, shifting the weight
to the other leg, sitting up.  The detector flags one when the head's position is more than
``threshold_m`` away from where it was at some moment within the last ``window_s``::

    position ─────────╮                         displacement over the window
                      │ 0.15 m in 0.2 s   →  ≥ threshold_m = 0.10 m: a shift at ▲
                      ╰────────────────
    time       ───────┴──▲──────────────────────────────
                         └─ refractory_s = 3 s: no other shift before this ends ─┘

Comparing only with samples at most ``window_s`` old is what keeps a slow walk or a drift
out: to move ``threshold_m`` within ``window_s`` the head needs a mean speed of at least
``threshold_m / window_s`` (0.2 m/s with the defaults), while a stroll of 1 m over 10 s
moves 0.05 m per half second.  It also means a jump across a gap in the stream (the tracker
lost the participant for a second and found them elsewhere) is no shift: there is no sample
within the window to compare with.  After a shift the detector ignores the stream for
``refractory_s`` and forgets its history, so one movement counts once.

Known limits: a single-sample outlier of more than ``threshold_m`` (a tracker glitch that
the gate did not drop) counts as a shift, and a participant who walks briskly (above
``threshold_m / window_s``) triggers one shift per refractory period; the posture behaviour's
own delay and refractory period (1–4 s, DESIGN §7) keep that from looking frantic.

Pure: no clock is read; time comes with each sample (the desk clock of
:class:`~woz_app.control.input_samples.TrackerSample`).

>>> d = PostureShiftDetector()
>>> d.update_position(0.0, (0.0, 1.6, 1.2)), d.update_position(0.1, (0.0, 1.6, 1.2))
(False, False)
>>> d.update_position(0.3, (0.15, 1.6, 1.2))   # 0.15 m in 0.2 s
True
>>> d.update_position(1.0, (0.5, 1.6, 1.2)), d.count, d.last_shift_t   # refractory
(False, 1, 0.3)
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterable

from woz_app.control.input_samples import TrackerSample, Vec3

__all__ = ["PostureShiftDetector"]

_SAMPLES_PER_WINDOW = 32


class PostureShiftDetector:
    """Count quick head displacements beyond a threshold, with a refractory period.

    Parameters
    ----------
    threshold_m
        The displacement (m, 3-D distance, positive) that makes a shift.
    window_s
        How far back (s, positive) the displacement is measured: a shift is a displacement
        beyond ``threshold_m`` from any sample at most this old.
    refractory_s
        After a shift, no other is detected for this long (s, zero or more).

    Attributes
    ----------
    count
        Shifts detected so far (what the runtime feeds as ``participant.posture_shift``).
    last_shift_t
        Time of the last shift (s, the samples' clock), or ``None``.

    Raises
    ------
    ValueError
        A parameter that is not finite or out of its range.
    """

    def __init__(
        self, threshold_m: float = 0.10, window_s: float = 0.5, refractory_s: float = 3.0
    ) -> None:
        for name, value, low in (
            ("threshold_m", threshold_m, 0.0),
            ("window_s", window_s, 0.0),
        ):
            if not (math.isfinite(value) and value > low):
                raise ValueError(f"{name} must be a positive finite number, not {value!r}")
        if not (math.isfinite(refractory_s) and refractory_s >= 0.0):
            raise ValueError(f"refractory_s must be a finite number >= 0, not {refractory_s!r}")
        self.threshold_m = float(threshold_m)
        self.window_s = float(window_s)
        self.refractory_s = float(refractory_s)
        self.count = 0
        self.last_shift_t: float | None = None
        self._history: deque[tuple[float, Vec3]] = deque()
        self._last_t: float | None = None

    def update(self, sample: TrackerSample) -> bool:
        """Feed one sample; return whether it completes a new shift (then ``count`` went up)."""
        return self.update_position(sample.t, sample.position)

    def update_position(self, t: float, position: Vec3) -> bool:
        """Feed the head ``position`` (m) at time ``t`` (s); return whether a shift was detected.

        A sample not after the previous one, or with a non-finite time or coordinate, is
        ignored (``False``): the device gate drops those already, this only guards the state.
        """
        if not math.isfinite(t) or not all(math.isfinite(c) for c in position):
            return False
        if self._last_t is not None and t <= self._last_t:
            return False
        self._last_t = t
        if self.last_shift_t is not None and t < self.last_shift_t + self.refractory_s:
            return False
        history = self._history
        oldest = t - self.window_s
        while history and history[0][0] < oldest:
            history.popleft()
        limit_sq = self.threshold_m * self.threshold_m
        x, y, z = position
        for _, (hx, hy, hz) in history:
            if (x - hx) ** 2 + (y - hy) ** 2 + (z - hz) ** 2 > limit_sq:
                self.count += 1
                self.last_shift_t = t
                history.clear()
                return True
        # Keep at most about 32 samples a window (a 1 kHz tracker would otherwise make each
        # update compare with 500): positions closer in time than this change too little.
        if not history or t - history[-1][0] >= self.window_s / _SAMPLES_PER_WINDOW:
            history.append((t, (float(x), float(y), float(z))))
        return False

    def feed(self, samples: Iterable[TrackerSample]) -> int:
        """Feed samples in order; return how many new shifts they held."""
        return sum(1 for sample in samples if self.update(sample))

    def reset(self) -> None:
        """Forget the history, the count and the last shift (a new session)."""
        self.count = 0
        self.last_shift_t = None
        self._history.clear()
        self._last_t = None
