"""The playback clock: which stream sample is heard at which session time.

The stream's sample position is the master clock for everything that must stay with the sound
(viseme and gesture tracks): a clip's time is *the number of its samples that have been heard*
divided by the rate, never the session time elapsed since it started.  A sound card's crystal
and the computer's clock differ by tens of parts per million, which over a 10-minute clip is
tens of milliseconds; following the samples keeps the lips on the sound however long it plays.

Each audio callback gives one observation: the position of its buffer's first sample and the
session time that sample will be heard (the callback's own time plus the output latency the
device reports, ``outputBufferDacTime − currentTime`` in PortAudio terms).  A callback can only
run *late*, so an observation is an upper bound on the truth, and the callback's own time is a
lower bound (nothing is heard before it is mixed).  The mapping is filtered in two parts, kept
apart on purpose:

* the **phase** — the session time of the latest position — follows the lower envelope of the
  observations: an observation earlier than the prediction is taken as it is, a later one moves
  the estimate by a first-order filter with time constant ``phase_time_s`` (0.25 s)::

      predicted  t̂ = t_ref + (p − p_ref) · spp          error  e = t_obs − t̂
      update     t_ref ← t_obs                                     if e < 0
                 t_ref ← t̂ + g·e,  g = 1 − exp(−Δp / (rate · τ))   otherwise
                 t_ref ← max(t_ref, callback time),   p_ref ← p

* the **rate** — seconds per sample, ``spp`` — is the slope between the filtered phase now and
  the filtered phase 5 to 30 s of samples ago, clamped to ±0.2 % of nominal.

A sudden shift of the callbacks (JACK reordering its graph after a client connects, say) is
then absorbed by the phase within about a second, without the rate swinging the way the rate
integrator of a second-order loop does (measured: a 2.6 ms step drove such a loop 1 % off).
A drifting device costs the phase only ``drift · τ`` of lag (200 ppm: 50 µs) before its rate is
learned.  An observation flagged as a discontinuity (the host reported an underflow: the device
may have played silence, so later samples are heard later) restarts the rate's baseline but not
the phase, which absorbs the jump; anchoring the phase on that one observation would trust the
callback most likely to be late.  An observation more than ``reset_s`` off the prediction (a
stall, another backend taking over) restarts the filter.

This module is pure: time is always a parameter.
"""

from __future__ import annotations

import collections
import math

__all__ = ["PlaybackClock"]


