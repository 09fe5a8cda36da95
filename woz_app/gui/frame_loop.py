"""The frame loop: a ``QTimer`` tick on the main thread (DESIGN §9).

Each tick reads the clock once, runs the tick hooks with that time (the utterance controller
takes the audio engine's news there, and the living character its inputs, before the motion
is sampled), samples the motion, runs the pose hooks (the living character logs its
behaviours' decisions), hands
the pose to every view and to the controller (which logs ``character_state`` at 10 Hz during
a session) and lets the controller check the session log.  An exception inside a tick is
caught at the tick boundary, reported (once per distinct message, so a persistent fault does
not flood the log) and the loop goes on with the next tick.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable

from PySide6.QtCore import QObject, Qt, QTimer, Signal

from woz_app.control import DeskController, Level
from woz_app.gui.gl_view import CharacterView
from woz_app.motion import Motion, Pose

__all__ = ["FrameLoop"]

_log = logging.getLogger(__name__)


class FrameLoop(QObject):
    """Drive the views at ``rate_hz``.

    Parameters
    ----------
    motion
        The character's motion; sampled at the clock's time.
    now
        The animation clock: seconds, monotonic (the composition root passes a started
        :class:`~woz_app.session.SessionClock`'s ``now``).
    controller
        Receives ``poll()`` each tick and the reports of failed ticks.
    rate_hz
        Tick rate (60–120 Hz sensible; default 90).
    """

    ticked = Signal(float)
    """Emitted after each successful tick with the animation time."""

    def __init__(
        self,
        motion: Motion,
        now: Callable[[], float],
        controller: DeskController,
        rate_hz: float = 90.0,
        parent: QObject | None = None,
    ) -> None:
        super().__init__(parent)
        if not 1.0 <= rate_hz <= 240.0:
            raise ValueError(f"frame rate must be in [1, 240] Hz, got {rate_hz}")
        self.motion = motion
        self._now = now
        self._controller = controller
        self.views: list[CharacterView] = []
        self._timer = QTimer(self)
        self._timer.setTimerType(Qt.TimerType.PreciseTimer)
        self._timer.setInterval(round(1000.0 / rate_hz))
        self._timer.timeout.connect(self.tick)
        self._last_error: str | None = None
        self.ticks = 0
        self.sample_ms = 0.0
        self.hooks_ms = 0.0
        self.tick_hooks: list[Callable[[float], object]] = []
        """Called with the tick's time before the motion is sampled."""
        self.pose_hooks: list[Callable[[float, Pose], object]] = []
        """Called with the tick's time and pose after the motion is sampled."""

    def start(self) -> None:
        """Start ticking."""
        self._timer.start()

    def stop(self) -> None:
        """Stop ticking."""
        self._timer.stop()

    @property
    def running(self) -> bool:
        """Whether the timer runs."""
        return self._timer.isActive()

    def add_view(self, view: CharacterView) -> None:
        """Also feed ``view`` each tick."""
        if view not in self.views:
            self.views.append(view)

    def remove_view(self, view: CharacterView) -> None:
        """Stop feeding ``view``."""
        if view in self.views:
            self.views.remove(view)

    def tick(self) -> None:
        """One frame: clock → motion → views; faults are reported, never raised."""
        try:
            t = self._now()
            start = time.perf_counter()
            for hook in self.tick_hooks:
                hook(t)
            self.hooks_ms = (time.perf_counter() - start) * 1e3
            start = time.perf_counter()
            pose = self.motion.sample(t)
            self.sample_ms = (time.perf_counter() - start) * 1e3
            for pose_hook in self.pose_hooks:
                pose_hook(t, pose)
            for view in self.views:
                view.set_pose(pose, self.sample_ms)
            self._controller.on_frame(pose)
            self._controller.poll()
        except Exception as exc:  # the frame-tick boundary (house style rule 15)
            message = f"The frame loop failed: {type(exc).__name__}: {exc}"
            if message != self._last_error:
                self._last_error = message
                _log.exception("frame tick failed")
                self._controller.report(Level.ERROR, message, "frame")
            return
        self._last_error = None
        self.ticks += 1
        self.ticked.emit(t)
