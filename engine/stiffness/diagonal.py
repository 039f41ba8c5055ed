"""The paper's per-DOF forgetting-factor RLS on compliance (eqs. 13–16), improved."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ConfigError
from ..units import N_DOF
from .common import (
    DEFAULT_BOUND_RATIO,
    DEFAULT_CHANGE_FORGETTING,
    DEFAULT_CHANGE_THRESHOLD,
    DEFAULT_MIN_FORCE,
    DEFAULT_MIN_FORCE_RATIO,
    DEFAULT_PEAK_DECAY,
    DETECTOR_DECAY,
    SHAPE,
    InformationGate,
    check_forgetting,
    positive6,
    zero_non_finite,
)

Array = NDArray[np.float64]


class DiagonalStiffnessEstimator:
    """Six scalar forgetting-factor RLS estimators of compliance, one per DOF (eqs. 13–16).

    Model (eq. 13) per DOF i, secant through the origin: δ_i(k) = θ_i F_i(k) + e_i(k), or with
    ``affine=True`` the tangent model δ_i = θ_i F_i + c_i, whose offset c_i absorbs a plastic
    (permanent) deformation that would otherwise bias the secant compliance.

    Improvements over the paper, which reports estimates that fluctuate as the force nears zero:

    * Same-tick samples. Eq. (14) forms the prediction error as δ(k) − F(k−1) θ(k−1), pairing the
      deformation of tick k with the force of tick k−1: its equation error θ ΔF biases the estimate
      by ~(1 − λ)/2 · (F²(k) / mean F² − 1), about −1 % at a zero crossing. Here the error is
      δ(k) − F(k) θ(k−1), and eqs. (15)–(16) use F(k).
    * Information gate: a DOF whose |F_i| is below max(min_force_i, min_force_ratio · running peak)
      is frozen — no forgetting, θ_i and P_i unchanged — so P cannot wind up through a zero
      crossing or a long unloaded hold.
    * Information-weighted forgetting (``weighted_forgetting=True``, the default): a sample at
      force F forgets the fraction (1 − λ) F²/F_peak² of the information instead of (1 − λ), so
      the information held tends to F_peak²/(1 − λ) — 50 samples at the peak force for λ = 0.98 —
      however long the force stays low. It is the scalar form of the constant-trace idea
      (forget as much information as arrives; Goodwin & Sin, "Adaptive Filtering, Prediction and
      Control", 1984) with the running peak as the reference, and the gate made continuous: a
      slow (0.1 Hz) zero crossing no longer forgets its informative samples. On a 2.5–3 Hz sine
      the memory is ~100 samples, so tracking a change relies on the detector below.
      ``False`` gives the paper's λ per informative sample.
    * Change detection: a short (~5 informative samples) F²-weighted mean of the a-priori error,
      relative to the predicted deformation, estimates the relative compliance error. While it
      exceeds ``change_threshold`` the DOF forgets with ``change_forgetting`` in addition (a
      variable forgetting factor, in the spirit of Fortescue, Kershenbaum & Ydstie, Automatica
      17(6), 1981, but driven by a relative error so that it needs no noise level). A specimen
      softening to 10 % is tracked within ~30 samples instead of ~150; a false alarm costs one
      sample at the shorter memory.
    * Covariance bound P_i ≤ p_max_i (with the gate this is automatic, since an update with
      |F| ≥ floor gives P < 1/F² ≤ 1/floor²; the bound protects a gate set to zero).
    * Compliance clamped to [θ0 / bound_ratio, θ0 · bound_ratio], so the stiffness 1/θ is always
      finite and positive.

    The default prior covariance p0 = 1/min_force² is worth one sample at the information floor,
    against ~F² per loaded sample: a 5× wrong initial guess is forgotten within a few samples of
    load onset.
    """

    def __init__(
        self,
        initial_stiffness: ArrayLike,
        *,
        forgetting: float = 0.98,
        min_force: ArrayLike = DEFAULT_MIN_FORCE,
        min_force_ratio: float = DEFAULT_MIN_FORCE_RATIO,
        peak_decay: float = DEFAULT_PEAK_DECAY,
        weighted_forgetting: bool = True,
        affine: bool = False,
        p0: ArrayLike | None = None,
        p_max: ArrayLike | None = None,
        change_threshold: float | None = DEFAULT_CHANGE_THRESHOLD,
        change_forgetting: float = DEFAULT_CHANGE_FORGETTING,
        bound_ratio: float = DEFAULT_BOUND_RATIO,
    ) -> None:
        """Create the estimator.

        Args:
            initial_stiffness: nominal stiffness (6,) in N/m and N·m/rad; θ0 = 1 / stiffness.
            forgetting: λ of eqs. (15)–(16): ~1/(1 − λ) = 50 samples of memory for 0.98 (samples
                at the peak force if ``weighted_forgetting``, else informative samples).
            min_force: absolute floor of the information gate (6,) or scalar, in N and N·m.
            min_force_ratio: relative part of the gate, a fraction of the running peak |F_i|.
            peak_decay: per-sample decay of the running peak |F_i| (1 holds the peak forever).
            weighted_forgetting: forget in proportion to F²/F_peak² (see the class notes).
            affine: estimate an offset c_i as well as θ_i (tangent instead of secant compliance).
            p0: initial covariance of θ_i (6,) or scalar, in N^-2; default 1 / min_force².
            p_max: covariance bound (6,) or scalar; default p0.
            change_threshold: relative compliance error taken as a change of the specimen;
                ``None`` disables the detector.
            change_forgetting: forgetting factor used while a change is detected.
            bound_ratio: θ is clamped to [θ0 / bound_ratio, θ0 · bound_ratio].

        Raises:
            ConfigError: a parameter is non-finite, non-positive or out of range.
        """
        k0 = positive6(initial_stiffness, "initial_stiffness")
        self._lambda = check_forgetting(forgetting)
        floor = positive6(min_force, "min_force")
        self._gate = InformationGate(floor, min_force_ratio, peak_decay)
        self._weighted = bool(weighted_forgetting)
        self._affine = bool(affine)
        self._theta0 = 1.0 / k0
        self._p0 = positive6(1.0 / floor**2 if p0 is None else p0, "p0")
        self._p_max = self._p0.copy() if p_max is None else positive6(p_max, "p_max")
        if bound_ratio <= 1.0:
            raise ConfigError(f"bound_ratio must exceed 1, got {bound_ratio}")
        self._theta_lo = self._theta0 / bound_ratio
        self._theta_hi = self._theta0 * bound_ratio
        if change_threshold is not None and not change_threshold > 0:
            raise ConfigError(f"change_threshold must be positive or None, got {change_threshold}")
        self._detect = change_threshold is not None
        self._change_threshold = np.full(N_DOF, float(change_threshold or 0.0))
        lam_c = check_forgetting(change_forgetting)
        # Per-sample forgetting "rate" 1 − λ, and its increase while a change is detected.
        # (Constants are (6,) arrays: a ufunc is ~40 % slower with a Python-float operand.)
        self._rate = np.full(N_DOF, 1.0 - self._lambda)
        self._ones = np.ones(N_DOF)
        self._half = np.full(N_DOF, 0.5)
        self._detector_decay = np.full((2, N_DOF), DETECTOR_DECAY)
        self._rate_boost = np.full(N_DOF, max(0.0, self._lambda - lam_c))
        # The affine offset is estimated as c = b · s with the regressor s = min_force, so that both
        # parameters see regressors in newtons and one covariance bound p_max makes sense for both.
        self._offset_scale = floor
        # State.
        self._theta = np.empty(N_DOF)
        self._b = np.empty(N_DOF)
        self._p11 = np.empty(N_DOF)  # Var(θ) (relative to the noise variance)
        self._p12 = np.empty(N_DOF)  # Cov(θ, b), affine only
        self._p22 = np.empty(N_DOF)  # Var(b), affine only
        self._det = np.zeros((2, N_DOF))  # detector sums [Σ μ^j F e, Σ μ^j F²]
        self._changed = np.zeros(N_DOF, dtype=bool)
        # Scratch buffers, so that update() allocates as little as possible.
        self._w = np.empty(N_DOF)
        self._det_in = np.empty((2, N_DOF))  # this sample's [F e, F²]
        self._fe = self._det_in[0]
        self._w2 = self._det_in[1]
        self._share = np.empty(N_DOF)
        self._u = np.empty(N_DOF)
        self._lam = np.empty(N_DOF)
        self._g1 = np.empty(N_DOF)
        self._g2 = np.empty(N_DOF)
        self._den = np.empty(N_DOF)
        self._err = np.empty(N_DOF)
        self._t = np.empty(N_DOF)
        self.reset()

    def reset(self) -> None:
        """Back to the initial compliance θ0 and covariance p0, with the gate's peak cleared."""
        self._theta[:] = self._theta0
        self._b[:] = 0.0
        self._p11[:] = self._p0
        self._p12[:] = 0.0
        self._p22[:] = self._p0
        self._det[:] = 0.0
        self._changed[:] = False
        self._gate.reset()

    def update(self, force: ArrayLike, deformation: ArrayLike) -> None:
        """One RLS step with the same-tick wrench F_e(k) (6,) and deformation δ(k) (6,).

        DOFs that fail the information gate, or whose inputs are not finite, are left unchanged.

        Raises:
            ValueError: an input does not have shape (6,).
        """
        f = np.asarray(force, dtype=np.float64)
        d = np.asarray(deformation, dtype=np.float64)
        if f.shape != SHAPE or d.shape != SHAPE:
            raise ValueError(
                f"force and deformation must have shape (6,), got {f.shape}, {d.shape}"
            )
        theta, t, err = self._theta, self._t, self._err
        np.multiply(theta, f, out=err)
        np.subtract(d, err, out=err)  # e = δ(k) − θ(k−1) F(k), eq. (14) with same-tick F
        # One test for the common case (θ is finite and positive): e·F is finite iff every F_i and
        # δ_i is. Otherwise the non-finite DOFs are zeroed, so the gate freezes them (numpy may
        # also warn on the way, e.g. for an infinite δ_i with F_i exactly 0).
        if not math.isfinite(np.dot(err, f)):
            f, d = zero_non_finite(f, d)
            np.multiply(theta, f, out=err)
            np.subtract(d, err, out=err)
        m = self._gate(f)
        mf = self._gate.weight
        # Frozen DOFs get a zero regressor and λ = 1: the step below is then the identity for them.
        w = np.multiply(f, mf, out=self._w)
        w2 = np.multiply(self._gate.f2, mf, out=self._w2)
        if self._affine:
            np.multiply(self._b, self._offset_scale, out=t)
            err -= t  # e = δ − θF − c
        pk2 = self._gate.peak2  # ≥ min_force² > 0
        # The share of a full forgetting step this sample takes: F²/F_peak² (≤ 1) or 1; 0 if frozen.
        if self._weighted:
            share = np.divide(w2, pk2, out=self._share)
            np.minimum(share, self._ones, out=share)  # the peak may lag a fast rise
        else:
            share = mf
        lam = self._lam  # first 1 − λ, then λ
        if self._detect:
            # Change detector: |Σ μ^j F e| > threshold · θ (F_peak² + Σ μ^j F²) over the last few
            # informative samples: the F²-weighted relative compliance error exceeds the
            # threshold. The prior weight of one peak-force sample keeps a window of low-force
            # samples (a zero crossing) from raising an alarm on noise; written without a
            # division, so that sums decaying to zero in a frozen stretch mean "no change".
            det = self._det
            np.multiply(w, err, out=self._fe)
            det *= self._detector_decay
            det += self._det_in
            np.add(pk2, det[1], out=t)
            t *= theta
            t *= self._change_threshold
            changed = np.greater(np.abs(det[0], out=self._g2), t, out=self._changed)
            changed &= m
            np.multiply(share, self._rate, out=lam)
            np.multiply(changed, self._rate_boost, out=t)  # unweighted: tracks a change fast
            lam += t
        else:
            np.multiply(share, self._rate, out=lam)
        np.subtract(self._ones, lam, out=lam)  # λ per DOF, 1 where frozen
        if self._affine:
            self._step_affine(w, lam, err, mf)
        else:
            # Secant model, eqs. (14)–(16) with same-tick F.
            p, g, den = self._p11, self._g1, self._den
            np.multiply(p, w2, out=den)
            den += lam  # λ + P F²
            np.multiply(p, w, out=g)
            g /= den  # eq. (16): K = P F / (λ + P F²)
            g *= err
            theta += g  # eq. (14)
            p /= den  # eq. (15): P ← (1 − K F) P / λ = P / (λ + P F²)
            np.minimum(p, self._p_max, out=p)
        np.maximum(theta, self._theta_lo, out=theta)
        np.minimum(theta, self._theta_hi, out=theta)

    def _step_affine(self, w: Array, lam: Array, err: Array, m: Array) -> None:
        # Regressor φ = [F, s], parameters [θ, b], 2×2 covariance [[p11, p12], [p12, p22]].
        p11, p12, p22, t = self._p11, self._p12, self._p22, self._t
        u = np.multiply(self._offset_scale, m, out=self._u)
        g1, g2, den = self._g1, self._g2, self._den
        np.multiply(p11, w, out=g1)
        np.multiply(p12, u, out=t)
        g1 += t  # (P φ)_1
        np.multiply(p12, w, out=g2)
        np.multiply(p22, u, out=t)
        g2 += t  # (P φ)_2
        np.multiply(w, g1, out=den)
        np.multiply(u, g2, out=t)
        den += t
        den += lam  # λ + φᵀ P φ
        # P ← (P − P φ φᵀ P / den) / λ
        np.multiply(g1, g1, out=t)
        t /= den
        p11 -= t
        np.multiply(g1, g2, out=t)
        t /= den
        p12 -= t
        np.multiply(g2, g2, out=t)
        t /= den
        p22 -= t
        p11 /= lam
        p12 /= lam
        p22 /= lam
        # θ, b ← θ, b + P φ e / den
        np.divide(err, den, out=err)
        np.multiply(g1, err, out=t)
        self._theta += t
        np.multiply(g2, err, out=t)
        self._b += t
        # Bound the largest eigenvalue of P by p_max (scaling P keeps it positive definite).
        half = self._half
        half_tr = np.add(p11, p22, out=g1)
        half_tr *= half
        np.subtract(p11, p22, out=g2)
        g2 *= half
        np.multiply(g2, g2, out=g2)
        np.multiply(p12, p12, out=t)
        g2 += t
        np.sqrt(g2, out=g2)
        g2 += half_tr  # λ_max(P)
        np.divide(self._p_max, g2, out=t)
        np.minimum(t, self._ones, out=t)
        p11 *= t
        p12 *= t
        p22 *= t

    @property
    def compliance(self) -> Array:
        """Estimated compliance θ (6,), m/N and rad/(N·m); always within the clamp, positive."""
        return self._theta.copy()

    @property
    def stiffness(self) -> Array:
        """Estimated stiffness 1/θ (6,), N/m and N·m/rad; always finite and positive."""
        return 1.0 / self._theta

    @property
    def offset(self) -> Array:
        """Estimated offset c (6,) of the affine model, m and rad (zeros in secant mode)."""
        return self._b * self._offset_scale

    @property
    def covariance(self) -> Array:
        """The covariance P of θ per DOF (6,), (N)^-2 (relative to the noise variance)."""
        return self._p11.copy()

    @property
    def updated(self) -> NDArray[np.bool_]:
        """Which DOFs passed the information gate (and so were updated) on the last call."""
        return self._gate.mask.copy()

    @property
    def change_detected(self) -> NDArray[np.bool_]:
        """Which DOFs used the short change memory on the last call."""
        return self._changed.copy()

    def compliance_matrix(self) -> Array:
        """diag(θ) (6, 6), the estimated K̂_e^-1 for the adaptive law (eq. 19)."""
        return np.diag(self._theta)
