from __future__ import annotations

import numpy as np
import pytest

from woz_app.control import FrameStats, idle_motion


def test_frame_stats_fps_and_times():
    stats = FrameStats(window=10)
    assert stats.summary().fps == 0.0
    for i in range(20):
        stats.add(i / 60.0, 2.0 if i % 2 else 4.0)
    s = stats.summary()
    assert s.frames == 10 and s.fps == pytest.approx(60.0)
    assert s.frame_ms_mean == pytest.approx(3.0) and s.frame_ms_max == 4.0
    assert "60.0 fps" in s.text()


def test_frame_stats_rejects_tiny_windows():
    with pytest.raises(ValueError):
        FrameStats(window=1)


@pytest.mark.parametrize("t", [0.0, 0.5, 3.3, 100.0])
def test_idle_motion_is_random_access_and_small(t):
    m = idle_motion()
    a, b = m.sample(t), m.sample(t)
    assert np.array_equal(a.rotation("head"), b.rotation("head"))
    angle = 2 * np.degrees(np.arccos(min(1.0, abs(a.rotation("head")[3]))))
    assert angle <= 6.5
    assert a.has_root and np.allclose(a.root_position, 0.0)
