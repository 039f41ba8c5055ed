"""The stiffness observer: what the loop updates and what the adaptive law reads.

It wraps the RLS estimator (:mod:`engine.stiffness`) with two pieces of signal conditioning:

- F_e and δ pass through the *same* low-pass filter before the RLS sees them. A linear filter
  applied to both sides keeps δ = C F_e exact for a linear specimen while removing what the
  platform's leg modes (300–700 Hz, aliased at 1 kHz) and the inertia compensation put into F̂_e.
- The compliance the controller uses is smoothed with a short time constant, so an estimate that
  moves does not step the feed-forward (and through it excite the same modes).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from scipy.signal import butter

from .stiffness import DiagonalStiffnessEstimator
from .units import N_DOF

Array = NDArray[np.float64]


class Biquad:
    """Second-order IIR filter (transposed direct form II) on a 6-vector per call.

    Elementwise, so any fixed shape works: the state takes the shape of the first sample.
    """

    def __init__(self, cutoff_hz: float, rate_hz: float) -> None:
        b, a = butter(2, cutoff_hz / (rate_hz / 2))
        self.b = b.astype(float)
        self.a = a.astype(float)
        # The same coefficients as Python floats: float × array skips numpy's scalar handling.
        self._b0, self._b1, self._b2 = self.b.tolist()
        self._a1, self._a2 = self.a[1:].tolist()
        self.z1 = np.zeros(6)
        self.z2 = np.zeros(6)
        self._primed = False

    def __call__(self, x: Array) -> Array:
        b0, b1, b2, a1, a2 = self._b0, self._b1, self._b2, self._a1, self._a2
        if not self._primed:  # start at steady state for the first sample (no start transient)
            self.z1 = x * (1.0 - b0)
            self.z2 = x * (b2 - a2)
            self._primed = True
        y = b0 * x + self.z1
        self.z1 = b1 * x - a1 * y + self.z2
        self.z2 = b2 * x - a2 * y
        return y


class StiffnessObserver:
    """Filtered RLS stiffness estimate plus the smoothed compliance for the adaptive law."""

    def __init__(
        self,
        estimator: DiagonalStiffnessEstimator,
        *,
        rate_hz: float,
        filter_hz: float = 60.0,
        smoothing_s: float = 0.004,
    ) -> None:
        self.estimator = estimator
        self._rate_hz = rate_hz
        self._filter_hz = filter_hz
        self._alpha = 1.0 - math.exp(-1.0 / (smoothing_s * rate_hz))
        self.reset()

    def reset(self) -> None:
        self.estimator.reset()
        # One filter on [F_e, δ] (12 values): the same elementwise arithmetic as two 6-wide
        # filters with the same coefficients, at half the numpy calls.
        self._filter = Biquad(self._filter_hz, self._rate_hz)
        self._compliance = self.estimator.compliance.copy()

    def update(self, wrench: Array, deformation: Array) -> None:
        filtered = self._filter(np.concatenate((wrench, deformation)))
        self.estimator.update(filtered[:N_DOF], filtered[N_DOF:])
        self._compliance += self._alpha * (self.estimator.compliance - self._compliance)

    @property
    def stiffness(self) -> Array:
        return self.estimator.stiffness

    def compliance_matrix(self) -> Array:
        """The smoothed diagonal compliance K̂_e⁻¹ used by the adaptive law (eq. 20)."""
        matrix = np.zeros(N_DOF * N_DOF)
        matrix[:: N_DOF + 1] = self._compliance  # np.diag without its overhead
        return matrix.reshape(N_DOF, N_DOF)
