"""Ten minutes of simulated callbacks: the engine's clock stays on the device's samples.

The simulated device runs 200 ppm fast against the session clock (a plausible sound card), its
callbacks come 256 frames apart with scheduling delays (exponential, mean 0.3 ms, and 1 % of
them up to 4 ms late), and each reports an output latency of 512 frames, as JACK's dummy
server does.  Ground truth: the sample heard at session time ``t`` is
``(t − t0 − latency) · device rate``.

A clock that counted session time since the start would be 120 ms off after 10 minutes; the
engine's must stay within a millisecond all along (what is left is the scheduling delay its
filter has not seen through, about 0.05 ms on average), and a clip started near the end must
be timed as well as one at the start.
"""

from __future__ import annotations

import numpy as np
import pytest

from woz_app.audio import AudioClip, AudioEngine, ClipStarted, NullBackend

RATE = 48_000
B = 256
LATENCY_S = 512 / RATE
DEVICE_RATE = RATE * (1 + 200e-6)
T0 = 1.0
MINUTES = 10
TOLERANCE_S = 1.0e-3


@pytest.mark.audio
def test_no_drift_over_ten_minutes_of_callbacks() -> None:
    n = int(MINUTES * 60 * DEVICE_RATE / B)
    rng = np.random.default_rng(20_260_213)
    delays = rng.exponential(0.3e-3, n) + (rng.random(n) < 0.01) * rng.uniform(0, 4e-3, n)
    now = [0.0]
    backend = NullBackend(RATE, 2, B, latency_s=LATENCY_S, threaded=False)
    engine = AudioEngine(backend, now=lambda: now[0]).start()
    clip = AudioClip(np.zeros((10 * RATE, 1), dtype=np.float32), RATE)
    late_start = int((MINUTES * 60 - 10) * DEVICE_RATE / B)
    handle = None
    started: list[ClipStarted] = []
    errors_s: list[float] = []
    clip_errors_s: list[float] = []
    query_times: list[float] = []
    try:
        for k in range(n):
            now[0] = T0 + k * B / DEVICE_RATE + delays[k]
            if k == late_start:
                handle = engine.play(clip)
            backend.step()
            if k % 3:  # a 60 Hz frame tick polls after every third callback
                continue
            t = now[0] + 0.4e-3
            started += [e for e in engine.poll() if isinstance(e, ClipStarted)]
            position = engine.heard_position(t)
            assert position is not None
            truth = (t - T0 - LATENCY_S) * DEVICE_RATE
            errors_s.append((position - truth) / RATE)
            query_times.append(t)
            if started:
                clip_t = engine.clip_time(started[0].handle, t)
                # the clip's own time: its samples heard, at the rate they were recorded at
                true_clip_t = (truth - started[0].position) / RATE
                if clip_t is not None and 0.1 < true_clip_t < 9.9:
                    clip_errors_s.append(clip_t - true_clip_t)
    finally:
        engine.close()

    errors = np.abs(np.array(errors_s))
    times = np.array(query_times)
    settled = times > T0 + 5.0  # the loop settles in about a second
    assert errors[settled].max() < TOLERANCE_S
    assert errors[times > T0 + 540].max() < TOLERANCE_S  # the last minute as good as the first

    naive_error_s = (times[-1] - T0 - LATENCY_S) * (DEVICE_RATE - RATE) / RATE
    assert naive_error_s > 0.1  # the simulated device really drifts (about 120 ms)

    (start,) = started
    assert start.handle == handle
    true_heard = T0 + start.position / DEVICE_RATE + LATENCY_S
    assert abs(start.t - true_heard) < TOLERANCE_S
    assert len(clip_errors_s) > 500
    assert np.abs(clip_errors_s).max() < TOLERANCE_S
