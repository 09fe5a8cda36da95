"""Watching the callback's counters: rate-limited warnings about underflows, errors, stalls.

The callback only counts (house style rule 18); the owner's :meth:`HealthWatch.check` turns
changes of the counts into one-line warnings, at most one line a second, and notices when no
buffer has been processed for a while.
"""

from __future__ import annotations

import math

from woz_app.audio.stream_core import StreamCore

__all__ = ["HealthWatch"]

_WARN_EVERY_S = 1.0


class HealthWatch:
    """Compare a :class:`~woz_app.audio.stream_core.StreamCore`'s counters with what was seen.

    Parameters
    ----------
    stall_s
        Report a stall when no buffer was processed for this long (s, positive).
    """

    def __init__(self, stall_s: float) -> None:
        if not stall_s > 0:
            raise ValueError("stall_s must be positive")
        self._stall_s = stall_s
        self._underflows = 0
        self._errors = 0
        self._lost = 0
        self._next_warning_t = -math.inf
        self._callbacks = 0
        self._since = -math.inf
        self._stalled = False

    def restart(self, callbacks: int, t: float) -> None:
        """Start watching for stalls from ``t`` (a backend started at ``callbacks``)."""
        self._callbacks = callbacks
        self._since = t
        self._stalled = False

    def check(self, core: StreamCore, name: str, t: float) -> list[str]:
        """Return the warnings due at session time ``t`` for the backend called ``name``."""
        messages = []
        if t >= self._next_warning_t:
            problems = []
            if core.underflows != self._underflows:
                problems.append(
                    f"{core.underflows - self._underflows} output underflow(s) "
                    f"(total {core.underflows})"
                )
                self._underflows = core.underflows
            if core.errors != self._errors:
                exc = core.last_error
                what = f"{type(exc).__name__}: {exc}" if exc is not None else "unknown"
                problems.append(
                    f"{core.errors - self._errors} callback error(s), buffers silenced "
                    f"(total {core.errors}; last {what})"
                )
                self._errors = core.errors
            lost = core.events.lost + core.observations.lost
            if lost != self._lost:
                problems.append(f"{lost - self._lost} audio record(s) read too late")
                self._lost = lost
            if problems:
                messages.append(f"audio {name}: " + "; ".join(problems))
                self._next_warning_t = t + _WARN_EVERY_S
        if core.callbacks != self._callbacks:
            self._callbacks = core.callbacks
            self._since = max(self._since, core.last_callback_t)
            self._stalled = False
        elif not self._stalled and t - self._since > self._stall_s:
            self._stalled = True
            messages.append(f"audio {name}: no buffer for {t - self._since:.2f} s")
        return messages
