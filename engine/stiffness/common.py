"""Shared defaults, input checks and the information gate of the stiffness estimators."""

from __future__ import annotations

import math
from typing import Final

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from ..errors import ConfigError
from ..units import N_DOF

Array = NDArray[np.float64]

# Information floor: below this |F_i| a sample is treated as carrying no information. About 10–15 σ
# of the wrench estimate's noise (a few N, ~0.1 N·m), so a floor-level sample is still mostly
# signal; it would enter least squares with weight F², ~2.5e-5 of a 10 kN sample's.
DEFAULT_MIN_FORCE: Final = (50.0, 50.0, 50.0, 1.0, 1.0, 1.0)  # N, N, N, N·m, N·m, N·m
# Relative part of the gate: a DOF also freezes while |F_i| is below this fraction of its running
# peak |F_i| (with weighted forgetting such samples would forget next to nothing anyway).
DEFAULT_MIN_FORCE_RATIO: Final = 0.05
# Per-sample decay of the running peak |F_i|: a time constant of 1/(1 − d) = 5000 samples, 5 s at
# 1 kHz, so the peak survives the half cycle between peaks of a 0.1 Hz low-cycle-fatigue test.
DEFAULT_PEAK_DECAY: Final = 0.9998
# The compliance is clamped to [θ0 / r, θ0 · r]: stiffness stays finite, positive and within three
# decades of nominal whatever the data do.
DEFAULT_BOUND_RATIO: Final = 1e3
# Change detection (DiagonalStiffnessEstimator): a relative compliance error above 3 % over the last
# ~5 informative samples switches that DOF to a ~10-sample memory until the error falls back.
# 3 % sits above the detector's noise (no false alarm measured on 3 Hz sines with deformation noise
# of 2e-2 of the amplitude, 0.6 % of samples at 4e-2) and below the 5 % at which a controller's
# loop gain would noticeably change.
DEFAULT_CHANGE_THRESHOLD: Final = 0.03
DEFAULT_CHANGE_FORGETTING: Final = 0.9
DETECTOR_DECAY: Final = 0.8  # per informative sample: a ~5-sample window
SHAPE: Final = (N_DOF,)
PEAK_GROWTH2: Final = 1.21  # the running peak rises at most 10 % (+ the floor) per sample


def vector6(value: ArrayLike, name: str) -> Array:
    """A (6,) float array from a scalar or a length-6 sequence; raises ConfigError otherwise."""
    arr = np.array(np.broadcast_to(np.asarray(value, dtype=np.float64), (N_DOF,)), dtype=np.float64)
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name} must be finite, got {arr}")
    return arr


def positive6(value: ArrayLike, name: str) -> Array:
    arr = vector6(value, name)
    if not np.all(arr > 0):
        raise ConfigError(f"{name} must be positive, got {arr}")
    return arr


def check_forgetting(forgetting: float) -> float:
    if not 0.0 < forgetting <= 1.0:
        raise ConfigError(f"forgetting factor must be in (0, 1], got {forgetting}")
    return float(forgetting)


def zero_non_finite(f: Array, d: Array) -> tuple[Array, Array]:
    ok = np.isfinite(f) & np.isfinite(d)
    return np.where(ok, f, 0.0), np.where(ok, d, 0.0)


def check_sample(force: ArrayLike, deformation: ArrayLike) -> tuple[Array, Array]:
    """Both samples as (6,) float arrays; non-finite DOFs are zeroed (so the gate freezes them)."""
    f = np.asarray(force, dtype=np.float64)
    d = np.asarray(deformation, dtype=np.float64)
    if f.shape != SHAPE or d.shape != SHAPE:
        raise ValueError(f"force and deformation must have shape (6,), got {f.shape}, {d.shape}")
    # One cheap test for the common case: both sums of squares are finite iff every entry is.
    if not math.isfinite(np.dot(f, f) + np.dot(d, d)):
        return zero_non_finite(f, d)
    return f, d


# Rows of InformationGate.buffer: constants, then state (one array, so a compiled update takes
# the whole gate as one argument).
(GATE_FLOOR2, GATE_RATIO2, GATE_DECAY2, GATE_GROWTH2) = range(4)
(GATE_RELAX, GATE_PEAK2, GATE_F2, GATE_WEIGHT) = range(4, 8)


@njit(cache=True)
def gate_step(i: int, f: float, gate: Array, mask: NDArray[np.bool_]) -> bool:
    """One sample of DOF i through the gate (see :class:`InformationGate`); returns its mask."""
    floor2 = gate[GATE_FLOOR2, i]
    f2 = f * f
    t = min(gate[GATE_PEAK2, i] * gate[GATE_GROWTH2, i] + floor2, f2)  # what f may raise it to
    peak2 = max(gate[GATE_PEAK2, i] * gate[GATE_DECAY2, i] + gate[GATE_RELAX, i], t)
    ratio2 = gate[GATE_RATIO2, i]
    passed = f2 >= floor2 if ratio2 == 0.0 else f2 >= max(peak2 * ratio2, floor2)
    gate[GATE_PEAK2, i] = peak2
    gate[GATE_F2, i] = f2
    gate[GATE_WEIGHT, i] = 1.0 if passed else 0.0
    mask[i] = passed
    return passed


@njit(cache=True)
def _gate_all(force: Array, gate: Array, mask: NDArray[np.bool_]) -> None:
    for i in range(force.shape[0]):
        gate_step(i, force[i], gate, mask)


class InformationGate:
    """Per-DOF test F_i² ≥ max(floor_i², ratio² · peak_i²).

    It works in squares. The running peak² relaxes towards floor² (so it is never 0) by decay² per
    sample and rises at most by growth² plus floor² per sample, so that an isolated spike in the
    wrench estimate (a start-up transient, a glitch) cannot inflate it and blind the gate.

    Constants and state live in the rows of one (8, 6) array, ``buffer`` (rows ``GATE_*``); the
    named attributes are views of its rows. The arithmetic is :func:`gate_step`, compiled.
    """

    def __init__(self, floor: Array, ratio: float, decay: float) -> None:
        if not 0.0 <= ratio < 1.0:
            raise ConfigError(f"min_force_ratio must be in [0, 1), got {ratio}")
        if not 0.0 <= decay <= 1.0:
            raise ConfigError(f"peak_decay must be in [0, 1], got {decay}")
        self.buffer = np.zeros((8, N_DOF))
        b = self.buffer
        self.floor2 = b[GATE_FLOOR2]
        self.floor2[:] = floor**2
        self.ratio2 = float(ratio) ** 2
        b[GATE_RATIO2] = self.ratio2
        b[GATE_DECAY2] = float(decay) ** 2
        b[GATE_GROWTH2] = PEAK_GROWTH2
        b[GATE_RELAX] = (1.0 - b[GATE_DECAY2]) * self.floor2
        self.peak2 = b[GATE_PEAK2]
        self.peak2[:] = self.floor2
        self.f2 = b[GATE_F2]  # this sample's F²
        self.weight = b[GATE_WEIGHT]  # the mask as 0.0 / 1.0
        self.mask = np.zeros(N_DOF, dtype=bool)

    def reset(self) -> None:
        self.peak2[:] = self.floor2
        self.mask[:] = False
        self.weight[:] = 0.0

    def __call__(self, force: Array) -> NDArray[np.bool_]:
        _gate_all(force, self.buffer, self.mask)
        return self.mask
