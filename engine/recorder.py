"""Samples out of the loop without ever blocking it.

The loop writes one row per tick into a preallocated block; a full block is handed over as an
immutable array through a bounded queue. If the consumer falls behind, the block is dropped and
counted (a drop is an event, never a stall of the control loop).
"""

from __future__ import annotations

import queue

import numpy as np
from numpy.typing import NDArray

from .channels import N_CHANNELS

Array = NDArray[np.float64]


class SampleRecorder:
    def __init__(self, block_rows: int = 250, max_blocks: int = 4096) -> None:
        self.block_rows = block_rows
        self.blocks: queue.Queue[Array] = queue.Queue(maxsize=max_blocks)
        self.dropped_blocks = 0
        self.rows_written = 0
        self._new_block()

    def _new_block(self) -> None:
        self._block = np.empty((self.block_rows, N_CHANNELS))
        self._i = 0

    def row(self) -> Array:
        """The next row to fill in place (valid until the following call)."""
        if self._i == self.block_rows:
            self.flush()
        r = self._block[self._i]
        self._i += 1
        self.rows_written += 1
        return r

    def flush(self) -> None:
        """Hand over the rows written so far (called when a block is full and at the end)."""
        if self._i == 0:
            return
        block = self._block[: self._i]
        block.flags.writeable = False
        try:
            self.blocks.put_nowait(block)
        except queue.Full:
            self.dropped_blocks += 1
        self._new_block()

    def drain(self) -> list[Array]:
        """Everything handed over so far (consumer side)."""
        out: list[Array] = []
        while True:
            try:
                out.append(self.blocks.get_nowait())
            except queue.Empty:
                return out
