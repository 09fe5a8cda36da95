"""Detecting the participant's posture shifts in the tracker stream (issue 11).

A *posture shift* is a quick displacement of the head that then stops: leaning in or back,
shifting the weight to the other leg, sitting up.  Walking (approaching the character,
stepping aside, stepping in) is also a quick displacement, so the detector works in three
stages::

    position ─────╮                             ╭─ a shift: moves, settles, stays near
                  │ 0.15 m in 0.2 s             │
                  ╰────────────────────────     ▼
    time     ─────┴─▲─────────────────●────────────────────────────────────
                    │ candidate       │ confirmed (update() returns True)
                    │ = last_shift_t  │ settle_s = 0.5 s after the last movement
                    └─ refractory_s = 3 s: no other candidate before this ends ─┘

1. **Candidate** — the head is more than ``threshold_m`` (0.10 m, 3-D) away from where it
   was at some moment within the last ``window_s`` (0.5 s): it moves at a mean speed of at
   least ``threshold_m / window_s`` = 0.2 m/s.  A stroll of 1 m over 10 s (0.1 m/s) moves
   0.05 m per half second and never makes one; neither does a jump across a gap in the
   stream (no sample within the window to compare with).
2. **Settling** — the candidate is followed: each time the head gets more than
   ``threshold_m`` away from the *anchor* (first the candidate's point), the anchor moves
   there.  The head has *settled* once it stays within ``threshold_m`` of the anchor for
   ``settle_s`` (0.5 s).  ``settle_s = window_s`` makes settling the exact complement of
   stage 1: a head still moving at 0.2 m/s or more never settles.  (With 0.4 s, a walk at
   0.2–0.25 m/s would "settle" while still walking and count once as it starts.)  Moving the
   anchor rather than dropping the candidate is what lets a big lean count: a lean of 0.25 m
   in 0.3 s passes the candidate point by 0.15 m.  A candidate that has not settled
   ``travel_window_s`` (2 s) after it was made is dropped: that is no posture shift.
3. **Confirmation** — when the head settles, the candidate is a shift if

   * the settled point is more than ``threshold_m`` from the point the head left (the
     window sample that made the candidate).  A one-frame tracker glitch of 0.5 m that comes
     back settles where it started and does not count; neither does a head bob;
   * and the movement is no relocation: the head's *horizontal* (x, z) distance from the
     settled point to every position it had from ``travel_window_s`` before the candidate
     until now is at most ``max_travel_m`` (0.4 m).  ``travel_window_s =
     max_travel_m / (threshold_m / window_s)`` = 0.4 / 0.2 = 2 s, so any walk fast enough to
     make a candidate and lasting 2 s has covered more than 0.4 m; the approach of 2.2 m at
     0.5 m/s, a step aside of 0.95 m in 3 s, a brisk 2 m at 1 m/s do not count.  Vertical
     movement (sitting down, standing up) is no travel.

   A walk that ends with the participant standing still therefore counts **once** when its
   horizontal extent over the travel window is at most 0.4 m (one step of 0.3 m: it cannot
   be told from a weight shift) and **not at all** otherwise.

The shift's time, ``last_shift_t``, is the candidate's (when the head passed
``threshold_m``); :meth:`PostureShiftDetector.update` returns ``True`` and ``count`` goes up
when it is confirmed, between ``settle_s`` and ``travel_window_s`` later (0.5 s after a
quick lean).  After a shift no candidate is made before ``last_shift_t + refractory_s`` and
the short history is forgotten, so one movement counts once.

Memory is bounded whatever the sample rate: the short history keeps at most about 32
samples per ``window_s``, the horizontal track at most about 16 per ``travel_window_s``
over the last ``2 × travel_window_s`` (a candidate reaches back ``travel_window_s`` and
lives at most that long).

Known limits: a glitch sample kept in the horizontal track (it is downsampled, so that
depends on its phase) can make a real shift within ``travel_window_s`` after it look like a
relocation: the detector errs towards fewer shifts.  A step of at most ``max_travel_m`` is a
shift.  A glitch while a candidate settles moves the anchor twice and delays confirmation.

Pure: no clock is read; time comes with each sample (the desk clock of
:class:`~woz_app.control.input_samples.TrackerSample`).

>>> d = PostureShiftDetector()
>>> d.update_position(0.0, (0.0, 1.6, 1.2)), d.update_position(0.1, (0.0, 1.6, 1.2))
(False, False)
>>> d.update_position(0.3, (0.15, 1.6, 1.2)), d.count   # 0.15 m in 0.2 s: a candidate
(False, 0)
>>> d.update_position(0.6, (0.16, 1.6, 1.2)), d.update_position(0.8, (0.15, 1.6, 1.2))
(False, True)
>>> d.count, d.last_shift_t   # confirmed 0.5 s after, dated when the head moved
(1, 0.3)
>>> d.update_position(1.0, (0.5, 1.6, 1.2)), d.count   # refractory
(False, 1)
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterable
from dataclasses import dataclass

from woz_app.control.input_samples import TrackerSample, Vec3

__all__ = ["PostureShiftDetector"]

_SAMPLES_PER_WINDOW = 32
"""Short-history samples kept per ``window_s`` (at most)."""

_TRACK_PER_WINDOW = 16
"""Horizontal-track samples kept per ``travel_window_s`` (at most)."""


@dataclass(slots=True)
class _Candidate:
    """A displacement being followed until the head settles (stage 2)."""

    t: float
    """When the head passed ``threshold_m`` (s): the shift's time if confirmed."""
    left: Vec3
    """The window sample the head moved away from (m)."""
    anchor: Vec3
    """Where the head is settling (m): moved whenever the head gets ``threshold_m`` away."""
    anchor_t: float
    """When the anchor last moved (s)."""