class PlaybackClock:
    """Map stream sample positions to session times heard, from per-callback observations.

    Parameters
    ----------
    sample_rate_hz
        The stream's nominal rate (the filter starts from ``1 / sample_rate_hz`` s per sample).
    phase_time_s
        Time constant of the phase filter (default 0.25 s).
    reset_s
        An observation this far from the prediction restarts the filter (default 50 ms).

    Notes
    -----
    :meth:`heard_position` never goes backwards for non-decreasing query times (it holds its
    last answer rather than step back when a new observation moves the estimate) and never
    runs past the end of the last buffer observed (a stalled stream freezes the clock).
    """

    _RATE_BASELINE_MIN_S = 5.0
    _RATE_BASELINE_MAX_S = 30.0
    _RATE_LIMIT = 0.002

    def __init__(
        self, sample_rate_hz: float, *, phase_time_s: float = 0.25, reset_s: float = 0.05
    ) -> None:
        if sample_rate_hz <= 0 or phase_time_s <= 0 or reset_s <= 0:
            raise ValueError("sample rate, phase time and reset must be positive")
        self.sample_rate_hz = float(sample_rate_hz)
        self.phase_time_s = float(phase_time_s)
        self.reset_s = float(reset_s)
        self._nominal_spp = 1.0 / self.sample_rate_hz
        self._spp = self._nominal_spp
        self._p_ref = 0.0
        self._t_ref = 0.0
        self._locked = False
        self._end = 0.0
        self._history: collections.deque[tuple[float, float]] = collections.deque()
        self._last_query_t = -math.inf
        self._last_answer = -math.inf
        self._baseline_from = 0.0
        self.resets = 0
        """How many times the filter restarted (the first observation not counted)."""
        self.discontinuities = 0
        """Observations flagged as discontinuities (host underflows)."""
        self.last_error_s = 0.0
        """The last observation's error against the prediction (s), for diagnostics."""

    @property
    def locked(self) -> bool:
        """Whether at least one observation has been made."""
        return self._locked

    @property
    def rate_hz(self) -> float:
        """The estimated true sample rate of the device, in samples per session second."""
        return 1.0 / self._spp

    @property
    def end_position(self) -> float:
        """The end of the last buffer observed (its first sample plus its frames)."""
        return self._end

    def observe(
        self,
        position: float,
        frames: int,
        heard_t: float,
        *,
        not_before: float = -math.inf,
        discontinuity: bool = False,
    ) -> None:
        """Take one callback's observation.

        Parameters
        ----------
        position
            Stream position of the buffer's first sample (samples since the stream began).
            Positions must not go backwards; an observation at or before the previous one is
            ignored.
        frames
            The buffer's length in frames.
        heard_t
            Session time (s) at which that first sample is heard, as observed: the callback's
            time plus the reported latency, which is never *earlier* than the truth (the
            callback only runs late).
        not_before
            The callback's own time: the sample cannot be heard before it was mixed.
        discontinuity
            The host flagged an underflow before this buffer: restart the rate's baseline.
        """
        if not self._locked:
            self._restart(position, heard_t)
        else:
            dp = position - self._p_ref
            if dp <= 0:
                return
            predicted = self._t_ref + dp * self._spp
            error = heard_t - predicted
            self.last_error_s = error
            if abs(error) > self.reset_s:
                self.resets += 1
                self._restart(position, heard_t)
            else:
                if error < 0.0:  # every observation is an upper bound on the truth
                    t = heard_t
                else:
                    t = predicted + error * (
                        1.0 - math.exp(-dp * self._nominal_spp / self.phase_time_s)
                    )
                self._t_ref = max(t, not_before)
                self._p_ref = position
                if discontinuity:
                    self._restart_rate_baseline()
                self._learn_rate()
        self._end = max(self._end, position + frames)

    def _restart(self, position: float, heard_t: float) -> None:
        self._locked = True
        self._p_ref = position
        self._t_ref = heard_t
        self._spp = self._nominal_spp
        self._history.clear()
        self._history.append((position, heard_t))
        self._baseline_from = position
        self.last_error_s = 0.0

    def _restart_rate_baseline(self) -> None:
        # The phase is still settling onto the jump: start the new baseline once it has
        # (four time constants on), or the settling would read as a rate.
        self.discontinuities += 1
        self._history.clear()
        self._baseline_from = self._p_ref + 4.0 * self.phase_time_s * self.sample_rate_hz

    def _learn_rate(self) -> None:
        history = self._history
        span = self.sample_rate_hz
        if not history:
            if self._p_ref >= self._baseline_from:
                history.append((self._p_ref, self._t_ref))
            return
        if self._p_ref - history[-1][0] >= span:  # one point per second of samples
            history.append((self._p_ref, self._t_ref))
        while len(history) > 2 and self._p_ref - history[1][0] >= self._RATE_BASELINE_MAX_S * span:
            history.popleft()
        p_old, t_old = history[0]
        if self._p_ref - p_old >= self._RATE_BASELINE_MIN_S * span:
            spp = (self._t_ref - t_old) / (self._p_ref - p_old)
            low = self._nominal_spp * (1.0 - self._RATE_LIMIT)
            high = self._nominal_spp * (1.0 + self._RATE_LIMIT)
            self._spp = min(max(spp, low), high)

    def time_of(self, position: float) -> float | None:
        """Return the session time at which stream sample ``position`` is heard.

        Extrapolates linearly from the latest estimate; ``None`` before any observation.
        """
        if not self._locked:
            return None
        return self._t_ref + (position - self._p_ref) * self._spp

    def position_at(self, t: float) -> float | None:
        """Return the (fractional) stream position heard at session time ``t``, unclamped."""
        if not self._locked:
            return None
        return self._p_ref + (t - self._t_ref) / self._spp

    def heard_position(self, t: float) -> float | None:
        """Return the stream position heard at ``t``: monotonic, and held at a stall.

        The value is :meth:`position_at` clamped to ``[0, end_position]`` and, for a ``t`` not
        earlier than the previous query's, to at least the previous answer.  ``None`` before
        any observation.
        """
        p = self.position_at(t)
        if p is None:
            return None
        p = min(max(p, 0.0), self._end)
        if t >= self._last_query_t:
            p = max(p, self._last_answer)
            self._last_query_t = t
            self._last_answer = p
        return p
