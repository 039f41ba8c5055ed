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

from . import kernels
from . import kernels_sensing as ks
from .stiffness import DiagonalStiffnessEstimator
from .stiffness.unloading import UnloadingStiffness
from .units import N_DOF

Array = NDArray[np.float64]


class Biquad:
    """Second-order IIR filter (transposed direct form II) on a vector per call.

    Elementwise on a 1-D sample of fixed length (six by default; the state takes the length of
    the first sample). One compiled call (:func:`engine.kernels.biquad`) per sample.
    """

    def __init__(self, cutoff_hz: float, rate_hz: float, size: int = 6) -> None:
        b, a = butter(2, cutoff_hz / (rate_hz / 2))
        self.b = b.astype(float)
        self.a = a.astype(float)
        self.coef = np.array([*self.b, *self.a[1:]], dtype=np.float64)  # b0, b1, b2, a1, a2
        self.z = np.zeros((2, size))  # [z1, z2]
        self.primed = False  # a first sample starts the filter at its steady state

    @property
    def z1(self) -> Array:
        return self.z[0]

    @property
    def z2(self) -> Array:
        return self.z[1]

    def __call__(self, x: Array) -> Array:
        x = np.asarray(x, dtype=np.float64)
        if not self.primed and x.shape[0] != self.z.shape[1]:
            self.z = np.zeros((2, x.shape[0]))
        y = np.empty(x.shape[0])
        kernels.biquad(x, self.coef, self.z, self.primed, y)
        self.primed = True
        return y


class StiffnessObserver:
    """Filtered RLS stiffness estimate plus the smoothed compliance for the adaptive law.

    With ``unloading`` (:class:`~engine.stiffness.unloading.UnloadingStiffness`, the adaptation
    ``unloading`` of :class:`engine.build.EstimatorSettings`) the adaptive law reads, on every
    DOF that has had one, the unloading stiffness of the last cycles instead of the RLS's
    tangent: the quantity to adapt to on a specimen that yields in every cycle. The RLS keeps
    running (and serves the DOFs that do not cycle).
    """

    _unloading: UnloadingStiffness | None = None  # checkpoints from before it existed: none
    _matrix: Array | None = None  # diag(smoothed compliance), kept; the same for checkpoints

    def __init__(
        self,
        estimator: DiagonalStiffnessEstimator,
        *,
        rate_hz: float,
        filter_hz: float = 60.0,
        smoothing_s: float = 0.004,
        unloading: UnloadingStiffness | None = None,
    ) -> None:
        self.estimator = estimator
        self._unloading = unloading
        self._rate_hz = rate_hz
        self._filter_hz = filter_hz
        self._alpha = 1.0 - math.exp(-1.0 / (smoothing_s * rate_hz))
        self.reset()

    def reset(self) -> None:
        self.estimator.reset()
        if self._unloading is not None:
            self._unloading.reset()
        # One filter on [F_e, δ] (12 values): the same elementwise arithmetic as two 6-wide
        # filters with the same coefficients.
        self._filter = Biquad(self._filter_hz, self._rate_hz, size=2 * N_DOF)
        self._compliance = self.estimator.compliance.copy()
        self._matrix = np.diag(self._compliance)

    def update(self, wrench: Array, deformation: Array) -> None:
        """Filter [F_e, δ], one RLS step (eqs. 13–16), then smooth the compliance.

        Without the unloading stiffness the three are one compiled call
        (:func:`engine.kernels_sensing.observe`); with it, three, the unloading's between.
        """
        f = self._filter
        matrix = self.compliance_matrix_now()
        if self._unloading is None:
            ks.observe(
                wrench, deformation, f.coef, f.z, f.primed, *self.estimator.step_arguments(),
                self._compliance, self._alpha, matrix,
            )  # fmt: skip
            f.primed = True
            return
        filtered = np.empty(2 * N_DOF)
        ks.observer_filter(wrench, deformation, f.coef, f.z, f.primed, filtered)
        f.primed = True
        self.estimator.update(filtered[:N_DOF], filtered[N_DOF:])
        target = self.estimator.compliance
        if self._unloading is not None:  # the raw samples: the chord needs no filter's lag
            self._unloading.update(wrench, deformation)
            measured = self._unloading.measured
            target[measured] = 1.0 / self._unloading.stiffness[measured]
        ks.smooth(self._compliance, target, self._alpha)
        np.fill_diagonal(matrix, self._compliance)

    @property
    def stiffness(self) -> Array:
        """The estimate the adaptive law follows (before its smoothing), N/m and N·m/rad."""
        if self._unloading is None:
            return self.estimator.stiffness
        out = self.estimator.stiffness
        measured = self._unloading.measured
        out[measured] = self._unloading.stiffness[measured]
        return out

    def stiffness_now(self) -> Array:
        """:attr:`stiffness` for a reader that uses it at once (the recorder's row): without
        the unloading stiffness the estimator's own array, not a copy."""
        if self._unloading is None:
            return self.estimator.stiffness_now()
        return self.stiffness

    def compliance_matrix_now(self) -> Array:
        """:meth:`compliance_matrix` without the copy, for the adaptive law that reads it once a
        tick (:meth:`engine.control.ForceController.update`): the observer's own matrix, which
        its next update overwrites. Read it; do not write."""
        matrix = self._matrix
        if matrix is None:  # a checkpoint from before it was kept
            matrix = self._matrix = np.diag(self._compliance)
        return matrix

    def compliance_matrix(self) -> Array:
        """The smoothed diagonal compliance K̂_e⁻¹ used by the adaptive law (eq. 20): a copy
        of the matrix each update keeps."""
        return self.compliance_matrix_now().copy()
