"""The frame loop: a ``QTimer`` tick on the main thread (DESIGN §9).

Each tick reads the clock once, runs the tick hooks with that time (the utterance controller
takes the audio engine's news there, and the living character its inputs, before the motion
is sampled), samples the motion, runs the pose hooks (the living character logs its
behaviours' decisions), hands
the pose to every view and lets the controller check the session log.

``character_state`` (DESIGN §7) is logged at the exact ticks ``k / 10`` s of the session clock,
not at the frames' times: before a frame at ``t`` every tick due by ``t``
(:class:`~woz_app.control.character_state.StateTicks`) that lies before ``t`` is a sub-frame
of its own — the tick hooks at the tick's time, the motion sampled there, the pose hooks —
whose pose is logged (the views only get the frame's); a tick at the frame's own time is
logged from the frame's pose.  Every time the tree is sampled at is non-decreasing (its
stateful nodes, the clip layer among them, only go forward), so the session's origin on the
animation clock is never before the last frame.  An exception inside a tick is
caught at the tick boundary, reported (once per distinct message, so a persistent fault does
not flood the log) and the loop goes on with the next tick.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable

from PySide6.QtCore import QObject, Qt, QTimer, Signal

from woz_app.control import DeskController, DeskState, Level
from woz_app.control.character_state import StateTicks
from woz_app.gui.gl_view import CharacterView
from woz_app.motion import Motion, Pose

__all__ = ["TICK_AT_FRAME_S", "FrameLoop"]

TICK_AT_FRAME_S = 1e-9
"""A ``character_state`` tick this close before a frame is logged from the frame's pose (s)."""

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
        self.state_ticks = StateTicks()
        """The session's ``character_state`` ticks (started and stopped with the session)."""
        self._last_t: float | None = None
        controller.add_state_listener(self._on_session)

    def _on_session(self, state: DeskState) -> None:
        """Start the ``character_state`` ticks at the session's start, stop them at its end."""
        session = self._controller.session
        if state is DeskState.RUNNING and session is not None:
            origin = self._now() - session.now()
            if self._last_t is not None:
                origin = max(origin, self._last_t)
            self.state_ticks.start(origin)
        else:
            self.state_ticks.stop()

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
            at_frame: list[float] = []
            for tick_t, tau in self.state_ticks.due(t):
                if tau < t - TICK_AT_FRAME_S:
                    self._controller.log_character_state(tick_t, self._sub_frame(tau))
                else:
                    at_frame.append(tick_t)
            start = time.perf_counter()
            for hook in self.tick_hooks:
                hook(t)
            self.hooks_ms = (time.perf_counter() - start) * 1e3
            start = time.perf_counter()
            pose = self.motion.sample(t)
            self._last_t = t
            self.sample_ms = (time.perf_counter() - start) * 1e3
            for pose_hook in self.pose_hooks:
                pose_hook(t, pose)
            for view in self.views:
                view.set_pose(pose, self.sample_ms)
            for tick_t in at_frame:
                self._controller.log_character_state(tick_t, pose)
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

    def _sub_frame(self, t: float) -> Pose:
        """Run the hooks and sample the motion at ``t`` (a tick between frames); no views."""
        for hook in self.tick_hooks:
            hook(t)
        pose = self.motion.sample(t)
        self._last_t = t
        for pose_hook in self.pose_hooks:
            pose_hook(t, pose)
        return pose
