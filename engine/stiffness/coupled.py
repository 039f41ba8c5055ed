"""Full 6×6 compliance by multivariate RLS with directional forgetting."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ConfigError
from ..units import N_DOF
from .common import (
    DEFAULT_BOUND_RATIO,
    DEFAULT_MIN_FORCE,
    DEFAULT_MIN_FORCE_RATIO,
    DEFAULT_PEAK_DECAY,
    InformationGate,
    check_forgetting,
    check_sample,
    positive6,
)

Array = NDArray[np.float64]


class CoupledStiffnessEstimator:
    """Full 6×6 compliance C in δ = C F_e + e by multivariate RLS with directional forgetting.

    All six deformation components share one regressor F_e and so one 6×6 covariance P; the
    parameter matrix is C (6×6). To keep the covariance bounded when some directions of F_e are not
    excited, forgetting is applied only along the direction of the current regressor: Kulhavý's
    restricted exponential ("directional") forgetting (R. Kulhavý, "Restricted exponential
    forgetting in real-time identification", Automatica 23(5), 1987), in the covariance form of
    Bittanti, Bolzern & Campi ("Convergence and exponential convergence of identification
    algorithms with directional forgetting factor", Automatica 26(5), 1990)::

        r = φᵀ P φ,   K = P φ / (1 + r),   C ← C + (δ − C F) Kᵀ
        ε = μ − (1 − μ) / r,   P ← P − ε P φ φᵀ P / (1 + ε r)

    which in information form is R ← R + ε φφᵀ: information orthogonal to φ is never forgotten,
    and along φ it decays by μ per sample. Two additions:

    * Information dead-zone: components with |F_j| below the gate of
      :class:`DiagonalStiffnessEstimator` are zeroed in the regressor φ (but kept in the prediction
      C F), so a channel carrying only noise neither teaches nor forgets. Without it the noise on
      F_j would slowly attenuate column j towards zero (errors in variables).
    * Covariance bound: if a diagonal entry of P exceeds p_max, P is scaled down (a backstop).

    Internally the regressor is scaled, φ = F / min_force, so P is dimensionless and the prior
    P0 = p0 I is worth one floor-level sample per direction.
    """

    def __init__(
        self,
        initial_stiffness: ArrayLike,
        *,
        forgetting: float = 0.98,
        min_force: ArrayLike = DEFAULT_MIN_FORCE,
        min_force_ratio: float = DEFAULT_MIN_FORCE_RATIO,
        peak_decay: float = DEFAULT_PEAK_DECAY,
        p0: float = 1.0,
        p_max: float | None = None,
        bound_ratio: float = DEFAULT_BOUND_RATIO,
    ) -> None:
        """Create the estimator.

        Args:
            initial_stiffness: nominal stiffness, a (6,) diagonal or a symmetric positive-definite
                (6, 6) matrix, SI units; C0 = its inverse.
            forgetting: μ, the directional forgetting factor: information along the current
                wrench direction decays by μ per informative sample (0.98, as the paper's λ).
            min_force: absolute floor of the dead-zone (6,) or scalar, N and N·m; also the
                regressor scaling.
            min_force_ratio: relative part of the dead-zone, a fraction of the running peak.
            peak_decay: per-sample decay of the running peak |F_j|.
            p0: prior covariance of the scaled problem (P0 = p0 I).
            p_max: bound on the diagonal of the scaled P; default p0.
            bound_ratio: eigenvalues of the scaled symmetric compliance are clamped to
                [1 / bound_ratio, bound_ratio] in :meth:`stiffness_matrix`.

        Raises:
            ConfigError: a parameter is out of range, or the initial stiffness is not positive
                definite.
        """
        k0 = np.asarray(initial_stiffness, dtype=np.float64)
        if k0.shape == (N_DOF,):
            k0 = np.diag(positive6(k0, "initial_stiffness"))
        if k0.shape != (N_DOF, N_DOF) or not np.all(np.isfinite(k0)):
            raise ConfigError(f"initial_stiffness must be finite (6,) or (6, 6), got {k0.shape}")
        k0 = 0.5 * (k0 + k0.T)
        if float(np.linalg.eigvalsh(k0)[0]) <= 0.0:
            raise ConfigError("initial_stiffness must be positive definite")
        self._mu = check_forgetting(forgetting)
        floor = positive6(min_force, "min_force")
        self._gate = InformationGate(floor, min_force_ratio, peak_decay)
        if not (math.isfinite(p0) and p0 > 0):
            raise ConfigError(f"p0 must be positive, got {p0}")
        self._p0 = float(p0)
        self._p_max = self._p0 if p_max is None else float(p_max)
        if not (math.isfinite(self._p_max) and self._p_max > 0):
            raise ConfigError(f"p_max must be positive, got {p_max}")
        if bound_ratio <= 1.0:
            raise ConfigError(f"bound_ratio must exceed 1, got {bound_ratio}")
        self._bound_ratio = float(bound_ratio)
        self._c0 = np.linalg.inv(k0)
        self._scale = floor  # φ = F / scale
        self._inv_scale = 1.0 / floor
        # Eigenvalue clamp in coordinates where the nominal compliance has unit diagonal.
        self._norm = 1.0 / np.sqrt(np.diag(self._c0))
        # State: B = C diag(scale), so that δ = B φ.
        self._b = np.empty((N_DOF, N_DOF))
        self._p = np.empty((N_DOF, N_DOF))
        self._pdiag = self._p.reshape(-1)[:: N_DOF + 1]  # a view of diag(P)
        self._x = np.empty(N_DOF)
        self._phi = np.empty(N_DOF)
        self._g = np.empty(N_DOF)
        self._e = np.empty(N_DOF)
        self._outer = np.empty((N_DOF, N_DOF))
        self.reset()

    def reset(self) -> None:
        """Back to the initial compliance C0 and covariance p0 I."""
        self._b[:] = self._c0 * self._scale
        self._p[:] = 0.0
        self._pdiag[:] = self._p0
        self._gate.reset()

    def update(self, force: ArrayLike, deformation: ArrayLike) -> None:
        """One step with the same-tick wrench F_e(k) (6,) and deformation δ(k) (6,).

        Raises:
            ValueError: an input does not have shape (6,).
        """
        f, d = check_sample(force, deformation)
        m = self._gate(f)
        x = np.multiply(f, self._inv_scale, out=self._x)
        phi = np.multiply(x, m, out=self._phi)
        g = np.dot(self._p, phi, out=self._g)  # P φ
        r = float(phi @ g)
        if r <= 0.0:
            return  # nothing informative this tick: no update, no forgetting
        e = np.dot(self._b, x, out=self._e)  # prediction with the full (unmasked) wrench
        np.subtract(d, e, out=e)
        e *= 1.0 / (1.0 + r)
        outer = self._outer
        np.multiply(e[:, None], g[None, :], out=outer)
        self._b += outer  # C ← C + e Kᵀ
        eps = self._mu - (1.0 - self._mu) / r
        np.multiply(g[:, None], g[None, :], out=outer)
        outer *= eps / (self._mu * (1.0 + r))  # 1 + ε r = μ (1 + r) > 0: P stays PD
        self._p -= outer
        top = float(self._pdiag.max())
        if top > self._p_max:
            self._p *= self._p_max / top

    @property
    def updated(self) -> NDArray[np.bool_]:
        """Which regressor components passed the dead-zone on the last call."""
        return self._gate.mask.copy()

    @property
    def covariance(self) -> Array:
        """The shared covariance (6, 6) of the scaled problem (φ = F / min_force)."""
        return self._p.copy()

    def raw_compliance(self) -> Array:
        """The estimated C (6, 6) as identified: not symmetrised, not clamped."""
        return self._b * self._inv_scale

    def compliance_matrix(self) -> Array:
        """Symmetrised compliance (C + Cᵀ)/2 (6, 6), eigenvalues clamped so that it is PD.

        The clamp works in coordinates where the nominal compliance has a unit diagonal, keeping
        every eigenvalue within [1 / bound_ratio, bound_ratio] of nominal.
        """
        vals, vecs = self._scaled_eig()
        n = 1.0 / self._norm
        c = (vecs * vals) @ vecs.T * np.outer(n, n)
        return 0.5 * (c + c.T)  # exactly symmetric, not just to rounding

    def stiffness_matrix(self) -> Array:
        """((C + Cᵀ)/2)^-1 (6, 6) with the eigenvalue clamp: symmetric positive definite."""
        vals, vecs = self._scaled_eig()
        k = (vecs / vals) @ vecs.T * np.outer(self._norm, self._norm)
        return 0.5 * (k + k.T)

    def _scaled_eig(self) -> tuple[Array, Array]:
        c = self._b * self._inv_scale
        c = 0.5 * (c + c.T) * np.outer(self._norm, self._norm)
        vals, vecs = np.linalg.eigh(c)
        np.clip(vals, 1.0 / self._bound_ratio, self._bound_ratio, out=vals)
        return vals, vecs
