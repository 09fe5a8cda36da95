"""The mixer: what comes out of the buffers, exactly, and that it allocates no sample memory."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from woz_app.audio import AudioClip, EndReason, Mixer
from woz_app.audio.mixer import Command, EventKind
from woz_app.audio.ring import RecordRing
from woz_app.audio.stream_core import StreamCore

RATE = 48_000


def ramp_clip(frames: int, channels: int = 1) -> AudioClip:
    values = np.linspace(0.01, 0.5, frames, dtype=np.float32)
    if channels == 2:
        return AudioClip(np.stack([values, -values], axis=1), RATE)
    return AudioClip(values[:, None].copy(), RATE)


def dc_clip(frames: int, value: float) -> AudioClip:
    return AudioClip(np.full((frames, 1), value, dtype=np.float32), RATE)


def test_mono_clip_plays_on_every_channel_across_block_boundaries(make_rig) -> None:
    rig = make_rig(blocksize=480)
    clip = ramp_clip(1_000)
    rig.engine.play(clip)
    rig.step(4)
    out = rig.output
    np.testing.assert_array_equal(out[:1_000, 0], clip.samples[:, 0])
    np.testing.assert_array_equal(out[:1_000, 1], clip.samples[:, 0])
    assert not out[1_000:].any()


def test_stereo_clip_keeps_its_channels(make_rig) -> None:
    rig = make_rig(blocksize=256)
    clip = ramp_clip(700, channels=2)
    rig.engine.play(clip)
    rig.step(3)
    np.testing.assert_array_equal(rig.output[:700], clip.samples)


def test_mono_engine_plays_mono(make_rig) -> None:
    rig = make_rig(channels=1, blocksize=128)
    clip = ramp_clip(300)
    rig.engine.play(clip, gain=2.0)
    rig.step(3)
    np.testing.assert_allclose(rig.output[:300, 0], 2.0 * clip.samples[:, 0])


def test_clips_are_summed_with_their_gains_and_the_sum_is_clipped(make_rig) -> None:
    rig = make_rig(blocksize=100)
    rig.engine.play(dc_clip(200, 0.25))
    rig.engine.play(dc_clip(100, 0.5), gain=0.5)
    rig.engine.play(dc_clip(300, 0.8))
    rig.engine.play(dc_clip(300, 0.8))
    rig.step(3)
    out = rig.output[:, 0]
    np.testing.assert_allclose(out[:300], 1.0)  # 0.25 + 0.25 + 1.6, clipped
    np.testing.assert_array_equal(out[300:], 0.0)
    rig.engine.play(dc_clip(100, -0.7))
    rig.engine.play(dc_clip(100, -0.7))
    rig.step(1)
    np.testing.assert_allclose(rig.output[300:, 0], -1.0)


def test_host_buffers_of_varying_size_play_the_clip_seamlessly(make_rig) -> None:
    rig = make_rig(blocksize=512)
    clip = ramp_clip(2_000)
    rig.engine.play(clip)
    got = []
    for frames in [1, 7, 512, 300, 64, 511, 2, 512, 100]:
        rig.backend.step(frames=frames)
        got.append(rig.backend.buffer[:frames].copy())
    out = np.concatenate(got)
    np.testing.assert_array_equal(out[:2_000, 0], clip.samples[:, 0])
    assert not out[2_000:].any()


def test_a_host_buffer_bigger_than_the_mixer_is_mixed_in_chunks() -> None:
    core = StreamCore(RATE, 2, lambda: 0.0, max_frames=64, fade_frames=10)
    clip = ramp_clip(500)
    core.mixer.send((Command.PLAY, 1, clip.samples, 1.0))
    out = np.ones((700, 2), dtype=np.float32)
    core.process(out, 700, 0.0, False)
    np.testing.assert_array_equal(out[:500, 0], clip.samples[:, 0])
    assert not out[500:].any()
    assert core.position == 700
    assert core.errors == 0


def test_more_plays_than_voices_in_one_buffer_drops_the_rest() -> None:
    ring = RecordRing(64, 5)
    mixer = Mixer(2, 256, max_voices=2, fade_frames=10, events=ring)
    for handle in (1, 2, 3):
        mixer.send((Command.PLAY, handle, dc_clip(1_000, 0.1).samples, 1.0))
    mixer.render(np.zeros((256, 2), dtype=np.float32), 256, 0, 0.5)
    records = ring.drain()
    ended = [r for r in records if r[0] == EventKind.ENDED]
    started = [r for r in records if r[0] == EventKind.STARTED]
    assert [int(r[1]) for r in started] == [1, 2]
    assert [(int(r[1]), int(r[3]), r[4]) for r in ended] == [(3, EndReason.DROPPED, 0.5)]


def test_rendering_allocates_no_sample_memory() -> None:
    # With 4096-frame buffers any temporary array (say ``out += samples * gain``) would cost
    # 16-32 kB per call; the mixer's own transient objects are views and scalars.
    frames = 4_096
    ring = RecordRing(1_024, 5)
    mixer = Mixer(2, frames, max_voices=4, fade_frames=2_400, events=ring)
    clips = [dc_clip(frames * 50, 0.1), ramp_clip(frames * 50, channels=2)]
    out = np.zeros((frames, 2), dtype=np.float32)
    for handle, clip in enumerate(clips):
        mixer.send((Command.PLAY, handle, clip.samples, 0.5))
    mixer.render(out, frames, 0, 0.0)  # warm up: first-call caches
    tracemalloc.start()
    try:
        base, _ = tracemalloc.get_traced_memory()
        tracemalloc.reset_peak()
        for k in range(1, 40):
            if k == 20:
                mixer.send((Command.INTERRUPT, 0, None, 0.0))  # exercise the fade path too
            mixer.render(out, frames, k * frames, 0.0)
        current, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak - base < 4_096, f"render allocated {peak - base} bytes at its peak"
    assert current - base < 4_096


@pytest.mark.parametrize("frames", [0, -1])
def test_mixer_refuses_a_nonsense_configuration(frames: int) -> None:
    with pytest.raises(ValueError):
        Mixer(2, frames, fade_frames=10, events=RecordRing(16, 5))
