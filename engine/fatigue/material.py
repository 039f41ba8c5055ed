"""Cyclic stress–strain and strain–life constants of a metal, and the Ramberg–Osgood curve.

The stable cyclic stress–strain curve (Ramberg–Osgood form; Dowling, *Mechanical Behavior of
Materials*, 4th ed., eq. 12.54)::

    ε_a = σ_a/E + (σ_a/K')^(1/n')

and, by Masing's hypothesis, every hysteresis branch from a reversal is that curve scaled by two
(Dowling eq. 12.55)::

    Δε = Δσ/E + 2 (Δσ/(2K'))^(1/n')

The strain–life (Coffin–Manson–Basquin) curve, with 2N_f reversals to failure (Dowling eq. 14.3)::

    ε_a = σ'_f/E (2N_f)^b + ε'_f (2N_f)^c

whose elastic part alone is Basquin's stress–life curve σ_a = σ'_f (2N_f)^b (eq. 9.7).

*Compatible* cyclic constants make the two curves describe the same stable loops:
n' = b/c and K' = σ'_f / ε'_f^(b/c) (Dowling eq. 14.7). With them a force-controlled test follows
Basquin and a strain-controlled test follows Coffin–Manson, the same cycle either way; with
independently fitted K', n' the two predictions of one test differ (for AISI 4340 by up to ~30 %
in life at 10^4–10^5 cycles), which is why :class:`FatigueMaterial` can use either.

All stresses are in Pa, strains dimensionless. Everything here is a pure function of floats.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from . import kernels_masing as km

CyclicCurve = Literal["compatible", "fitted"]


@dataclass(frozen=True, slots=True)
class FatigueMaterial:
    """One metal's cyclic and fatigue constants (SI: Pa, dimensionless exponents).

    Attributes:
        name: e.g. ``"AISI 4340 (aircraft quality, 409 HB)"``.
        youngs_modulus_pa: E.
        fatigue_strength_coefficient_pa: σ'_f (Basquin / elastic part of the strain–life curve).
        fatigue_strength_exponent: b (< 0).
        fatigue_ductility_coefficient: ε'_f.
        fatigue_ductility_exponent: c (< 0).
        cyclic_curve: ``"compatible"``: K' and n' follow from the strain–life constants
            (n' = b/c, K' = σ'_f/ε'_f^n'); ``"fitted"``: the tabulated values below.
        fitted_strength_coefficient_pa: the tabulated K' (H' in Dowling's notation), if any.
        fitted_hardening_exponent: the tabulated n', if any.
        ultimate_strength_pa: σ_u, for the Goodman mean-stress correction.
        endurance_limit_pa: fully reversed stress amplitude below which a cycle does no damage;
            None for no endurance limit (aluminium alloys).
        sources: where the constants come from.
    """

    name: str
    youngs_modulus_pa: float
    fatigue_strength_coefficient_pa: float
    fatigue_strength_exponent: float
    fatigue_ductility_coefficient: float
    fatigue_ductility_exponent: float
    cyclic_curve: CyclicCurve = "compatible"
    fitted_strength_coefficient_pa: float | None = None
    fitted_hardening_exponent: float | None = None
    ultimate_strength_pa: float | None = None
    endurance_limit_pa: float | None = None
    sources: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        positive = {
            "youngs_modulus_pa": self.youngs_modulus_pa,
            "fatigue_strength_coefficient_pa": self.fatigue_strength_coefficient_pa,
            "fatigue_ductility_coefficient": self.fatigue_ductility_coefficient,
        }
        for key, value in positive.items():
            if not value > 0:
                raise ValueError(f"{key}={value} must be > 0")
        b, c = self.fatigue_strength_exponent, self.fatigue_ductility_exponent
        if not (b < 0 and c < 0):
            raise ValueError(f"exponents b={b} and c={c} must both be < 0")
        if self.cyclic_curve == "fitted" and (
            self.fitted_strength_coefficient_pa is None or self.fitted_hardening_exponent is None
        ):
            raise ValueError("cyclic_curve 'fitted' needs K' and n' (fitted values)")

    # -- the cyclic stress–strain curve ------------------------------------------------------

    @property
    def cyclic_strength_coefficient_pa(self) -> float:
        """K' actually used (compatible or fitted)."""
        if self.cyclic_curve == "fitted" and self.fitted_strength_coefficient_pa is not None:
            return self.fitted_strength_coefficient_pa
        n = self.compatible_hardening_exponent
        return self.fatigue_strength_coefficient_pa / self.fatigue_ductility_coefficient**n

    @property
    def cyclic_hardening_exponent(self) -> float:
        """n' actually used (compatible or fitted)."""
        if self.cyclic_curve == "fitted" and self.fitted_hardening_exponent is not None:
            return self.fitted_hardening_exponent
        return self.compatible_hardening_exponent

    @property
    def compatible_hardening_exponent(self) -> float:
        """n' = b/c (Dowling eq. 14.7)."""
        return self.fatigue_strength_exponent / self.fatigue_ductility_exponent

    def curve(self) -> RambergOsgood:
        """The stable cyclic curve with the K', n' in use."""
        return RambergOsgood(
            self.youngs_modulus_pa,
            self.cyclic_strength_coefficient_pa,
            self.cyclic_hardening_exponent,
        )


@dataclass(frozen=True, slots=True)
class RambergOsgood:
    """ε = σ/E + (σ/K')^(1/n') for σ ≥ 0, odd in σ; its inverse by Newton's method."""

    e_pa: float
    k_pa: float
    n: float

    def strain(self, stress_pa: float) -> float:
        """ε(σ), odd in σ."""
        s = abs(stress_pa)
        eps = s / self.e_pa + (s / self.k_pa) ** (1.0 / self.n)
        return eps if stress_pa >= 0 else -eps

    def compliance(self, stress_pa: float) -> float:
        """dε/dσ at |σ|: 1/E + (1/(n'K')) (σ/K')^(1/n' − 1)."""
        s = abs(stress_pa)
        p = 1.0 / self.n
        return 1.0 / self.e_pa + (p / self.k_pa) * (s / self.k_pa) ** (p - 1.0)

    def stress(self, strain: float, guess: float | None = None) -> float:
        """σ(ε), the inverse of :meth:`strain` (odd in ε).

        Newton's method in u = ln σ on f(u) = ln(σ/E + (σ/K')^p) − ln ε, p = 1/n'. f is convex
        and increasing (slope between 1 and p), so Newton converges from any start: after the
        first step the iterates approach the root from above, monotonically. The default start
        min(Eε, K'ε^n') is an upper bound; a ``guess`` (|σ| of a nearby earlier solution, as
        the plant's next step is) saves most of the iterations.
        """
        g = guess if guess is not None and guess > 0 else 0.0
        return float(km.ro_stress(strain, g, self.e_pa, self.k_pa, self.n))  # compiled, same ops

    def plastic_strain(self, stress_pa: float) -> float:
        """(σ/K')^(1/n'), the plastic part of the curve at |σ|."""
        return (abs(stress_pa) / self.k_pa) ** (1.0 / self.n)

    def loop_energy(self, stress_amplitude_pa: float) -> float:
        """Area of the stable Masing loop of amplitude σ_a, J/m³ (Dowling eq. 12.59 form):
        ΔW = Δσ Δε_p (1 − n')/(1 + n'), Δσ = 2σ_a, Δε_p = 2 (σ_a/K')^(1/n')."""
        dsig = 2.0 * stress_amplitude_pa
        deps_p = 2.0 * self.plastic_strain(stress_amplitude_pa)
        return dsig * deps_p * (1.0 - self.n) / (1.0 + self.n)


def masing_stress_range(curve: RambergOsgood, strain_range: float) -> float:
    """Δσ on a Masing branch for a strain excursion Δε ≥ 0: Δσ = 2 σ_RO(Δε/2)."""
    return 2.0 * curve.stress(0.5 * strain_range)
