"""A tracker that reads a Lab Streaming Layer stream (pylsl), time-corrected to the desk clock.

The source resolves a stream by name or type (``lsl:name=Head``, ``lsl:type=Mocap``), opens a
:class:`pylsl.StreamInlet` and pulls chunks on its thread.  Channels follow a
:class:`~woz_app.devices.message_layout.MessageLayout` (default ``x y z``; ``t`` is not
allowed: LSL carries its own timestamps); a sample of the wrong length or with text in it is
``malformed``.  Until a stream is found, and after one is lost, the source keeps looking and
says so in ``health().error``.

**Time.**  An LSL sample carries the sender's ``local_clock()`` when it was captured, ``ts``.
Three clocks are involved, and the desk time of the sample is::

    desk_t = ts + offset − (local_clock() − now())
             └────┬───┘   └──────────┬──────────┘
     this machine's LSL clock   LSL clock − desk clock, read back to back

* ``offset = inlet.time_correction()`` is liblsl's estimate (refreshed in the background,
  re-read every ``correction_every_s``) of *receiver LSL clock − sender LSL clock*: adding it
  moves ``ts`` onto this machine's LSL clock (zero on one machine, the network clock offset
  between two);
* ``local_clock()`` and the desk clock ``now()`` both tick in seconds on this machine but from
  different zeros; their difference is read as the midpoint of ``local_clock()`` calls around
  one ``now()`` (the narrowest of three tries) each time a chunk arrives, so a desk clock that
  is offset, restarted or from another source is followed;
* the result is clamped to the arrival time: a sample cannot come from the desk's future, and
  an offset estimate that wobbles must not put it there.

So ``TrackerSample.t`` is when the head *was* there on the desk clock, earlier than its
arrival by the transport latency, which is what gaze wants to compensate.  Ordering and
duplicates are judged on ``ts`` (see :mod:`~woz_app.devices.tracker_source`).  Without a clock
offset yet (``time_correction`` timed out) samples are stamped on arrival and the error line
says so.

pylsl (and the liblsl it loads) is imported when the thread starts, not with this module.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from typing import Any

from woz_app.devices.calibration import Calibration
from woz_app.devices.errors import DeviceOpenError, TrackerSpecError
from woz_app.devices.message_layout import DEFAULT_LAYOUT, MessageLayout
from woz_app.devices.tracker_source import (
    DEFAULT_CAPACITY,
    DEFAULT_STALE_AFTER_S,
    DropReason,
    TrackerSource,
)

__all__ = ["LslTracker", "desk_time"]

_PULL_TIMEOUT_S = 0.1  # longest pull_chunk wait: bounds how long stop() waits
_MAX_CHUNK = 256
_BUFFER_S = 10  # liblsl's own buffer (s at the nominal rate) while we do not pull
_OPEN_TIMEOUT_S = 2.0  # opening the data connection, the first clock offset


def _pylsl() -> Any:
    try:
        import pylsl  # loads liblsl: only when a source starts
    except (ImportError, OSError, RuntimeError) as exc:
        raise DeviceOpenError(f"LSL tracker: pylsl/liblsl cannot be loaded ({exc})") from None
    return pylsl


def desk_time(ts: float, offset: float, lsl_minus_desk: float, arrival: float) -> float:
    """Map an LSL timestamp to the desk clock (s), no later than ``arrival``.

    Parameters
    ----------
    ts
        The sample's timestamp, the sender's ``local_clock()`` (s).
    offset
        ``time_correction()``: receiver LSL clock − sender LSL clock (s).
    lsl_minus_desk
        This machine's ``local_clock()`` − the desk clock, read at the same moment (s).
    arrival
        Desk-clock time the sample was pulled (s).

    >>> desk_time(100.0, 0.5, 90.0, arrival=11.0)   # 100 + 0.5 on our LSL clock = desk 10.5
    10.5
    >>> desk_time(100.0, 2.0, 90.0, arrival=11.0)   # would be 12.0: clamped to the arrival
    11.0
    """
    return min(ts + offset - lsl_minus_desk, arrival)


class LslTracker(TrackerSource):
    """Tracker samples from an LSL stream.

    Parameters
    ----------
    now
        The desk clock (s).
    name, stream_type
        Resolve the stream whose ``name`` (or else ``type``) is this; exactly one is given.
    layout
        What the channels are (default ``x y z``; no ``t``).
    calibration
        Tracker → scene map (default identity).
    resolve_timeout_s
        How long one attempt to find the stream waits (s, positive); the source retries.
    correction_every_s
        How often the clock offset is re-read from liblsl (s, positive).
    capacity, stale_after_s
        As for :class:`~woz_app.devices.tracker_source.TrackerSource`.

    Raises
    ------
    TrackerSpecError
        Neither or both of ``name`` and ``stream_type``, or a layout with ``t``.
    """

    def __init__(
        self,
        now: Callable[[], float],
        *,
        name: str | None = None,
        stream_type: str | None = None,
        layout: MessageLayout = DEFAULT_LAYOUT,
        calibration: Calibration | None = None,
        resolve_timeout_s: float = 0.5,
        correction_every_s: float = 2.0,
        capacity: int = DEFAULT_CAPACITY,
        stale_after_s: float = DEFAULT_STALE_AFTER_S,
    ) -> None:
        if (name is None) == (stream_type is None):
            raise TrackerSpecError("LSL tracker: give a stream name or a stream type (one)")
        if layout.has_time:
            raise TrackerSpecError("LSL tracker: the layout has no 't' (LSL timestamps it)")
        for label, value in (
            ("resolve_timeout_s", resolve_timeout_s),
            ("correction_every_s", correction_every_s),
        ):
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{label} must be positive, not {value!r}")
        self.prop, self.value = ("name", name) if name is not None else ("type", stream_type)
        super().__init__(
            f"lsl {self.prop}={self.value}",
            now,
            calibration=calibration,
            capacity=capacity,
            stale_after_s=stale_after_s,
        )
        self.layout = layout
        self.resolve_timeout_s = resolve_timeout_s
        self.correction_every_s = correction_every_s
        self._offset: float | None = None

    @property
    def clock_offset_s(self) -> float | None:
        """The last ``time_correction()`` read (s), or ``None`` before one was had."""
        return self._offset

    def _open(self) -> None:
        _pylsl()  # fail in start(), on the caller's thread, when liblsl is missing

    def _run(self, stop: threading.Event) -> None:
        pylsl = _pylsl()
        while not stop.is_set():
            inlet = self._connect(pylsl, stop)
            if inlet is None:
                return
            try:
                self._pull(pylsl, inlet, stop)
            except pylsl.LostError:
                self._set_error(f"LSL stream {self.prop}={self.value} lost; looking for it")
            finally:
                inlet.close_stream()

    def _connect(self, pylsl: Any, stop: threading.Event) -> Any:
        """Resolve and open the stream; ``None`` when stopped first."""
        self._set_error(f"looking for an LSL stream {self.prop}={self.value}")
        while not stop.is_set():
            found = pylsl.resolve_byprop(self.prop, self.value, 1, self.resolve_timeout_s)
            if not found:
                continue
            info = found[0]
            inlet = pylsl.StreamInlet(info, max_buflen=_BUFFER_S, recover=True)
            try:
                inlet.open_stream(timeout=_OPEN_TIMEOUT_S)
            except pylsl.TimeoutError:
                inlet.close_stream()
                continue  # it vanished between resolving and opening: look again
            problems = []
            if len(found) > 1:
                problems.append(f"{len(found)} streams match, reading {info.source_id()!r}")
            if info.channel_count() != len(self.layout.fields):
                problems.append(
                    f"the stream has {info.channel_count()} channels, the layout "
                    f"'{self.layout}' {len(self.layout.fields)}: every sample is malformed"
                )
            try:
                self._offset = float(inlet.time_correction(timeout=_OPEN_TIMEOUT_S))
            except pylsl.TimeoutError:
                self._offset = None
                problems.append("no clock offset from the stream yet: stamped on arrival")
            self._set_error("; ".join(problems) or None)
            return inlet
        return None

    def _lsl_minus_desk(self, pylsl: Any) -> float:
        best_width, best = math.inf, 0.0
        for _ in range(3):
            before = pylsl.local_clock()
            desk = self._now()
            after = pylsl.local_clock()
            if after - before < best_width:
                best_width, best = after - before, (before + after) / 2 - desk
        return best

    def _pull(self, pylsl: Any, inlet: Any, stop: threading.Event) -> None:
        next_correction = self._now() + self.correction_every_s
        while not stop.is_set():
            samples, stamps = inlet.pull_chunk(
                timeout=_PULL_TIMEOUT_S, max_samples=_MAX_CHUNK, min_samples=1
            )
            arrival = self._now()
            if arrival >= next_correction:
                next_correction = arrival + self.correction_every_s
                try:
                    self._offset = float(inlet.time_correction(timeout=0.0))
                except pylsl.TimeoutError:
                    pass  # keep the last estimate
            if not stamps:
                continue
            diff = self._lsl_minus_desk(pylsl)
            offset = self._offset
            for values, ts in zip(samples, stamps, strict=False):
                raw = self.layout.unpack(values)
                if raw is None:
                    self._reject(DropReason.MALFORMED)
                    continue
                t = None if offset is None else desk_time(float(ts), offset, diff, arrival)
                self._offer(raw.position, raw.orientation, device_t=ts, t=t)
