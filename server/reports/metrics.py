"""Figures a report adds to run_figures: peak/valley accuracy and the time run (pure numpy)."""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from engine import channels as ch
from engine.states import STATE_CODES, RunState

Array = NDArray[np.float64]
RUNNING = float(STATE_CODES[RunState.RUNNING])
FULL_REVERSAL = 0.9  # a half-cycle counts when its command reaches 90 % of the extreme


@dataclass(frozen=True)
class PeakValley:
    """Worst measured peak and valley error of one channel, relative to its amplitude.

    Each commanded half-cycle (above or below the command's midline) compares the measured
    extreme with the commanded one; signed, positive = the specimen saw more than commanded.
    """

    dof_index: int
    peak_error: float
    valley_error: float
    half_cycles: int


def loaded_dofs(data: Array) -> list[int]:
    """Wrench channels with a non-zero command at some tick."""
    cmd = data[:, ch.span("cmd")]
    return [i for i in range(6) if np.any(cmd[:, i] != 0)]


def _running(data: Array) -> Array:
    return data[data[:, ch.INDEX["state"]] == RUNNING]


def _worst(errors: list[float]) -> float:
    return max(errors, key=abs) if errors else float("nan")


def peak_valley(data: Array, i: int, amplitude: float) -> PeakValley:
    """Peak and valley accuracy of wrench channel ``i`` while the program ran."""
    run = _running(data)
    cmd = run[:, ch.span("cmd")][:, i]
    meas = run[:, ch.span("meas")][:, i]
    if not len(cmd) or amplitude <= 0:
        return PeakValley(i, float("nan"), float("nan"), 0)
    hi, lo = float(cmd.max()), float(cmd.min())
    mid = 0.5 * (hi + lo)
    side = np.sign(cmd - mid)
    edges = np.flatnonzero(np.diff(side) != 0) + 1
    peaks: list[float] = []
    valleys: list[float] = []
    for a, b in itertools.pairwise([0, *edges.tolist(), len(cmd)]):
        c, m = cmd[a:b], meas[a:b]
        if side[a] > 0 and c.max() - mid >= FULL_REVERSAL * (hi - mid):
            peaks.append((m.max() - c.max()) / amplitude)
        elif side[a] < 0 and mid - c.min() >= FULL_REVERSAL * (mid - lo):
            valleys.append((m.min() - c.min()) / amplitude)
    return PeakValley(i, _worst(peaks), -_worst(valleys), len(peaks) + len(valleys))


def running_time_s(data: Array) -> float:
    """Time the program ran (RUNNING rows × the sample spacing; decimated data is fine)."""
    run = _running(data)
    if len(run) < 2:
        return 0.0
    spacing = float(np.median(np.diff(run[:, 0])))
    return spacing * len(run)
