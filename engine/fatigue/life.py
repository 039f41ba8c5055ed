"""Cycles to failure of one counted cycle: strain–life or stress–life, with a mean-stress
correction and an endurance limit (Dowling, *Mechanical Behavior of Materials*, 4th ed.).

Strain–life (local strain approach), 2N_f reversals, for strain amplitude ε_a:

* ``none``:   ε_a = σ'_f/E (2N_f)^b + ε'_f (2N_f)^c                       (Coffin–Manson–Basquin)
* ``morrow``: ε_a = (σ'_f − σ_m)/E (2N_f)^b + ε'_f (2N_f)^c                 (Morrow, eq. 14.15)
* ``manson-halford``: ε_a = (σ'_f − σ_m)/E (2N_f)^b + ε'_f ((σ'_f − σ_m)/σ'_f)^(c/b) (2N_f)^c
  (the modified Morrow form, eq. 14.16). With compatible cyclic constants this is exactly the
  Ramberg–Osgood strain of Morrow's stress–life amplitude, so a force-controlled test with mean
  stress follows Morrow–Basquin; the elastic-only ``morrow`` gives longer lives there (3.6× for
  AISI 4340 at σ_a = 500 MPa, R = 0.1)
* ``swt``:    σ_max ε_a = σ'_f²/E (2N_f)^(2b) + σ'_f ε'_f (2N_f)^(b+c)     (Smith–Watson–Topper)

Stress–life for stress amplitude σ_a via the equivalent fully reversed amplitude σ_ar,
then Basquin σ_ar = σ'_f (2N_f)^b (eq. 9.7, 10.1):

* ``none``: σ_ar = σ_a;  ``goodman``: σ_ar = σ_a/(1 − σ_m/σ_u);
  ``morrow`` and ``manson-halford``: σ_ar = σ_a/(1 − σ_m/σ'_f);
  ``swt``: σ_ar = √(σ_max σ_a) (σ_max > 0).

Endurance limit: a cycle whose σ_ar (with the same correction; for strain–life ``none`` and
``morrow`` as above, ``swt`` as above) is below σ_e does no damage, N_f = ∞ (elementary Miner
rule; no Haibach extension). A cycle with σ_max ≤ 0 under SWT, or with σ_m ≥ σ_u under Goodman,
is outside the correction: SWT gives no damage, Goodman one reversal (N_f = 0.5).

The strain–life equations are solved for x = ln(2N_f) by safeguarded Newton iteration: the
right-hand side is a sum of decreasing exponentials of x, so the root is unique.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from .material import FatigueMaterial

LifeModelKind = Literal["strain-life", "stress-life"]
MeanStressCorrection = Literal["none", "goodman", "morrow", "manson-halford", "swt"]

MIN_CYCLES = 0.5  # one reversal: the shortest life a cycle can have
_X_MAX = math.log(1e30)  # 2N_f beyond this is an infinite life
_NEWTON_MAX = 60


@dataclass(frozen=True, slots=True)
class LifeModel:
    """N_f for a cycle given its amplitudes and mean, for one material."""

    material: FatigueMaterial
    kind: LifeModelKind = "strain-life"
    mean_stress: MeanStressCorrection = "morrow"

    def __post_init__(self) -> None:
        if self.kind == "strain-life" and self.mean_stress == "goodman":
            raise ValueError(
                "Goodman is a stress–life correction; use morrow or swt for strain–life"
            )
        if self.mean_stress == "goodman" and self.material.ultimate_strength_pa is None:
            raise ValueError("the Goodman correction needs the material's ultimate_strength_pa")

    # -- the equivalent amplitude and the endurance limit -------------------------------------
    def equivalent_amplitude_pa(self, stress_amplitude: float, mean_stress: float) -> float:
        """σ_ar, the fully reversed stress amplitude equivalent to (σ_a, σ_m); inf if the cycle
        is beyond the correction's range (σ_m ≥ σ_u or σ'_f), 0 if it does no damage (SWT with
        σ_max ≤ 0)."""
        sa, sm = abs(stress_amplitude), mean_stress
        m = self.mean_stress
        if m == "none":
            return sa
        if m == "swt":
            smax = sm + sa
            return math.sqrt(smax * sa) if smax > 0 else 0.0
        su = self.material.ultimate_strength_pa
        limit = (
            su
            if (m == "goodman" and su is not None)
            else self.material.fatigue_strength_coefficient_pa
        )
        return sa / (1.0 - sm / limit) if sm < limit else math.inf

    def below_endurance(self, stress_amplitude: float, mean_stress: float) -> bool:
        se = self.material.endurance_limit_pa
        return se is not None and self.equivalent_amplitude_pa(stress_amplitude, mean_stress) < se

    # -- cycles to failure --------------------------------------------------------------------
    def cycles_to_failure(
        self, *, strain_amplitude: float, stress_amplitude: float, mean_stress: float
    ) -> float:
        """N_f (cycles, ≥ 0.5; inf below the endurance limit) of one cycle.

        Args:
            strain_amplitude: ε_a = Δε/2 (used by strain–life).
            stress_amplitude: σ_a = Δσ/2, Pa.
            mean_stress: σ_m, Pa.
        """
        if self.below_endurance(stress_amplitude, mean_stress):
            return math.inf
        if self.kind == "stress-life":
            return self._basquin(self.equivalent_amplitude_pa(stress_amplitude, mean_stress))
        return self._strain_life(abs(strain_amplitude), abs(stress_amplitude), mean_stress)

    def basquin_cycles(self, stress_amplitude: float, mean_stress: float = 0.0) -> float:
        """Stress–life N_f with this model's correction (the HCF prediction)."""
        if self.below_endurance(stress_amplitude, mean_stress):
            return math.inf
        return self._basquin(self.equivalent_amplitude_pa(stress_amplitude, mean_stress))

    def coffin_manson_cycles(self, strain_amplitude: float) -> float:
        """Fully reversed strain–life N_f (the LCF prediction; no endurance cut-off)."""
        m = self.material
        return _solve_life(
            abs(strain_amplitude),
            (
                (
                    m.fatigue_strength_coefficient_pa / m.youngs_modulus_pa,
                    m.fatigue_strength_exponent,
                ),
                (m.fatigue_ductility_coefficient, m.fatigue_ductility_exponent),
            ),
        )

    def _basquin(self, sar: float) -> float:
        if sar <= 0.0:
            return math.inf
        m = self.material
        two_n = (sar / m.fatigue_strength_coefficient_pa) ** (1.0 / m.fatigue_strength_exponent)
        return max(MIN_CYCLES, 0.5 * two_n)

    def _strain_life(self, ea: float, sa: float, sm: float) -> float:
        m = self.material
        sf, e = m.fatigue_strength_coefficient_pa, m.youngs_modulus_pa
        b, c, ef = (
            m.fatigue_strength_exponent,
            m.fatigue_ductility_exponent,
            m.fatigue_ductility_coefficient,
        )
        if ea <= 0.0:
            return math.inf
        if self.mean_stress == "swt":
            smax = sm + sa
            if smax <= 0.0:
                return math.inf
            return _solve_life(smax * ea, ((sf * sf / e, 2.0 * b), (sf * ef, b + c)))
        shift = sm if self.mean_stress in ("morrow", "manson-halford") else 0.0
        if shift >= sf:
            return MIN_CYCLES
        ductility = ef
        if self.mean_stress == "manson-halford":
            ductility = ef * ((sf - shift) / sf) ** (c / b)
        return _solve_life(ea, (((sf - shift) / e, b), (ductility, c)))


