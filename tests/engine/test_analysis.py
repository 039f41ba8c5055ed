"""The figures of engine.analysis on hand-made samples, so the acceptance tests' measures are
themselves checked."""

from __future__ import annotations

import numpy as np

from engine import analysis
from engine import channels as ch


def _samples(cmd: np.ndarray, meas: np.ndarray) -> np.ndarray:
    data = np.zeros((len(cmd), ch.N_CHANNELS))
    data[:, 0] = np.arange(len(cmd)) * 1e-3
    data[:, ch.span("cmd").start] = cmd
    data[:, ch.span("meas").start] = meas
    return data


def test_overshoot_is_the_largest_excursion_beyond_each_plateau() -> None:
    cmd = np.r_[np.zeros(10), np.full(20, 100.0), np.full(20, -100.0)]
    meas = cmd.copy()
    meas[12] = 104.0  # 4 % beyond the upward step's target
    meas[33] = -107.0  # 7 % beyond the downward step's
    meas[40] = -95.0  # short of the target: not an overshoot
    assert analysis.overshoot(_samples(cmd, meas), 0, 100.0) == 0.07


def test_a_ramp_after_the_last_plateau_is_not_its_overshoot() -> None:
    """The unload after the program ramps the command away from the last plateau; what the
    response does there is following error, not overshoot of the step before."""
    cmd = np.r_[np.zeros(10), np.full(20, 100.0), np.linspace(100.0, 0.0, 21)[1:]]
    meas = cmd.copy()
    meas[12] = 102.0
    meas[33] = cmd[33] + 30.0  # 30 % above the old target during the ramp: not an overshoot
    assert meas[33] > 100.0
    assert analysis.overshoot(_samples(cmd, meas), 0, 100.0) == 0.02


def test_a_window_takes_the_plateaus_whose_edge_is_inside_it() -> None:
    """Rows 0.001 s apart: edges at 0.010 s (up) and 0.030 s (down). The window from 0.030 s
    judges the second plateau, whose edge is its first row (a record cut at 0.030 s would have
    left that edge out), and the window up to 0.030 s judges the first one only."""
    cmd = np.r_[np.zeros(10), np.full(20, 100.0), np.full(20, -100.0)]
    meas = cmd.copy()
    meas[12] = 104.0
    meas[33] = -107.0
    data = _samples(cmd, meas)
    assert analysis.overshoot(data, 0, 100.0, window=(0.030, np.inf)) == 0.07
    assert analysis.overshoot(data, 0, 100.0, window=(0.0, 0.030)) == 0.04
    assert analysis.overshoot(data[data[:, 0] >= 0.030], 0, 100.0) == 0.0  # the cut record
