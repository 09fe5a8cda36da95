"""find_transitions: the banded distances and the grid suppression equal the plain definitions.

The plain definitions (whole matrices, the kept list scanned for every candidate) are written
out here; the fast ones must give the same answers, on random inputs and on flat valleys,
where every frame pair is a local minimum.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.ndimage import minimum_filter

from woz_app.motion import Keyframes, quat
from woz_app.motion import motion_graph as mg


def _plain_windowed(d2: np.ndarray, half: int) -> np.ndarray:
    n, m = d2.shape
    out = np.full((n, m), np.inf)
    if n <= 2 * half or m <= 2 * half:
        return out
    acc = np.zeros((n - 2 * half, m - 2 * half))
    for k in range(2 * half + 1):
        acc += d2[k : n - 2 * half + k, k : m - 2 * half + k]
    out[half : n - half, half : m - half] = acc / (2 * half + 1)
    return out


def _plain_suppress(order: np.ndarray, m: int, gap: int) -> list[int]:
    kept: list[int] = []
    points: list[tuple[int, int]] = []
    for k, f in enumerate(order.tolist()):
        i, j = divmod(f, m)
        if any(abs(i - a) <= gap and abs(j - b) <= gap for a, b in points):
            continue
        kept.append(k)
        points.append((i, j))
    return kept


def _unit_quats(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    q = rng.normal(size=(*shape, 4))
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


@settings(max_examples=40, deadline=None, derandomize=True)
@given(
    n=st.integers(1, 30),
    m=st.integers(1, 30),
    half=st.integers(0, 3),
    band_cells=st.sampled_from([1, 7, 50, 10_000]),
    seed=st.integers(0, 2**16),
    levels=st.sampled_from([0, 3]),
)
def test_banded_minima_equal_the_whole_matrix(
    n: int,
    m: int,
    half: int,
    band_cells: int,
    seed: int,
    levels: int,
) -> None:
    rng = np.random.default_rng(seed)
    ra, rb = _unit_quats(rng, (n, 2)), _unit_quats(rng, (m, 2))
    if levels:  # few distinct frames: flat plateaus and exact ties
        ra = ra[np.zeros(n, dtype=int)]
        rb = _unit_quats(rng, (levels, 2))[rng.integers(0, levels, m)]
    joints, weights = np.arange(2), np.array([1.0, 0.5])
    limit = 2.0
    flat, value = mg._minima(
        mg._Distances(ra, rb, joints, weights, half), limit, lambda i, j: i >= 0, band_cells
    )
    d = _plain_windowed(mg._frame_distances(ra, rb, joints, weights), half)
    minima = (d == minimum_filter(d, size=3, mode="nearest")) & (d <= limit)
    ii, jj = np.nonzero(minima)
    np.testing.assert_array_equal(flat, ii * m + jj)
    np.testing.assert_allclose(value, d[ii, jj], rtol=1e-12, atol=1e-15)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(
    n=st.integers(1, 40),
    m=st.integers(1, 40),
    gap=st.integers(-1, 6),
    density=st.floats(0.05, 1.0),
    seed=st.integers(0, 2**16),
)
def test_grid_suppression_equals_the_kept_list_scan(
    n: int, m: int, gap: int, density: float, seed: int
) -> None:
    rng = np.random.default_rng(seed)
    cells = np.flatnonzero(rng.random(n * m) < density).astype(np.int64)
    order = cells[np.argsort(rng.integers(0, 4, cells.size), kind="stable")]  # many ties
    assert mg._suppress(order, m, n, gap) == _plain_suppress(order, m, gap)


@pytest.mark.parametrize(("min_gap", "rate"), [(0.5, 20.0), (0.52, 20.0), (0.3, 30.0), (0.0, 20.0)])
def test_gap_frames_are_the_offsets_closer_than_min_gap(min_gap: float, rate: float) -> None:
    gap = mg._gap_frames(min_gap, rate)
    assert all(k / rate < min_gap - 1e-12 for k in range(gap + 1))
    assert (gap + 1) / rate >= min_gap - 1e-12


def _static(frames: int, rate: float = 20.0) -> Keyframes:
    q = quat.from_euler([10.0, 0.0, 0.0])
    end = (frames - 1) / rate
    return Keyframes.from_keys(rotations={"head": [(0.0, q), (end, q)]}, name="still")


def test_a_flat_valley_gives_transitions_a_min_gap_apart() -> None:
    # every frame pair of a still clip is a local minimum: the kept ones form a lattice
    found = mg.find_transitions([_static(200)], threshold=5.0, min_gap=0.52, blend=0.3)
    times = {(tr.source_time, tr.target_time) for tr in found}
    assert len(times) == len(found)
    for a in found:
        assert abs(a.source_time - a.target_time) >= 0.52
        close = [
            b
            for b in found
            if b is not a
            and abs(b.source_time - a.source_time) < 0.52
            and abs(b.target_time - a.target_time) < 0.52
        ]
        assert not close
    # the lattice: first source frame 2 (window half), every 11 frames (0.55 s >= 0.52 s)
    sources = sorted({round(tr.source_time * 20) for tr in found})
    assert sources[:3] == [2, 13, 24]
    assert all(b - a == 11 for a, b in itertools.pairwise(sources))
    assert len(found) > 100


def test_transitions_are_those_of_the_plain_definition() -> None:
    def sway(phase: float, amp: float) -> Keyframes:
        ts = np.linspace(0.0, 6.0, 61)
        return Keyframes.from_keys(
            rotations={
                "head": [(t, quat.from_euler([amp * math.sin(2 * t + phase), 0, 0])) for t in ts],
                "spine": [(t, quat.from_euler([0, amp * math.cos(t + phase), 0])) for t in ts],
            },
        )

    clips = [sway(0.0, 12.0), sway(0.4, 13.0)]
    rate, min_gap, blend, threshold, half = 20.0, 0.52, 0.3, 6.0, 2
    found = mg.find_transitions(clips, threshold=threshold, min_gap=min_gap, blend=blend)
    _, rots, _, jmask, _ = mg.sample_frames(clips, rate)
    joints = np.flatnonzero(jmask)
    expected = []
    for a, ra in enumerate(rots):
        for b, rb in enumerate(rots):
            d = _plain_windowed(mg._frame_distances(ra, rb, joints, np.ones(joints.size)), half)
            minima = (d == minimum_filter(d, size=3, mode="nearest")) & (
                d <= math.radians(threshold) ** 2
            )
            kept: list[tuple[float, float]] = []
            for value, i, j in sorted(
                (float(d[i, j]), int(i), int(j)) for i, j in zip(*np.nonzero(minima), strict=True)
            ):
                s, t = i / rate, j / rate
                if a == b and abs(s - t) < min_gap:
                    continue
                if s + blend > clips[a].duration + 1e-9 or t + blend > clips[b].duration + 1e-9:
                    continue
                if any(abs(s - ks) < min_gap and abs(t - kt) < min_gap for ks, kt in kept):
                    continue
                kept.append((s, t))
                expected.append((a, s, b, t, math.degrees(math.sqrt(value))))
    expected.sort()
    got = [(tr.source, tr.source_time, tr.target, tr.target_time, tr.distance) for tr in found]
    assert len(got) == len(expected) > 4
    for g, e in zip(got, expected, strict=True):
        assert g[:4] == e[:4]
        assert g[4] == pytest.approx(e[4], rel=1e-9)