def _solve_life(target: float, terms: tuple[tuple[float, float], tuple[float, float]]) -> float:
    """N_f from target = a₁(2N_f)^p₁ + a₂(2N_f)^p₂ (a_i ≥ 0, p_i < 0).

    In x = ln 2N_f, f(x) = ln(a₁e^(p₁x) + a₂e^(p₂x)) − ln target is convex (log-sum-exp of
    linear functions) and decreasing. Each term alone is at most the target at the root, so
    x ≥ x_i = ln(target/a_i)/p_i; Newton's method from x₀ = max x_i (where f ≥ 0) then rises
    monotonically to the root, in a handful of steps.
    """
    if target <= 0.0:
        return math.inf
    (a1, p1), (a2, p2) = terms
    lt = math.log(target)
    starts = [(lt - math.log(a)) / p for a, p in terms if a > 0]
    if not starts:
        return math.inf
    x = max(starts)
    for _ in range(_NEWTON_MAX):
        t1, t2 = a1 * math.exp(p1 * x), a2 * math.exp(p2 * x)
        total = t1 + t2
        step = (math.log(total) - lt) * total / -(p1 * t1 + p2 * t2)
        x += step
        if abs(step) <= 1e-12 or x > _X_MAX:
            break
    if x > _X_MAX:
        return math.inf
    return max(MIN_CYCLES, 0.5 * math.exp(x))
