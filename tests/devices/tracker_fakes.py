"""Test helpers for the tracker sources: a settable clock and a source fed by hand."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

from woz_app.devices.tracker_source import TrackerSource


class FakeClock:
    """A desk clock that stays where the test puts it (thread-safe reads of one float)."""

    def __init__(self, t: float = 0.0) -> None:
        self.t = t

    def __call__(self) -> float:
        return self.t

    def advance(self, dt: float) -> float:
        self.t += dt
        return self.t


class ManualSource(TrackerSource):
    """A source whose thread only waits; tests call :meth:`offer` themselves."""

    def __init__(self, now: Callable[[], float], **kwargs: object) -> None:
        super().__init__("manual", now, **kwargs)  # type: ignore[arg-type]
        self.opened = 0
        self.closed = 0

    def offer(self, *args: object, **kwargs: object):
        return self._offer(*args, **kwargs)  # type: ignore[arg-type]

    def _open(self) -> None:
        self.opened += 1

    def _close(self) -> None:
        self.closed += 1

    def _run(self, stop: threading.Event) -> None:
        stop.wait()


def wait_for(condition: Callable[[], bool], timeout_s: float = 10.0) -> bool:
    """Poll ``condition`` until it holds or ``timeout_s`` passed; return whether it held.

    Used to wait for packets to cross a socket: the test then asserts on what arrived, never
    on how long it took.
    """
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.005)
    return condition()
