"""Playing through a real PortAudio device: the JACK dummy server that ``.ci/run`` starts.

The dummy server has no sound card behind it, but it is a real JACK graph: the tests connect
the engine's output port back to an input stream of their own (``jack_connect``) and check,
sample for sample, what arrived — a clip unchanged, an interrupt's 50 ms fade, a panic's
silence.  Device loss is tested in a child process against a private JACK server that the
child kills under its own stream.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import textwrap
import time
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
import pytest

from tests.audio.conftest import JACK_REASON
from tests.paths import REPO_ROOT
from woz_app.audio import (
    AudioClip,
    AudioEngine,
    AudioState,
    ClipEnded,
    ClipStarted,
    EndReason,
    open_engine,
)
from woz_app.audio.probe import measure_trigger_latency

pytestmark = pytest.mark.audio

RATE = 48_000
FADE = 2_400


def wait_for(engine: AudioEngine, predicate, timeout_s: float = 10.0) -> list:
    """Poll like a frame tick until ``predicate(events so far)``; check the clock meanwhile."""
    events: list = []
    last = -np.inf
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        events += engine.poll()
        position = engine.heard_position()
        if position is not None:
            assert position >= last, "the stream clock went backwards"
            last = position
        if predicate(events):
            return events
        time.sleep(0.002)
    pytest.fail(f"timed out after {timeout_s} s; events so far: {events}")


def ended(handle: int):
    return lambda events: any(isinstance(e, ClipEnded) and e.handle == handle for e in events)


def of_type(events, kind):
    return [e for e in events if isinstance(e, kind)]


@pytest.fixture
def jack_engine(jack_device: int) -> Iterator[AudioEngine]:
    with open_engine(jack_device, fallback=False) as engine:
        yield engine


class Loopback:
    """An input stream on the JACK device fed by the engine's first output port."""

    def __init__(self, device: int, seconds: float = 4.0) -> None:
        import sounddevice as sd

        self.recording = np.zeros(int(seconds * RATE), dtype=np.float32)
        self.frames = 0
        self.stream = sd.InputStream(
            device=device, channels=1, samplerate=RATE, dtype="float32", callback=self._record
        )

    def _record(self, data, frames, time_info, status) -> None:
        n = min(frames, self.recording.size - self.frames)
        self.recording[self.frames : self.frames + n] = data[:n, 0]
        self.frames += n

    @property
    def signal(self) -> np.ndarray:
        return self.recording[: self.frames].copy()


def _jack_ports() -> list[str]:
    env = {**os.environ, "JACK_NO_START_SERVER": "1"}
    done = subprocess.run(["jack_lsp"], capture_output=True, text=True, timeout=10, env=env)
    return done.stdout.split()


@contextmanager
def loopback(device: int) -> Iterator[Loopback]:
    rec = Loopback(device)
    with rec.stream:
        # PortAudio numbers its ports on, stream after stream, in one process: the engine's
        # first channel is its lowest-numbered output port, the recorder's the only input.
        ports = _jack_ports()
        outs = [p for p in ports if re.fullmatch(r"PortAudio[^:]*:out_\d+", p)]
        ins = [p for p in ports if re.fullmatch(r"PortAudio[^:]*:in_\d+", p)]
        assert len(outs) == 2 and len(ins) == 1, f"JACK ports: {ports}"
        first = min(outs, key=lambda p: int(p.rsplit("_", 1)[1]))
        subprocess.run(["jack_connect", first, ins[0]], check=True, timeout=10)
        time.sleep(0.05)  # let the connection reach the graph before anything plays
        yield rec
        time.sleep(0.1)  # the last buffers travel through the graph


def onset(signal: np.ndarray) -> int:
    nonzero = np.flatnonzero(signal)
    assert nonzero.size, "nothing arrived through the JACK graph"
    return int(nonzero[0])


