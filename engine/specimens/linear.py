"""Linear (possibly coupled) specimen: eq. (6), F_e = K_e δ, with K_e = m(t)·K0."""

from __future__ import annotations

import functools

import numpy as np

from ..units import DOF_NAMES, N_DOF
from .base import Array, ArrayIn, FractureCriterion, SpecimenBase
from .schedule import StiffnessSchedule

SYMMETRY_RTOL = 1e-9  # |K − Kᵀ| relative to max |K|


@functools.cache
def _fractions(n: int) -> Array:
    """j/n for j = 0 … n − 1 (read-only; one array per substep count)."""
    f = np.arange(n) / n
    f.setflags(write=False)
    return f


@functools.lru_cache(maxsize=64)
def _flat(n: int, m: float) -> Array:
    """n times m: a flat stretch's factors, the same from tick to tick (shared: not to be
    modified; left writeable so that the substep kernel keeps one signature)."""
    return np.full(n, m)


def check_stiffness_matrix(k: Array) -> None:
    """Raise ValueError unless ``k`` is a finite, symmetric, positive-definite 6×6 matrix.

    A specimen stores elastic energy ½ δᵀKδ > 0 for any δ ≠ 0, so K must be symmetric positive
    definite; an asymmetric K would be a non-conservative (follower) load, not a specimen.
    """
    if k.shape != (N_DOF, N_DOF):
        raise ValueError(f"must be 6×6, got shape {k.shape}")
    if not np.all(np.isfinite(k)):
        raise ValueError("entries must be finite")
    scale = float(np.max(np.abs(k)))
    asym = np.abs(k - k.T)
    if float(asym.max()) > SYMMETRY_RTOL * scale:
        i, j = np.unravel_index(int(np.argmax(asym)), asym.shape)
        raise ValueError(
            f"the 6×6 matrix is not symmetric: K[{i}][{j}]={k[i, j]:.6g} but "
            f"K[{j}][{i}]={k[j, i]:.6g} (relative difference {asym[i, j] / scale:.3g}"
            f" > {SYMMETRY_RTOL:g})"
        )
    try:
        np.linalg.cholesky(0.5 * (k + k.T))
    except np.linalg.LinAlgError:
        w, v = np.linalg.eigh(0.5 * (k + k.T))
        worst = ", ".join(f"{DOF_NAMES[n]}:{v[n, 0]:+.2f}" for n in range(N_DOF))
        raise ValueError(
            f"the 6×6 matrix is not positive definite: smallest eigenvalue {w[0]:.6g} "
            f"(eigenvector {worst}); a specimen must store energy for every deformation"
        ) from None


class LinearSpecimen(SpecimenBase):
    """F_e = m(t)·K0·(δ + β·δ̇); tangent m(t)·K0 (secant = tangent)."""

    def __init__(
        self,
        stiffness: Array,
        *,
        damping_s: float = 2e-5,
        schedule: StiffnessSchedule | None = None,
        fracture: FractureCriterion | None = None,
    ) -> None:
        """A linear specimen with elastic stiffness K0.

        Args:
            stiffness: (6,) diagonal [kx, ky, kz, krx, kry, krz] or (6, 6) symmetric PD K0.
            damping_s: β of D = β·K(t), s.
            schedule: optional time ramps of the whole stiffness.
            fracture: optional crack criterion (only ``max_force`` applies to a linear specimen).
        """
        k = np.asarray(stiffness, dtype=np.float64)
        k0 = np.diag(k) if k.ndim == 1 else k
        check_stiffness_matrix(k0)
        if fracture is not None and fracture.plastic_limit is not None:
            raise ValueError("a linear specimen never deforms plastically: use max_force")
        super().__init__(k0, damping_s=damping_s, schedule=schedule, fracture=fracture)
        self._watch_force = fracture is not None and fracture.max_force is not None

    @property
    def watches_force(self) -> bool:
        """A max-force crack criterion is armed: :meth:`commit` must see every substep."""
        return self._watch_force and self._t_fracture is None

    def stiffness_factors(self, start: float, h: float, n: int) -> Array:
        """m(start + j h) for j = 0 … n − 1: from the ends alone where m(t) is linear there
        (a schedule without a ramp's start or end inside and no crack), else one by one. Where
        m is flat the array is shared between calls: do not modify it."""
        end = start + n * h
        flat = self._flat_schedule(start, end)  # m = s before a fracture
        if flat is not None:  # in the flat stretch the last evaluation found (the usual case)
            return _flat(n, flat)
        schedule = self._schedule
        if self._t_fracture is None and (schedule is None or schedule.linear_on(start, end)):
            m0, m1 = self.stiffness_factor(start), self.stiffness_factor(end)
            if m0 == m1:  # flat here (the usual case): m0 + 0·j/n is m0
                return _flat(n, m0)
            return m0 + (m1 - m0) * _fractions(n)
        return np.array([self.stiffness_factor(start + j * h) for j in range(n)])

    @property
    def damping_s(self) -> float:
        """β of D = β·K(t), s."""
        return self._beta

    def evaluate(self, t: float, delta: ArrayIn, delta_dot: ArrayIn) -> tuple[Array, Array]:
        """F_e = K(t)(δ + βδ̇) (fresh array) and dF_e/dδ = K(t) (read-only, shared)."""
        k, _ = self._scaled(self.stiffness_factor(t))
        return k @ (delta + self._beta * delta_dot), k

    def commit(self, t: float, delta: ArrayIn, delta_dot: ArrayIn) -> None:
        if self._watch_force and self._t_fracture is None:
            k, _ = self._scaled(self.stiffness_factor(t))
            self._check_max_force(t, k @ delta)

    def true_stiffness(self, t: float) -> Array:
        """K(t) = m(t)·K0 (read-only)."""
        return self._scaled(self.stiffness_factor(t))[0]
