"""Move a desk's animation on in frames, one frame loop tick and one paint per frame.

The desk tests run the frame loop on a :class:`~woz_app.session.ManualClock`.  Waiting for
the loop's 90 Hz ``QTimer`` to tick after each clock step made (at least) two ticks per
step under software OpenGL: a frame takes far longer than the timer's 11 ms, so the timer was
overdue again after each paint and ticked a second time at the same animation time, and both
ticks were painted.  :func:`advance_frames` runs exactly the timer's slot,
:meth:`~woz_app.gui.frame_loop.FrameLoop.tick`, once per step with the timer paused, then
lets Qt deliver what the tick posted (the views' repaints, which run their framing trackers),
so every frame is painted once at a new time (:func:`tick_and_paint`).  The timer runs again
when they return, so whatever else the test does between frames sees the desk as it runs.
"""

from __future__ import annotations

from PySide6.QtWidgets import QApplication

__all__ = ["FRAME_S", "advance_frames", "tick_and_paint"]

FRAME_S = 0.1
"""A 10 fps frame (s), about what the desk draws under software OpenGL.

For tests whose checks do not depend on the frame rate: clips are sampled at the clock's
time, the framing tracker steps its spring exactly for any ``dt``, and the behaviours run
on the clock's time.  Each such test still ticks and paints every frame of its span.
"""


def tick_and_paint(desk) -> None:
    """Run one frame loop tick now (the timer paused), then deliver what it posted.

    The tick must succeed (the loop's tick count goes up: a failed tick is reported by the
    loop and fails here at once); the views repaint once, at the tick's time.
    """
    loop = desk.loop
    was_running = loop.running
    loop.stop()
    try:
        ticks = loop.ticks
        loop.tick()
        assert loop.ticks == ticks + 1, "the frame loop's tick failed (see the desk messages)"
        QApplication.processEvents()
    finally:
        if was_running:
            loop.start()


def advance_frames(desk, clock, seconds: float, step: float = 0.05) -> None:
    """Advance ``clock`` by ``seconds`` in ``step``-second frames; tick and paint each once.

    ``round(seconds / step)`` frames, at least one (:func:`tick_and_paint` each).
    """
    for _ in range(max(1, round(seconds / step))):
        clock.advance(step)
        tick_and_paint(desk)
