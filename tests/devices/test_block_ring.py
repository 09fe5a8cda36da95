"""The callback's block ring: blocks in order, wrapped correctly, overflow dropped and counted."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from woz_app.devices.block_ring import BlockRing


def block(n: int, start: int) -> np.ndarray:
    return (np.arange(start, start + n) % 30000).astype(np.int16)


def test_blocks_come_out_in_order_with_their_times_across_the_wrap() -> None:
    ring = BlockRing(10, capacity_blocks=4)
    assert ring.write(block(6, 0), 0.1)
    (first,) = ring.read()
    assert ring.write(block(7, 6), 0.2)  # wraps: 4 at the end, 3 at the start
    (second,) = ring.read()
    np.testing.assert_array_equal(first.samples, block(6, 0))
    np.testing.assert_array_equal(second.samples, block(7, 6))
    assert (first.t_end, second.t_end, second.lost_before) == (0.1, 0.2, 0)
    assert ring.read() == []


def test_a_full_ring_drops_the_new_block_and_says_so_in_the_next() -> None:
    ring = BlockRing(10, capacity_blocks=8)
    assert ring.write(block(6, 0), 0.1)
    assert not ring.write(block(6, 6), 0.2)  # 4 free: dropped
    assert ring.write(block(4, 12), 0.3)  # fits exactly
    assert (ring.blocks_lost, ring.frames_lost) == (1, 6)
    a, b = ring.read()
    assert (a.lost_before, b.lost_before) == (0, 6)
    np.testing.assert_array_equal(b.samples, block(4, 12))


def test_the_record_ring_limits_the_blocks_too() -> None:
    ring = BlockRing(100, capacity_blocks=2)
    assert ring.write(block(1, 0), 0.1) and ring.write(block(1, 1), 0.2)
    assert not ring.write(block(1, 2), 0.3)
    assert len(ring.read()) == 2
    assert ring.write(block(1, 3), 0.4)
    (only,) = ring.read()
    assert only.lost_before == 1


@pytest.mark.parametrize(("frames", "blocks"), [(0, 4), (10, 1)])
def test_bad_ring_sizes(frames: int, blocks: int) -> None:
    with pytest.raises(ValueError):
        BlockRing(frames, blocks)


@given(
    st.lists(
        st.one_of(st.integers(1, 40), st.just(0)),  # 0: the reader reads
        max_size=300,
    ),
    st.integers(16, 100),
    st.integers(2, 12),
)
def test_what_is_read_is_what_was_kept_in_order(ops: list[int], frames: int, blocks: int):
    ring = BlockRing(frames, capacity_blocks=blocks)
    written: list[tuple[np.ndarray, float, int]] = []  # kept blocks with their lost_before
    lost_since = 0
    got = []
    position = 0
    for k, n in enumerate(ops):
        if n == 0:
            got += ring.read()
            continue
        b = block(n, position)
        position += n
        if ring.write(b, float(k)):
            written.append((b, float(k), lost_since))
            lost_since = 0
        else:
            lost_since += n
    got += ring.read()
    assert len(got) == len(written)
    for g, (b, t, lost) in zip(got, written, strict=True):
        np.testing.assert_array_equal(g.samples, b)
        assert (g.t_end, g.lost_before) == (t, lost)
    assert ring.frames_lost == sum(w[2] for w in written) + lost_since
