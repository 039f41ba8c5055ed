"""Fixed-size history of the channels the live plots draw (pure numpy, no threads).

Blocks arrive at the control rate; the traces keep every ``stride``-th row (e.g. 200 Hz of a
1 kHz run) in a ring of ``capacity`` rows, so memory is bounded however long the run lasts.
Values are SI; the plots convert to display units.
"""

from __future__ import annotations

import numpy as np

from engine import channels as ch

PLOT_CHANNELS = (
    "t",
    *(f"{g}_{n}" for g in ("cmd", "meas") for n in ("Fx", "Fy", "Fz", "Mx", "My", "Mz")),
    *(f"{g}_{n}" for g in ("disp", "kest") for n in ("x", "y", "z", "rx", "ry", "rz")),
    *(f"kp_{i}" for i in range(1, 7)),
    *(f"leg_force_{i}" for i in range(1, 7)),
)
_IDX = np.array([ch.INDEX[n] for n in PLOT_CHANNELS])
COLUMN = {name: j for j, name in enumerate(PLOT_CHANNELS)}


class Traces:
    """A ring of decimated rows of PLOT_CHANNELS; ``latest`` is the newest full sample row."""

    def __init__(self, *, capacity: int = 1500, stride: int = 5) -> None:
        self.capacity = capacity
        self.stride = max(1, stride)
        self._ring = np.zeros((capacity, len(PLOT_CHANNELS)))
        self._n = 0  # rows written in total
        self._row = 0  # input rows seen (for the decimation phase)
        self.latest: np.ndarray | None = None

    def clear(self) -> None:
        self._n = 0
        self._row = 0
        self.latest = None

    def add(self, block: np.ndarray) -> None:
        """Append a block of full sample rows (n, N_CHANNELS)."""
        if block.size == 0:
            return
        self.latest = block[-1]
        start = (-self._row) % self.stride
        self._row += block.shape[0]
        rows = block[start :: self.stride][:, _IDX]
        if rows.shape[0] > self.capacity:
            rows = rows[-self.capacity :]
        k = rows.shape[0]
        i = self._n % self.capacity
        first = min(k, self.capacity - i)
        self._ring[i : i + first] = rows[:first]
        self._ring[: k - first] = rows[first:]
        self._n += k

    def __len__(self) -> int:
        return min(self._n, self.capacity)

    def column(self, name: str) -> np.ndarray:
        """The history of one channel, oldest first (a copy; NaN replaced by 0)."""
        j = COLUMN[name]
        if self._n <= self.capacity:
            out = self._ring[: self._n, j].copy()
        else:
            i = self._n % self.capacity
            out = np.concatenate([self._ring[i:, j], self._ring[:i, j]])
        return np.nan_to_num(out)