def test_opens_the_jack_device_and_reports_its_format(jack_engine: AudioEngine) -> None:
    assert jack_engine.backend_name.startswith("JACK")
    assert jack_engine.state is AudioState.OK
    assert jack_engine.sample_rate_hz == RATE  # the server's rate
    assert jack_engine.channels == 2
    wait_for(jack_engine, lambda _: jack_engine.stats().callbacks > 20)
    stats = jack_engine.stats()
    assert stats.output_latency_s > 0
    assert stats.callback_errors == 0


def test_a_clip_arrives_sample_for_sample_and_is_timed(jack_device: int) -> None:
    noise = np.random.default_rng(7).uniform(-0.5, 0.5, 9_600).astype(np.float32)
    clip = AudioClip(noise[:, None].copy(), RATE)
    with open_engine(jack_device, fallback=False) as engine, loopback(jack_device) as rec:
        underflows = engine.stats().underflows
        handle = engine.play(clip)
        events = wait_for(engine, ended(handle))
        xruns = engine.stats().underflows - underflows
    (started,) = of_type(events, ClipStarted)
    (end,) = of_type(events, ClipEnded)
    # heard after it was mixed, and no later than the latency the device reported for it
    assert started.trigger_t < started.callback_t <= started.t
    assert started.t <= started.callback_t + engine.stats().output_latency_s + 1e-6
    assert end.reason is EndReason.FINISHED and end.played_s == pytest.approx(0.2)
    assert end.position - started.position == 9_600
    # Timed by the stream's clock: 0.2 s apart, give or take how much later in JACK's cycle
    # the callbacks run after the recorder joined the graph (measured: 2.6 ms), and plus any
    # stall (an xrun) in between.  The exact arithmetic is tested without a device.
    assert end.t - started.t > 0.2 - 0.01
    if xruns == 0:
        assert end.t - started.t < 0.2 + 0.01
    got = rec.signal
    i = onset(got)
    np.testing.assert_array_equal(got[i : i + 9_600], noise)
    assert not got[i + 9_600 :].any()


def test_an_interrupt_fades_out_at_the_device(jack_device: int) -> None:
    level = 0.5
    clip = AudioClip(np.full((5 * RATE, 1), level, dtype=np.float32), RATE)
    with open_engine(jack_device, fallback=False) as engine, loopback(jack_device) as rec:
        handle = engine.play(clip)
        wait_for(engine, lambda events: of_type(events, ClipStarted))
        time.sleep(0.1)
        engine.interrupt(handle)
        events = wait_for(engine, ended(handle))
    (end,) = of_type(events, ClipEnded)
    assert end.reason is EndReason.INTERRUPTED
    assert 0.1 < end.played_s < 4.0
    got = rec.signal
    i = onset(got)
    sounding = got[i:]
    fade_start = int(np.flatnonzero(sounding < level)[0])
    assert fade_start + FADE == round(end.played_s * RATE)  # the fade ends the clip
    k = np.arange(1, FADE + 1)
    expected = level * 0.5 * (1 + np.cos(np.pi * k / FADE))
    np.testing.assert_allclose(sounding[fade_start : fade_start + FADE], expected, atol=1e-6)
    assert not sounding[fade_start + FADE :].any()


def test_panic_cuts_every_clip_at_once_at_the_device(jack_device: int) -> None:
    clip = AudioClip(np.full((5 * RATE, 1), 0.25, dtype=np.float32), RATE)
    with open_engine(jack_device, fallback=False) as engine, loopback(jack_device) as rec:
        handles = [engine.play(clip), engine.play(clip)]
        wait_for(engine, lambda events: len(of_type(events, ClipStarted)) == 2)
        time.sleep(0.05)
        engine.panic()
        events = wait_for(engine, lambda ev: len(of_type(ev, ClipEnded)) == 2)
    assert sorted(e.handle for e in of_type(events, ClipEnded)) == handles
    assert {e.reason for e in of_type(events, ClipEnded)} == {EndReason.PANIC}
    got = rec.signal[onset(rec.signal) :]
    last = int(np.flatnonzero(got)[-1])
    np.testing.assert_array_equal(got[: last + 1], 0.5)  # full level, then nothing: no ramp
    assert not got[last + 1 :].any()


