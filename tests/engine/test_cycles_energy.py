"""Hysteresis energy per cycle (engine.cycles.CycleCounter): the area of the load–deformation
loop."""

from __future__ import annotations

import numpy as np
import pytest

from engine import channels as ch
from engine.commands import Program, Sine
from engine.cycles import CycleCounter

F_HZ, MEAN, AMP, K = 20.0, 34e3, 30e3, 2e8  # an HCF-like axial channel: N, N/m
RATE = 1000.0


def _rows(force: np.ndarray, disp: np.ndarray, t: np.ndarray, cmd: np.ndarray) -> np.ndarray:
    rows = np.zeros((t.size, ch.N_CHANNELS))
    rows[:, 0] = t
    rows[:, ch.span("cmd").start + 2] = cmd
    rows[:, ch.span("meas").start + 2] = force
    rows[:, ch.span("disp").start + 2] = disp
    return rows


def _cycles(phase_lag: float, drift_m_per_s: float) -> list:
    program = Program({"Fz": [Sine(amplitude=AMP, mean=MEAN, frequency_hz=F_HZ)]}, duration_s=1.0)
    t = np.arange(0, 1.0, 1 / RATE)
    w = 2 * np.pi * F_HZ * t
    cmd = MEAN + AMP * np.sin(w)
    force = cmd.copy()
    disp = (MEAN + AMP * np.sin(w - phase_lag)) / K + drift_m_per_s * t
    counter = CycleCounter(program)
    out = []
    for k in range(0, t.size, 37):  # blocks of odd size: the result must not depend on them
        sl = slice(k, k + 37)
        out += [c for c in counter.feed(_rows(force[sl], disp[sl], t[sl], cmd[sl]))]
    return out


def test_an_elastic_loop_has_no_area_even_when_the_deformation_drifts() -> None:
    # 0.2 µm/s of drift: 10 nm per 20 Hz cycle, the displacement noise level of the machine
    cycles = _cycles(0.0, 2e-7)
    assert len(cycles) >= 15
    mean_force_times_gap = MEAN * 1e-8  # what the open loop adds: 0.34 mJ (HCF loops: ~0.4 J)
    for c in cycles:
        # what is left is the drift times the force at the cycle boundary less the mean force
        # (the boundary is the command's upward crossing, 5 % of A above the mean): ≤ 0.11 of it
        assert abs(c.energy) < 0.2 * mean_force_times_gap, c


@pytest.mark.parametrize("lag", [0.05, 0.2])
def test_a_lagging_loop_has_the_ellipse_area(lag: float) -> None:
    # F = A sin wt, x = (A/K) sin(wt − φ): ∮F dx = π A (A/K) sin φ per cycle
    expected = np.pi * AMP * (AMP / K) * np.sin(lag)
    cycles = _cycles(lag, 2e-7)
    energies = np.array([c.energy for c in cycles[1:]])  # the first cycle starts mid-loop
    np.testing.assert_allclose(energies, expected, rtol=0.02)