class PostureShiftDetector:
    """Count quick head displacements that settle, not walks, with a refractory period.

    Parameters
    ----------
    threshold_m
        The displacement (m, 3-D distance, positive) that makes a candidate; also the radius
        the head must stay within to settle and the least net displacement of a shift.
    window_s
        How far back (s, positive) the displacement is measured: a candidate is a
        displacement beyond ``threshold_m`` from any sample at most this old.
    refractory_s
        After a shift, no other candidate for this long from the shift's time (s, >= 0).
    settle_s
        How long (s, positive) the head must stay within ``threshold_m`` of one point to
        have settled.
    max_travel_m
        The most horizontal (x, z) distance (m, positive) between the settled point and the
        head's positions over the travel window for the movement to be a posture shift; more
        is a relocation (a walk).
    travel_window_s
        How far before the candidate the travel is measured (s, positive); also how long a
        candidate may take to settle before it is dropped.

    Attributes
    ----------
    count
        Shifts confirmed so far (what the runtime feeds as ``participant.posture_shift``).
    last_shift_t
        Time of the last confirmed shift (s, the samples' clock): when the head passed
        ``threshold_m``, before it settled; or ``None``.

    Raises
    ------
    ValueError
        A parameter that is not finite or out of its range.
    """

    def __init__(
        self,
        threshold_m: float = 0.10,
        window_s: float = 0.5,
        refractory_s: float = 3.0,
        settle_s: float = 0.5,
        max_travel_m: float = 0.4,
        travel_window_s: float = 2.0,
    ) -> None:
        for name, value in (
            ("threshold_m", threshold_m),
            ("window_s", window_s),
            ("settle_s", settle_s),
            ("max_travel_m", max_travel_m),
            ("travel_window_s", travel_window_s),
        ):
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be a positive finite number, not {value!r}")
        if not (math.isfinite(refractory_s) and refractory_s >= 0.0):
            raise ValueError(f"refractory_s must be a finite number >= 0, not {refractory_s!r}")
        self.threshold_m = float(threshold_m)
        self.window_s = float(window_s)
        self.refractory_s = float(refractory_s)
        self.settle_s = float(settle_s)
        self.max_travel_m = float(max_travel_m)
        self.travel_window_s = float(travel_window_s)
        self.count = 0
        self.last_shift_t: float | None = None
        self._recent: deque[tuple[float, Vec3]] = deque()
        self._track: deque[tuple[float, float, float]] = deque()  # (t, x, z)
        self._candidate: _Candidate | None = None
        self._last_t: float | None = None

    def update(self, sample: TrackerSample) -> bool:
        """Feed one sample; return whether it confirms a new shift (then ``count`` went up)."""
        return self.update_position(sample.t, sample.position)

    def update_position(self, t: float, position: Vec3) -> bool:
        """Feed the head ``position`` (m) at time ``t`` (s); return whether a shift was confirmed.

        A sample not after the previous one, or with a non-finite time or coordinate, is
        ignored (``False``): the device gate drops those already, this only guards the state.
        """
        if not math.isfinite(t) or not all(math.isfinite(c) for c in position):
            return False
        if self._last_t is not None and t <= self._last_t:
            return False
        self._last_t = t
        here = (float(position[0]), float(position[1]), float(position[2]))
        self._remember_track(t, here)
        if self._candidate is not None:
            return self._follow(self._candidate, t, here)
        if self.last_shift_t is not None and t < self.last_shift_t + self.refractory_s:
            return False
        recent = self._recent
        oldest = t - self.window_s
        while recent and recent[0][0] < oldest:
            recent.popleft()
        far_sq, left = self.threshold_m * self.threshold_m, None
        for _, point in recent:
            d_sq = _distance_sq(here, point)
            if d_sq > far_sq:
                far_sq, left = d_sq, point
        if left is not None:
            self._candidate = _Candidate(t, left, here, t)
            recent.clear()
            return False
        # Keep at most about 32 samples a window (a 1 kHz tracker would otherwise make each
        # update compare with 500): positions closer in time than this change too little.
        if not recent or t - recent[-1][0] >= self.window_s / _SAMPLES_PER_WINDOW:
            recent.append((t, here))
        return False

    def _remember_track(self, t: float, here: Vec3) -> None:
        """Add ``here`` to the downsampled horizontal track; forget what no candidate needs."""
        track = self._track
        if not track or t - track[-1][0] >= self.travel_window_s / _TRACK_PER_WINDOW:
            track.append((t, here[0], here[2]))
        oldest = t - 2.0 * self.travel_window_s
        while track and track[0][0] < oldest:
            track.popleft()

    def _follow(self, candidate: _Candidate, t: float, here: Vec3) -> bool:
        """Follow the pending ``candidate`` with the sample ``here`` at ``t``; True: confirmed."""
        if t - candidate.t > self.travel_window_s:
            self._end_candidate()  # it never settled (or the stream had a long gap)
            return False
        if _distance_sq(here, candidate.anchor) > self.threshold_m * self.threshold_m:
            candidate.anchor, candidate.anchor_t = here, t
            return False
        if t - candidate.anchor_t < self.settle_s:
            return False
        self._end_candidate()
        if not self._is_shift(candidate, here):
            return False
        self.count += 1
        self.last_shift_t = candidate.t
        return True

    def _is_shift(self, candidate: _Candidate, settled: Vec3) -> bool:
        """Whether the head, ``settled`` there, left its point and travelled little sideways."""
        limit = self.threshold_m * self.threshold_m
        if _distance_sq(settled, candidate.left) <= limit:
            return False  # it came back: a glitch or a bob
        ax, _, az = settled
        since = candidate.t - self.travel_window_s
        travel_sq = self.max_travel_m * self.max_travel_m
        return all(
            (ax - x) ** 2 + (az - z) ** 2 <= travel_sq for tt, x, z in self._track if tt >= since
        )

    def _end_candidate(self) -> None:
        """Stop following the candidate; the next one needs a displacement from here on."""
        self._candidate = None
        self._recent.clear()

    def feed(self, samples: Iterable[TrackerSample]) -> int:
        """Feed samples in order; return how many new shifts they confirmed."""
        return sum(1 for sample in samples if self.update(sample))

    def reset(self) -> None:
        """Forget the histories, any candidate, the count and the last shift (a new session)."""
        self.count = 0
        self.last_shift_t = None
        self._recent.clear()
        self._track.clear()
        self._candidate = None
        self._last_t = None


def _distance_sq(a: Vec3, b: Vec3) -> float:
    """Squared 3-D distance between ``a`` and ``b`` (m²)."""
    return (a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2 + (a[2] - b[2]) ** 2
