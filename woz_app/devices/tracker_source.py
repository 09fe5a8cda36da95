"""What every tracker source shares: the sample gate, the bounded queue, the thread, health.

A tracker source is a thread that receives raw samples (UDP packets, LSL chunks, rows of a
file, the wizard's drags), passes each through a :class:`SampleGate` and puts what passes
into a bounded queue that the frame loop empties once per frame with
:meth:`TrackerSource.drain`::

    device ──raw──▶ gate ──TrackerSample──▶ queue (capacity N) ──drain()──▶ frame loop
                     │ nan, out_of_range, malformed,    │ overflow: the OLDEST queued sample
                     │ out_of_order, duplicate: counted │ is dropped and counted
                     ▼ and dropped                      ▼

**The gate** (checks in this order; the first that fails names the drop):

``malformed``
    A position that is not three real numbers, an orientation that is not four (or is zero),
    a device time that is not a number; sources also count packets they cannot parse, of the
    wrong length or sent to an unknown address.
``nan``
    A value that is not finite.
``out_of_range``
    A coordinate whose magnitude exceeds the limit ``max_coordinate``
    (:mod:`woz_app.limits`), before calibration.
``duplicate``
    The same time and the same values as the last accepted sample (a resent packet).
``out_of_order``
    A time not after the last accepted sample's.

"Time" is the device's own time where the source has one (an LSL timestamp, a ``t`` field
of an OSC message, a replayed row), else the desk-clock time of arrival.  Without a device
time a sample is stamped on arrival, which is always later, so a still head repeating the
same position is never a duplicate and never goes stale.

**Times.**  Each accepted sample is a :class:`~woz_app.control.input_samples.TrackerSample`
whose ``t`` is on the desk clock (the ``now`` the source was given): the arrival time, or the
device time mapped to the desk clock where the source knows how (LSL, replay).  The gate keeps
``t`` strictly increasing: a mapped time that falls at or before the previous one (a clock
offset estimate moved) is moved just after it.

**Calibration** (:class:`~woz_app.devices.calibration.Calibration`) is applied after the
checks, so the duplicate check compares what the device sent.

**Health.**  ``rate_hz`` counts accepted samples over the last 2 s (over the time since
``start`` when that is shorter); a source is ``stale`` when no sample was accepted within
``stale_after_s`` of the desk clock (a source that sends only rejected samples is stale too:
the character has nothing to look at).  ``accepted`` counts samples that passed the gate, so
``accepted - dropped["overflow"]`` of them reached :meth:`~TrackerSource.drain`.

**Threads.**  :meth:`~TrackerSource.start` opens the device in the caller's thread (so a port
in use raises there) and starts a non-daemon thread; :meth:`~TrackerSource.stop` sets the stop
event, joins with a timeout and closes the device.  Both are idempotent and a stopped source
can be started again.  A bad sample never ends the thread; an unexpected exception at the run
loop's boundary ends it with the message in ``health().error``.
"""

from __future__ import annotations

import itertools
import math
import numbers
import threading
from abc import ABC, abstractmethod
from collections import deque
from collections.abc import Callable, Iterable, Mapping, Sized
from enum import StrEnum
from types import TracebackType

from woz_app.control.input_samples import Quat, SourceHealth, TrackerSample, Vec3
from woz_app.devices.calibration import Calibration
from woz_app.limits import current_limits

__all__ = [
    "DEFAULT_CAPACITY",
    "DEFAULT_STALE_AFTER_S",
    "RATE_WINDOW_S",
    "DropReason",
    "SampleGate",
    "TrackerSource",
]

DEFAULT_CAPACITY = 1024
"""Samples a source queues before it drops the oldest (about 10 s of a 100 Hz tracker)."""
DEFAULT_STALE_AFTER_S = 0.5
"""A source with no accepted sample for this long (s) is stale."""
RATE_WINDOW_S = 2.0
"""The window (s) of :attr:`SourceHealth.rate_hz`."""
_RATE_TIMES = 8192  # arrival times kept for the rate (4 kHz over the window)
_MIN_QUAT_NORM = 1e-6


