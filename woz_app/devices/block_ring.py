"""A preallocated ring that hands audio blocks from an input callback to a worker thread.

One writer (PortAudio's callback) and one reader (the microphone's worker) share a fixed
int16 sample ring and a fixed ring of block records ``(t_end, frames, frames lost before)``,
without a lock:

::

    writer (callback)                           reader (worker)
    if the block fits:                          b = blocks_written      # read the counter first
        samples[...] = block  (one or two       for each record r < b:
                               slices)              copy its frames out of the ring
        records[k] = (t_end, n, lost)           blocks_read = b; frames_read += frames
        blocks_written += 1   # publish last
    else: count it lost, drop it

Why this is safe in CPython: every statement runs under the GIL, so the reader sees either the
old counter or the new one, and a block's samples and record are complete before the counter
that publishes them moves past them.  The writer never waits and never overwrites what the
reader has not read: when a block does not fit (the reader fell more than the ring behind) the
*new* block is dropped, counted in :attr:`BlockRing.blocks_lost` and :attr:`frames_lost`, and
its length is carried in the next record's ``lost`` field, so the reader can keep a recording
aligned by writing that much silence.

The writer allocates nothing but the views its slices make; the reader copies what it returns.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

__all__ = ["BlockRing", "RingBlock"]


@dataclass(frozen=True, slots=True)
class RingBlock:
    """One block as the reader gets it.

    Attributes
    ----------
    samples
        ``(frames,)`` int16, a copy owned by the reader.
    t_end
        The desk-clock time of the block's end, as the writer stamped it (s).
    lost_before
        Frames dropped (ring full) between the previous block read and this one.
    """

    samples: npt.NDArray[np.int16]
    t_end: float
    lost_before: int


class BlockRing:
    """A single-writer, single-reader ring of int16 blocks.

    Parameters
    ----------
    capacity_frames
        Samples the ring holds (at least one block's worth).
    capacity_blocks
        Block records the ring holds (at least 2).
    """

    def __init__(self, capacity_frames: int, capacity_blocks: int = 1024) -> None:
        if capacity_frames < 1 or capacity_blocks < 2:
            raise ValueError(f"ring of {capacity_frames} frames, {capacity_blocks} blocks")
        self._samples = np.zeros(capacity_frames, dtype=np.int16)
        self._records = np.zeros((capacity_blocks, 3), dtype=np.float64)
        self._capacity = capacity_frames
        self._blocks = capacity_blocks
        # writer's counters (only the writer changes them)
        self.blocks_written = 0
        self.frames_written = 0
        self.blocks_lost = 0
        """Blocks dropped because the ring was full."""
        self.frames_lost = 0
        """Frames of those blocks."""
        self._lost_pending = 0
        # reader's counters (only the reader changes them)
        self.blocks_read = 0
        self.frames_read = 0

    @property
    def capacity_frames(self) -> int:
        """Samples the ring holds."""
        return self._capacity

    # ---------------------------------------------------------------- writer side
    def write(self, block: npt.NDArray[np.int16], t_end: float) -> bool:
        """Copy ``block`` (``(frames,)`` int16) in; ``False`` if it was dropped (ring full)."""
        n = int(block.shape[0])
        if (
            n > self._capacity - (self.frames_written - self.frames_read)
            or self.blocks_written - self.blocks_read >= self._blocks
        ):
            self.blocks_lost += 1
            self.frames_lost += n
            self._lost_pending += n
            return False
        start = self.frames_written % self._capacity
        first = min(n, self._capacity - start)
        self._samples[start : start + first] = block[:first]
        if first < n:
            self._samples[: n - first] = block[first:]
        record = self._records[self.blocks_written % self._blocks]
        record[0] = t_end
        record[1] = n
        record[2] = self._lost_pending
        self._lost_pending = 0
        self.frames_written += n
        self.blocks_written += 1  # publish last
        return True

    # ---------------------------------------------------------------- reader side
    def read(self) -> list[RingBlock]:
        """Return the blocks not read yet, oldest first (each a copy)."""
        upto = self.blocks_written
        out: list[RingBlock] = []
        position = self.frames_read
        for k in range(self.blocks_read, upto):
            t_end, n_f, lost_f = self._records[k % self._blocks]
            n = int(n_f)
            start = position % self._capacity
            first = min(n, self._capacity - start)
            samples = np.empty(n, dtype=np.int16)
            samples[:first] = self._samples[start : start + first]
            if first < n:
                samples[first:] = self._samples[: n - first]
            out.append(RingBlock(samples, float(t_end), int(lost_f)))
            position += n
        self.frames_read = position
        self.blocks_read = upto  # frees the space last
        return out
