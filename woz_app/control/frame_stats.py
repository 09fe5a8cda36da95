"""Frame-rate and frame-time statistics for the status bar (pure: times are parameters)."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

__all__ = ["FrameStats", "FrameSummary"]


@dataclass(frozen=True, slots=True)
class FrameSummary:
    """A summary of recent frames.

    Attributes
    ----------
    fps
        Frames per second over the window (0 with fewer than two frames).
    frame_ms_mean, frame_ms_max
        Work time per frame (sample + draw), milliseconds.
    frames
        Number of frames in the window.
    """

    fps: float
    frame_ms_mean: float
    frame_ms_max: float
    frames: int

    def text(self) -> str:
        """Return e.g. ``"60.0 fps · 4.2 ms (max 7.9)"``."""
        return f"{self.fps:.1f} fps · {self.frame_ms_mean:.1f} ms (max {self.frame_ms_max:.1f})"


class FrameStats:
    """Keep the start times and work durations of the last frames.

    Parameters
    ----------
    window
        Number of frames kept (default 120, ~1.5 s at 90 Hz).
    """

    def __init__(self, window: int = 120) -> None:
        if window < 2:
            raise ValueError("FrameStats needs a window of at least 2 frames")
        self._starts: deque[float] = deque(maxlen=window)
        self._work_ms: deque[float] = deque(maxlen=window)

    def add(self, start_s: float, work_ms: float) -> None:
        """Record a frame that started at ``start_s`` (seconds) and took ``work_ms``."""
        self._starts.append(start_s)
        self._work_ms.append(work_ms)

    def summary(self) -> FrameSummary:
        """Return the statistics of the frames in the window."""
        n = len(self._starts)
        span = self._starts[-1] - self._starts[0] if n >= 2 else 0.0
        fps = (n - 1) / span if span > 0 else 0.0
        mean = sum(self._work_ms) / n if n else 0.0
        return FrameSummary(fps, mean, max(self._work_ms, default=0.0), n)
