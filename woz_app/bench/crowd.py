"""The same-work crowd of ``woz-app bench engine``: clip blending as three.js's mixer does it.

Per character: 55 joints and 25 morphs; three looping 4 s keyframe clips at 30 keys/s (linear)
in a weighted blend 0.5/0.3/0.2, plus an additive looping clip on 10 joints, sampled at 90 Hz:
the work ``shared/bench/three_mixer_bench.mjs`` gives three.js's ``AnimationMixer``.  Each
character has its own phase (a time offset inside each loop), so a batch does every
character's lookups and interpolation, nothing shared but the read-only clip tables.

:func:`crowd_figures` times it three ways, in CPU time of this thread per character-frame:
interpreted (every node samples itself), compiled (one plan per character,
:func:`~woz_app.motion.plan.compile_tree`) and batched (:func:`~woz_app.motion.sample_all`
over ``N`` characters).  No clock is read outside the timing loop.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from woz_app.motion import Add, Keyframes, Loop, Motion, MultiBlend, TimeOffset, sample_all
from woz_app.motion.names import HUMANOID_BONES
from woz_app.motion.plan import clear_plans, compile_tree

__all__ = ["crowd_figures", "same_work_character"]

JOINTS = 55
MORPHS = 25
KEYS_PER_S = 30
CLIP_S = 4.0
RATE_HZ = 90.0


def _clip(rng: np.random.Generator, joints: tuple[str, ...], morphs: bool) -> Keyframes:
    n = int(KEYS_PER_S * CLIP_S) + 1
    times = np.arange(n) / KEYS_PER_S
    rotations = {}
    for j, name in enumerate(joints):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        half = 0.25 * np.sin(2.0 * math.pi * np.arange(n) / (n - 1) + j)
        quats = np.column_stack([np.outer(np.sin(half), axis), np.cos(half)])
        rotations[name] = list(zip(times.tolist(), quats, strict=True))
    weights = {}
    if morphs:
        for m in range(MORPHS):
            values = 0.5 + 0.5 * np.sin(np.arange(n) / 7.0 + m)
            weights[f"m{m}"] = list(zip(times.tolist(), values.tolist(), strict=True))
    return Keyframes.from_keys(rotations=rotations, weights=weights, interpolation="linear")


def same_work_character(phase: float = 0.0, seed: int = 7) -> Motion:
    """One character of the crowd, ``phase`` seconds into its clips (a new tree each call)."""
    rng = np.random.default_rng(seed)
    joints = tuple(HUMANOID_BONES[:JOINTS])
    blend = MultiBlend(
        [TimeOffset(Loop(_clip(rng, joints, True)), -phase) for _ in range(3)],
        [0.5, 0.3, 0.2],
    )
    layer = TimeOffset(Loop(_clip(rng, joints[:10], False)), -phase)
    return Add(blend, layer)


def _cpu_us(sample: Any, frames: int, per: int) -> np.ndarray[Any, Any]:
    """CPU µs per character-frame of ``sample(t)`` over ``frames`` frames at 90 Hz."""
    out = np.empty(frames)
    for i in range(frames):
        t = i / RATE_HZ
        c0 = time.thread_time_ns()
        sample(t)
        out[i] = (time.thread_time_ns() - c0) / 1e3 / per
    return out


def crowd_figures(characters: int = 100, seconds: float = 3.0) -> dict[str, Any]:
    """Time the crowd (see the module docstring); figures in µs per character-frame."""
    frames = max(2, round(seconds * RATE_HZ))
    one = same_work_character(0.0)
    clear_plans(one)
    interpreted = _cpu_us(one.sample, frames, 1)
    compile_tree(one)
    compiled = _cpu_us(one.sample, frames, 1)
    crowd = [same_work_character(0.37 * k % CLIP_S) for k in range(characters)]
    sample_all(crowd, 0.0)  # builds the batched plan once
    batched = _cpu_us(lambda t: sample_all(crowd, t), max(2, frames // 3), characters)
    budget_us = 1e6 / RATE_HZ

    def stats(name: str, values: np.ndarray[Any, Any]) -> dict[str, float]:
        return {
            f"{name}_us_p50": round(float(np.percentile(values, 50)), 1),
            f"{name}_us_p99": round(float(np.percentile(values, 99)), 1),
        }

    result: dict[str, Any] = {}
    result.update(stats("samework_interpreted", interpreted))
    result.update(stats("samework_compiled", compiled))
    result.update(stats(f"samework_batched_{characters}", batched))
    result.update(
        {
            "samework_characters": characters,
            "characters_per_core_at_90hz_interpreted": round(
                budget_us / float(np.mean(interpreted)), 1
            ),
            "characters_per_core_at_90hz_compiled": round(budget_us / float(np.mean(compiled)), 1),
            "characters_per_core_at_90hz_batched": round(budget_us / float(np.mean(batched)), 1),
            "samework_characters_per_core_basis": "11.11 ms / mean CPU µs per character-frame",
        }
    )
    return result