def test_the_trigger_latency_probe_runs_on_jack(jack_engine: AudioEngine) -> None:
    report = measure_trigger_latency(jack_engine, triggers=10)
    assert report.triggers == 10
    assert 0 < report.trigger_to_callback_ms_p50 <= report.trigger_to_heard_ms_p50
    assert report.output_latency_ms > 0


_LOSS_CHILD = textwrap.dedent(
    """
    import json, os, signal, sys, time
    import numpy as np
    from woz_app.audio import AudioClip, ClipEnded, ClipStarted, AudioWarning, open_engine

    engine = open_engine(fallback=False)
    clip = AudioClip(np.full((48000, 1), 0.1, dtype=np.float32), engine.sample_rate_hz)
    handle = engine.play(clip)
    events = []
    deadline = time.monotonic() + 20
    killed = False
    while time.monotonic() < deadline:
        events += engine.poll()
        if not killed and any(isinstance(e, ClipStarted) for e in events):
            time.sleep(0.2)
            os.kill(int(os.environ["WOZ_TEST_JACKD_PID"]), signal.SIGTERM)
            killed = True
        if any(isinstance(e, ClipEnded) for e in events):
            break
        time.sleep(0.01)
    print(json.dumps({
        "backend_before": "JACK",
        "backend_after": engine.backend_name,
        "state": engine.state.value,
        "warnings": [e.message for e in events if isinstance(e, AudioWarning)],
        "ended": [[e.reason.name, e.played_s] for e in events if isinstance(e, ClipEnded)],
    }))
    engine.close()
    sys.stdout.flush()
    """
)


def test_losing_the_device_mid_clip_is_survived(tmp_path) -> None:
    # A private JACK server, so stopping it leaves the suite's own server alone.  Its name is
    # fixed: JACK keeps a small table of server names in shared memory and reclaims an entry
    # only for a new server of the same name, so a name per run would fill the table.
    if shutil.which("jackd") is None:
        message = f"{JACK_REASON}: jackd is not installed"
        if os.environ.get("CI"):
            pytest.fail(message)
        pytest.skip(message)
    name = "woz-audio-loss"
    env = {**os.environ, "JACK_DEFAULT_SERVER": name, "JACK_NO_START_SERVER": "1"}
    server = subprocess.Popen(
        ["jackd", "--no-realtime", "-n", name, "-d", "dummy", "-r", "48000", "-p", "256"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env=env,
    )
    try:
        deadline = time.monotonic() + 15
        while time.monotonic() < deadline:
            probe = subprocess.run(["jack_lsp"], capture_output=True, env=env, timeout=10)
            if probe.returncode == 0:
                break
            time.sleep(0.1)
        else:
            pytest.fail(f"{JACK_REASON}: a private jackd did not come up")
        script = tmp_path / "child.py"
        script.write_text(_LOSS_CHILD, encoding="utf-8")
        child = subprocess.run(
            [sys.executable, str(script)],
            capture_output=True,
            text=True,
            timeout=60,  # the child must also *exit*: PortAudio's clean-up would hang it
            cwd=REPO_ROOT,
            env={**env, "WOZ_TEST_JACKD_PID": str(server.pid)},
        )
    finally:
        server.terminate()  # SIGTERM: jackd removes its entry from JACK's table
        try:
            server.wait(timeout=10)
        except subprocess.TimeoutExpired:
            server.kill()
            server.wait(timeout=10)
    assert child.returncode == 0, child.stderr
    result = json.loads(child.stdout.strip().splitlines()[-1])
    assert result["backend_after"] == "null"
    assert result["state"] == "device lost"
    assert any(w.startswith("audio device lost (JACK") for w in result["warnings"])
    assert result["ended"] == [["FINISHED", 1.0]]  # the clip's end still comes, on time
