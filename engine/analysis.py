"""Figures of merit computed from a run's samples (pure numpy; used by the CLI, reports, tests).

Definitions (all per loaded DOF, relative to the channel's nominal amplitude A):

- following error: e(t) = cmd(t) − meas(t), the command and the wrench estimated from the load
  cells at the same tick; reported as p95 and max of |e|/A.
- stiffness error: |k_est − k_true| / k_true, only where |F_cmd| > 10 % of A (the paper's
  estimate is undefined near zero force) and after the convergence allowance.
- overshoot (square waves): on each plateau, the largest excursion of meas beyond the target in
  the direction of the step, relative to A.
- stiffness drop: the p95 following error before the drop versus after it; the gains' ratio.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from . import channels as ch
from .units import WRENCH_NAMES

Array = NDArray[np.float64]


@dataclass(frozen=True)
class DofFigures:
    dof: str
    amplitude: float
    error_p95: float  # |e|/A
    error_max: float
    error_rms: float
    stiffness_error_max: float  # relative, where |F| > 10 % A and t > onset + settle
    overshoot: float | None  # square waves only, relative to A


def _col(data: Array, prefix: str, i: int) -> Array:
    return data[:, ch.span(prefix)][:, i]


def relative_error(data: Array, i: int, amplitude: float) -> Array:
    return np.abs(_col(data, "cmd", i) - _col(data, "meas", i)) / amplitude


def stiffness_error(data: Array, i: int) -> Array:
    kt = _col(data, "ktrue", i)
    return np.abs(_col(data, "kest", i) - kt) / np.abs(kt)


def loaded_mask(data: Array, i: int, amplitude: float, fraction: float = 0.1) -> NDArray[np.bool_]:
    return np.abs(_col(data, "cmd", i)) > fraction * amplitude


# Case 5.2's windows for square-wave overshoot (the stiffness falls between 0.7 and 0.8 s): the
# plateaus whose edge is before the drop, and those whose edge is at its end or later.
BEFORE_DROP = (0.0, 0.7)
AFTER_DROP = (0.8, math.inf)
_T_TOL = 1e-9  # s: a row's time is accumulated tick by tick; within this of a bound it is on it


def overshoot(
    data: Array, i: int, amplitude: float, window: tuple[float, float] | None = None
) -> float:
    """Largest overshoot beyond the target over all plateaus of a square command, relative to A.

    With ``window`` = (t0, t1): the plateaus whose edge (their first row) is at t0 ≤ t < t1
    (to within a nanosecond), judged up to t1. The edges are found on the whole record, so a
    plateau that begins on the window's first row counts (cutting the record at t0 first would
    leave its edge out).
    """
    cmd = _col(data, "cmd", i)
    meas = _col(data, "meas", i)
    t = data[:, 0]
    edges = np.flatnonzero(np.abs(np.diff(cmd)) > 0.5 * amplitude) + 1
    bounds = [*edges.tolist(), len(cmd)]
    worst = 0.0
    for start, jump in itertools.pairwise(bounds):
        if window is not None and not window[0] - _T_TOL <= t[start] < window[1] - _T_TOL:
            continue
        target = cmd[start]
        # the plateau ends where the command leaves it (the next jump, or a ramp such as the
        # unload after the program): beyond that the command is no longer the target
        left = np.flatnonzero(cmd[start:jump] != target)
        end = start + int(left[0]) if len(left) else jump
        if window is not None:
            end = min(end, int(np.searchsorted(t, window[1] - _T_TOL)))
        step = target - cmd[start - 1]
        direction = np.sign(step)
        over = np.max(direction * (meas[start:end] - target)) / amplitude
        worst = max(worst, float(over))
    return worst


def dof_figures(
    data: Array,
    amplitudes: Array,
    *,
    window: tuple[float, float] | None = None,
    stiffness_settle_s: float = 0.05,
    square: Array | None = None,
) -> list[DofFigures]:
    """Figures for every DOF with a non-zero amplitude.

    Args:
        data: samples (n, N_CHANNELS).
        amplitudes: (6,) nominal amplitude per wrench channel (0 = not loaded).
        window: optional (t0, t1) restricting the error statistics, and the overshoot to the
            plateaus whose edge is in it (:func:`overshoot`).
        stiffness_settle_s: allowance after each channel's load onset before the stiffness
            error counts.
        square: (6,) bool, which channels carry a square wave (overshoot is computed for them).
    """
    t = data[:, 0]
    sel: NDArray[np.bool_] = (
        np.ones(len(t), bool) if window is None else (t >= window[0]) & (t <= window[1])
    )
    out = []
    for i in (int(j) for j in np.flatnonzero(amplitudes > 0)):
        a = float(amplitudes[i])
        err = relative_error(data, i, a)[sel]
        loaded = loaded_mask(data, i, a)
        onset_idx = np.flatnonzero(np.abs(_col(data, "cmd", i)) > 0)
        onset = t[onset_idx[0]] if len(onset_idx) else 0.0
        kmask = loaded & (t >= onset + stiffness_settle_s) & sel
        kerr = stiffness_error(data, i)[kmask]
        out.append(
            DofFigures(
                dof=WRENCH_NAMES[i],
                amplitude=a,
                error_p95=float(np.percentile(err, 95)),
                error_max=float(np.max(err)),
                error_rms=float(np.sqrt(np.mean(err**2))),
                stiffness_error_max=float(np.max(kerr)) if len(kerr) else float("nan"),
                overshoot=(
                    overshoot(data, i, a, window) if square is not None and square[i] else None
                ),
            )
        )
    return out


@dataclass(frozen=True)
class DropFigures:
    """How a run copes with a stiffness drop between ``start_s`` and ``end_s``."""

    dof: str
    error_before: float  # p95 |e|/A over [start − before_s, start]
    error_after: float  # p95 |e|/A over [end + recover_s, end of run]
    ratio: float  # error_after / error_before
    stiffness_error_after: float  # max relative stiffness error after end + settle, loaded
    gain_ratio: float  # mean effective kp after / before (legs averaged)


def drop_figures(
    data: Array,
    amplitudes: Array,
    start_s: float,
    end_s: float,
    *,
    recover_s: float = 0.2,
    before_s: float = 0.4,
    settle_s: float = 0.1,
) -> list[DropFigures]:
    t = data[:, 0]
    before = (t >= start_s - before_s) & (t < start_s)
    after = t >= end_s + recover_s
    kp = data[:, ch.span("kp")]
    gain_ratio = float(np.mean(kp[t >= end_s + settle_s]) / np.mean(kp[before]))
    out = []
    for i in (int(j) for j in np.flatnonzero(amplitudes > 0)):
        a = float(amplitudes[i])
        err = relative_error(data, i, a)
        e0 = float(np.percentile(err[before], 95))
        e1 = float(np.percentile(err[after], 95))
        kmask = loaded_mask(data, i, a) & (t >= end_s + settle_s)
        kerr = stiffness_error(data, i)[kmask]
        out.append(
            DropFigures(
                dof=WRENCH_NAMES[i],
                error_before=e0,
                error_after=e1,
                ratio=e1 / e0 if e0 > 0 else float("inf"),
                stiffness_error_after=float(np.max(kerr)) if len(kerr) else float("nan"),
                gain_ratio=gain_ratio,
            )
        )
    return out


__all__ = ["DofFigures", "DropFigures", "dof_figures", "drop_figures", "overshoot"]