class DropReason(StrEnum):
    """Why the gate (or the queue) dropped a sample; the keys of ``SourceHealth.dropped``."""

    MALFORMED = "malformed"
    NAN = "nan"
    OUT_OF_RANGE = "out_of_range"
    DUPLICATE = "duplicate"
    OUT_OF_ORDER = "out_of_order"
    OVERFLOW = "overflow"


def _real(value: object) -> float | None:
    """``value`` as a float when it is a real number (not a bool, not text), else ``None``.

    numpy's numbers count (they register as :class:`numbers.Real`); an int too large for a
    float becomes ``inf`` (then dropped as not finite).
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        return None
    try:
        return float(value)
    except OverflowError:
        return math.inf


def _reals(values: object, count: int) -> tuple[float, ...] | None:
    """``count`` real numbers from a list, tuple or array, else ``None``."""
    if isinstance(values, str | bytes | bytearray | Mapping) or not isinstance(values, Iterable):
        return None
    if isinstance(values, Sized) and len(values) != count:
        return None
    items = tuple(itertools.islice(values, count + 1))
    if len(items) != count:
        return None
    reals = tuple(_real(v) for v in items)
    if any(n is None for n in reals):
        return None
    return tuple(n for n in reals if n is not None)


class SampleGate:
    """Check raw samples in order, count the drops, and make the accepted ones samples.

    Not thread-safe: a source calls it under its own lock.

    Parameters
    ----------
    calibration
        Applied to every accepted sample (``None``: the identity).
    max_coordinate
        The largest coordinate magnitude accepted (default: the limit ``max_coordinate`` in
        force when the gate is made).

    Attributes
    ----------
    accepted
        Samples accepted so far.
    dropped
        Samples dropped so far, by :class:`DropReason` value.
    """

    def __init__(
        self, calibration: Calibration | None = None, max_coordinate: float | None = None
    ) -> None:
        self._calibration = None if calibration is None or calibration.is_identity else calibration
        self._max = (
            max_coordinate if max_coordinate is not None else current_limits().max_coordinate
        )
        self.accepted = 0
        self.dropped: dict[str, int] = {}
        self._last_key: float | None = None
        self._last_raw: tuple[object, ...] | None = None
        self._last_t: float | None = None

    @property
    def last_t(self) -> float | None:
        """Desk-clock time of the last accepted sample, or ``None``."""
        return self._last_t

    def count(self, reason: DropReason) -> DropReason:
        """Count one sample dropped for ``reason`` and return ``reason``.

        Sources use it for what never reaches :meth:`check`: unparseable packets, a full
        queue.
        """
        self.dropped[reason.value] = self.dropped.get(reason.value, 0) + 1
        return reason

    def check(
        self,
        t: float,
        position: object,
        orientation: object | None = None,
        device_t: object | None = None,
    ) -> TrackerSample | DropReason:
        """Return the accepted sample, or the reason it was dropped (already counted).

        Parameters
        ----------
        t
            The desk-clock time to stamp it with (s): the arrival, or the device time
            mapped to the desk clock.
        position
            Three numbers in tracker units.
        orientation
            Four numbers ``(x, y, z, w)`` (normalised here), or ``None``.
        device_t
            The device's own time (s) used for order and duplicates, or ``None`` (then
            ``t`` is).
        """
        pos = _reals(position, 3)
        quat = None if orientation is None else _reals(orientation, 4)
        key = _real(t) if device_t is None else _real(device_t)
        stamp = _real(t)
        if pos is None or (orientation is not None and quat is None) or key is None:
            return self.count(DropReason.MALFORMED)
        if stamp is None:
            return self.count(DropReason.MALFORMED)
        values = (*pos, *(quat or ()), key, stamp)
        if not all(math.isfinite(v) for v in values):
            return self.count(DropReason.NAN)
        if any(abs(v) > self._max for v in pos):
            return self.count(DropReason.OUT_OF_RANGE)
        if quat is not None:
            norm = math.sqrt(sum(v * v for v in quat))
            if norm < _MIN_QUAT_NORM:
                return self.count(DropReason.MALFORMED)
            quat = tuple(v / norm for v in quat)
        raw = (key, *pos, *(quat or ()))
        if self._last_key is not None:
            if raw == self._last_raw:
                return self.count(DropReason.DUPLICATE)
            if key <= self._last_key:
                return self.count(DropReason.OUT_OF_ORDER)
        if self._last_t is not None and stamp <= self._last_t:
            stamp = math.nextafter(self._last_t, math.inf)
        position3: Vec3 = (pos[0], pos[1], pos[2])
        orientation4: Quat | None = None if quat is None else (quat[0], quat[1], quat[2], quat[3])
        if self._calibration is not None:
            position3, orientation4 = self._calibration.apply(position3, orientation4)
            if not all(math.isfinite(v) for v in position3):
                return self.count(DropReason.OUT_OF_RANGE)
        self._last_key, self._last_raw, self._last_t = key, raw, stamp
        self.accepted += 1
        return TrackerSample(stamp, position3, orientation4)


class TrackerSource(ABC):
    """A threaded tracker source: gate, bounded queue, health; subclasses read a device.

    Subclasses implement :meth:`_run` (the thread's loop, which returns when the stop event
    is set) and may implement :meth:`_open` (in :meth:`start`, on the caller's thread),
    :meth:`_wake` (unblock :meth:`_run` promptly on stop) and :meth:`_close`.  They hand
    samples to :meth:`_offer` and count what they cannot parse with :meth:`_reject`.

    Parameters
    ----------
    name
        What the desk shows (``osc 127.0.0.1:9000 /participant/head``).
    now
        The desk clock (s); called from the source's thread, so it must be thread-safe.
    calibration
        Tracker → scene map applied to every sample (``None``: the identity).
    capacity
        Queue length (samples, positive); when full the oldest sample is dropped.
    stale_after_s
        Health reports ``stale`` after this long (s, positive) without an accepted sample.
    """

    kind = "tracker"

    def __init__(
        self,
        name: str,
        now: Callable[[], float],
        *,
        calibration: Calibration | None = None,
        capacity: int = DEFAULT_CAPACITY,
        stale_after_s: float = DEFAULT_STALE_AFTER_S,
    ) -> None:
        if capacity < 1:
            raise ValueError(f"capacity must be at least 1, not {capacity}")
        if not (math.isfinite(stale_after_s) and stale_after_s > 0):
            raise ValueError(f"stale_after_s must be positive, not {stale_after_s!r}")
        self.name = name
        self._now = now
        self.calibration = calibration
        self.capacity = capacity
        self.stale_after_s = stale_after_s
        self._gate = SampleGate(calibration)
        self._lock = threading.Lock()  # gate, queue, arrival times, error
        self._queue: deque[TrackerSample] = deque()
        self._arrivals: deque[float] = deque(maxlen=_RATE_TIMES)
        self._last_arrival: float | None = None
        self._started_at: float | None = None
        self._error: str | None = None
        self._control = threading.Lock()  # start/stop
        self._stop_event = threading.Event()
        self._thread: threading.Thread | None = None

    # ------------------------------------------------------------------ life cycle
    def start(self) -> None:
        """Open the device and start the thread (nothing if it runs already).

        Raises
        ------
        DeviceOpenError
            The device cannot be opened (raised by the subclass's :meth:`_open`).
        """
        with self._control:
            if self._thread is not None and self._thread.is_alive():
                return
            self._stop_event = threading.Event()
            with self._lock:
                self._error = None
            self._open()
            self._started_at = self._now()
            thread = threading.Thread(
                target=self._thread_main,
                args=(self._stop_event,),
                name=f"tracker {self.name}",
                daemon=False,
            )
            self._thread = thread
            thread.start()

    def stop(self, timeout_s: float = 2.0) -> None:
        """Stop the thread, wait up to ``timeout_s`` for it, close the device (idempotent)."""
        with self._control:
            thread = self._thread
            if thread is None:
                return
            self._stop_event.set()
            self._wake()
            thread.join(timeout_s)
            if thread.is_alive():
                self._set_error(f"the reader thread did not stop within {timeout_s} s")
            self._thread = None
            self._close()

    @property
    def running(self) -> bool:
        """Whether the source's thread runs."""
        thread = self._thread
        return thread is not None and thread.is_alive()

    def __enter__(self) -> TrackerSource:
        self.start()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.stop()

    def _thread_main(self, stop: threading.Event) -> None:
        try:
            self._run(stop)
        except Exception as exc:  # the thread's run-loop boundary (house style rule 15)
            self._set_error(f"{type(exc).__name__}: {exc}".splitlines()[0])

    # ------------------------------------------------------------------ for subclasses
    @abstractmethod
    def _run(self, stop: threading.Event) -> None:
        """Read the device until ``stop`` is set, handing samples to :meth:`_offer`."""

    def _open(self) -> None:  # noqa: B027 - an optional hook
        """Open the device (on the caller's thread, before the thread starts)."""

    def _wake(self) -> None:  # noqa: B027 - an optional hook
        """Make a blocked :meth:`_run` notice the stop event soon."""

    def _close(self) -> None:  # noqa: B027 - an optional hook
        """Release the device (after the thread ended or the join timed out)."""

    def _offer(
        self,
        position: object,
        orientation: object | None = None,
        *,
        device_t: object | None = None,
        t: float | None = None,
    ) -> DropReason | None:
        """Gate one sample and queue it; return the drop reason or ``None``.

        ``t`` is the desk-clock time to stamp it with; by default the arrival, ``now()``.
        """
        with self._lock:
            # Read the clock under the lock: stamps then increase in the order samples pass
            # the gate even when two threads offer (a drag and the repeat of the last one).
            arrival = self._now()
            stamp = arrival if t is None else t
            result = self._gate.check(stamp, position, orientation, device_t)
            if isinstance(result, DropReason):
                return result
            if len(self._queue) >= self.capacity:
                self._queue.popleft()
                self._gate.count(DropReason.OVERFLOW)
            self._queue.append(result)
            self._arrivals.append(arrival)
            self._last_arrival = arrival
        return None

    def _reject(self, reason: DropReason = DropReason.MALFORMED) -> None:
        """Count a sample that could not even be parsed."""
        with self._lock:
            self._gate.count(reason)

    def _set_error(self, message: str | None) -> None:
        """Show ``message`` (one line) as the source's error; ``None`` clears it."""
        with self._lock:
            self._error = message

    # ------------------------------------------------------------------ for the frame loop
    def drain(self) -> list[TrackerSample]:
        """Return every queued sample, oldest first, and empty the queue."""
        with self._lock:
            samples = list(self._queue)
            self._queue.clear()
        return samples

    def health(self) -> SourceHealth:
        """Rate, counts, staleness and the last error, as of ``now()``."""
        now = self._now()
        with self._lock:
            start = now - RATE_WINDOW_S
            window = RATE_WINDOW_S
            if self._started_at is not None:
                window = min(window, max(now - self._started_at, 1e-3))
            recent = sum(1 for a in self._arrivals if a > now - window and a <= now)
            if len(self._arrivals) == self._arrivals.maxlen and self._arrivals[0] > start:
                span = max(now - self._arrivals[0], 1e-3)  # the kept times do not cover it
                rate = (len(self._arrivals) - 1) / span
            else:
                rate = recent / window
            stale = self._last_arrival is None or now - self._last_arrival > self.stale_after_s
            return SourceHealth(
                name=self.name,
                kind=self.kind,
                rate_hz=rate,
                accepted=self._gate.accepted,
                dropped=dict(self._gate.dropped),
                last_t=self._gate.last_t,
                stale=stale,
                running=self.running,
                error=self._error,
            )
