"""Elastic–plastic specimen: per-DOF bilinear kinematic hardening with return mapping.

Each DOF i is an independent 1-D rate-independent element (Simo & Hughes, *Computational
Inelasticity*, §1.4): elastic stiffness k, yield force F_y, kinematic hardening modulus H and
state (plastic deformation δp, back force α, accumulated plastic deformation p = Σ|Δδp|):

    trial   F_tr = k (δ − δp),   ξ = F_tr − α,   f = |ξ| − F_y
    elastic f ≤ 0:  F = F_tr, tangent k
    plastic f > 0:  Δγ = f / (k + H),  F = F_tr − k Δγ sign ξ,  tangent k H / (k + H)

H = r k / (1 − r) makes the post-yield tangent r·k (``hardening_ratio`` r). The closed-form
return map is exact for a linear law, so the tangent is the consistent one. Unloading is elastic;
a symmetric cycle of amplitude δa > δy = F_y/k traces a parallelogram of area
4 F_y (1 − r)(δa − δy).
"""

from __future__ import annotations

import numpy as np

from ..units import DOF_NAMES, N_DOF, display_wrench
from .base import Array, ArrayIn, FractureCriterion, SpecimenBase, _frozen
from .schedule import StiffnessSchedule


class ElastoPlasticSpecimen(SpecimenBase):
    """Diagonal specimen whose DOFs yield independently (``inf`` yield = always elastic)."""

    def __init__(
        self,
        stiffness: Array,
        yield_force: Array,
        hardening_ratio: float,
        *,
        damping_s: float = 2e-5,
        schedule: StiffnessSchedule | None = None,
        fracture: FractureCriterion | None = None,
    ) -> None:
        """A per-DOF bilinear kinematic-hardening specimen.

        Args:
            stiffness: (6,) elastic [kx, ky, kz, krx, kry, krz] (N/m, N·m/rad), all > 0.
            yield_force: (6,) yield force/moment per DOF (N, N·m); ``inf`` for an elastic DOF.
            hardening_ratio: post-yield tangent / elastic stiffness, 0 ≤ r < 1.
            damping_s: β of D = β·m(t)·K0 (proportional to the elastic, not the tangent, stiffness).
            schedule: optional ramps; they scale the whole response, yield force included.
            fracture: optional crack criterion (plastic deformation limit and/or max force).
        """
        k = np.array(stiffness, dtype=np.float64)
        fy = np.array(yield_force, dtype=np.float64)
        if k.shape != (N_DOF,) or not np.all(k > 0) or not np.all(np.isfinite(k)):
            raise ValueError(f"stiffness must be 6 finite numbers > 0, got {k}")
        if fy.shape != (N_DOF,) or not np.all(fy > 0):
            raise ValueError(f"yield_force must be 6 numbers > 0 (inf = elastic), got {fy}")
        if not 0.0 <= hardening_ratio < 1.0:
            raise ValueError(f"hardening_ratio={hardening_ratio} must be in [0, 1)")
        super().__init__(np.diag(k), damping_s=damping_s, schedule=schedule, fracture=fracture)
        self._watch_force = fracture is not None and fracture.max_force is not None
        self._k = _frozen(k)
        self._fy = _frozen(fy)
        self._r = float(hardening_ratio)
        h = k * self._r / (1.0 - self._r)
        # Scalar copies: per-DOF Python float arithmetic is ~2× faster than numpy on 6-vectors.
        self._kl: list[float] = k.tolist()
        self._fyl: list[float] = fy.tolist()
        self._hl: list[float] = h.tolist()
        self._kphl: list[float] = (k + h).tolist()
        self._bk = _frozen(self._beta * k)
        self._yield_dofs = tuple(i for i in range(N_DOF) if np.isfinite(fy[i]))
        limit = None if fracture is None else fracture.plastic_limit
        self._limitl: list[float] = [np.inf] * N_DOF if limit is None else limit.tolist()
        self._kt_plastic = _frozen(k * h / (k + h))  # = r·k
        self._tangents: dict[tuple[bool, ...], Array] = {}
        self._reset_state()

    def _reset_state(self) -> None:
        self._dp = [0.0] * N_DOF  # plastic deformation δp
        self._alpha = [0.0] * N_DOF  # back force α
        self._accumulated = [0.0] * N_DOF  # p = Σ|Δδp|
        self._ever_yielded = [False] * N_DOF
        self._last_mask: tuple[bool, ...] | None = None  # DOFs that yielded in the last commit

    # -- state, copies for telemetry and tests -------------------------------------------------

    @property
    def plastic_deformation(self) -> Array:
        return np.array(self._dp)

    @property
    def accumulated_plastic_deformation(self) -> Array:
        return np.array(self._accumulated)

    @property
    def back_force(self) -> Array:
        return np.array(self._alpha)

    # -- the law ------------------------------------------------------------------------------

    def _return_map(self, delta: ArrayIn) -> tuple[list[float], list[float] | None]:
        """F_eff per DOF and the signed plastic increments Δγ·sign ξ (None if all elastic)."""
        f = [k * (d - p) for k, d, p in zip(self._kl, delta.tolist(), self._dp, strict=True)]
        steps: list[float] | None = None
        for i in self._yield_dofs:
            xi = f[i] - self._alpha[i]
            excess = abs(xi) - self._fyl[i]
            if excess > 0.0:
                if steps is None:
                    steps = [0.0] * N_DOF
                step = excess / self._kphl[i] if xi > 0.0 else -excess / self._kphl[i]
                steps[i] = step
                f[i] -= self._kl[i] * step
        return f, steps

    def _tangent(self, steps: list[float], m: float) -> Array:
        mask = tuple(s != 0.0 for s in steps)
        base = self._tangents.get(mask)
        if base is None:
            base = _frozen(np.diag(np.where(mask, self._kt_plastic, self._k)))
            self._tangents[mask] = base
        return base if m == 1.0 else m * base

    def evaluate(self, t: float, delta: ArrayIn, delta_dot: ArrayIn) -> tuple[Array, Array]:
        """F_e = m(F_eff + βKδ̇) (fresh) and the trial step's tangent m·diag(k or r·k)."""
        m = self.stiffness_factor(t)
        f, steps = self._return_map(delta)
        force = np.array(f)
        force += self._bk * delta_dot
        if m != 1.0:
            force *= m
        if steps is None:
            return force, self._scaled(m)[0]
        return force, self._tangent(steps, m)

    def commit(self, t: float, delta: ArrayIn, delta_dot: ArrayIn) -> None:
        """Accept δ: update δp, α, p; record first yield per DOF; check the fracture criterion."""
        m = self.stiffness_factor(t)
        f, steps = self._return_map(delta)
        if steps is None:
            self._last_mask = None
        else:
            self._last_mask = tuple(s != 0.0 for s in steps)
            for i in self._yield_dofs:
                step = steps[i]
                if step == 0.0:
                    continue
                self._dp[i] += step
                self._alpha[i] += self._hl[i] * step
                self._accumulated[i] += abs(step)
                if not self._ever_yielded[i]:
                    self._ever_yielded[i] = True
                    value, unit = display_wrench(m * f[i], i)
                    self._events.append(
                        f"yield on {DOF_NAMES[i]} at t={t:.6f} s ({value:.4g} {unit})"
                    )
                if self._accumulated[i] > self._limitl[i] and self._t_fracture is None:
                    self._crack(
                        t,
                        f"accumulated plastic deformation on {DOF_NAMES[i]} "
                        f"{self._accumulated[i]:.6g} > limit {self._limitl[i]:.6g}",
                    )
        if self._watch_force and self._t_fracture is None:
            self._check_max_force(t, m * np.array(f))

    def true_stiffness(self, t: float) -> Array:
        """m(t) × the tangent of the last committed step per DOF (r·k while yielding, else k)."""
        m = self.stiffness_factor(t)
        if self._last_mask is None:
            return self._scaled(m)[0]
        return self._tangent([1.0 if p else 0.0 for p in self._last_mask], m)
