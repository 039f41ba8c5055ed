"""The ``fatigue:`` section of a specimen file, validated by pydantic (SI units: Pa, m).

With it, the specimen's loaded axis follows the cyclic law of :mod:`engine.fatigue` (Masing
loops on the Ramberg–Osgood curve, Miner damage per rainflow cycle, end-of-life softening and
fracture) and the other five DOFs stay linear elastic with the file's stiffness. The geometry's
``gauge_length_m`` and ``diameter_m`` convert displacement and force to strain and stress
(ε = δ/L, σ = F/A); the file's stiffness on the loaded axis must equal E·A/L with A = πd²/4
within ``stiffness_rtol`` (the specimen then uses A = k·L/E, so that stiffness holds exactly).
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from .damage import Softening
from .life import LifeModelKind, MeanStressCorrection
from .material import CyclicCurve, FatigueMaterial

Positive = Annotated[float, Field(gt=0)]
Negative = Annotated[float, Field(lt=0)]
Fraction = Annotated[float, Field(ge=0, lt=1)]
FatigueAxis = Literal["x", "y", "z"]
AXIS_INDEX: dict[str, int] = {"x": 0, "y": 1, "z": 2}


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class FatigueMaterialConfig(_Model):
    """Cyclic and strain–life constants, with their sources (see :mod:`.material`)."""

    name: Annotated[str, Field(min_length=1)]
    youngs_modulus_pa: Positive
    fatigue_strength_coefficient_pa: Positive  # σ'_f
    fatigue_strength_exponent: Negative  # b
    fatigue_ductility_coefficient: Positive  # ε'_f
    fatigue_ductility_exponent: Negative  # c
    cyclic_curve: CyclicCurve = "compatible"
    cyclic_strength_coefficient_pa: Positive | None = None  # K' (H'), the fitted value
    cyclic_hardening_exponent: Annotated[float, Field(gt=0, lt=1)] | None = None  # n', fitted
    ultimate_strength_pa: Positive | None = None
    endurance_limit_pa: Positive | None = None
    sources: tuple[str, ...] = ()

    @model_validator(mode="after")
    def _fitted_needs_values(self) -> FatigueMaterialConfig:
        if self.cyclic_curve == "fitted" and (
            self.cyclic_strength_coefficient_pa is None or self.cyclic_hardening_exponent is None
        ):
            raise ValueError(
                "cyclic_curve: fitted needs cyclic_strength_coefficient_pa and "
                "cyclic_hardening_exponent (or use cyclic_curve: compatible)"
            )
        return self

    def build(self) -> FatigueMaterial:
        return FatigueMaterial(
            name=self.name,
            youngs_modulus_pa=self.youngs_modulus_pa,
            fatigue_strength_coefficient_pa=self.fatigue_strength_coefficient_pa,
            fatigue_strength_exponent=self.fatigue_strength_exponent,
            fatigue_ductility_coefficient=self.fatigue_ductility_coefficient,
            fatigue_ductility_exponent=self.fatigue_ductility_exponent,
            cyclic_curve=self.cyclic_curve,
            fitted_strength_coefficient_pa=self.cyclic_strength_coefficient_pa,
            fitted_hardening_exponent=self.cyclic_hardening_exponent,
            ultimate_strength_pa=self.ultimate_strength_pa,
            endurance_limit_pa=self.endurance_limit_pa,
            sources=self.sources,
        )


class SofteningConfig(_Model):
    """s(D) = 1 − k((D − D0)/(1 − D0))^m above D0 (see :mod:`.damage`)."""

    onset_damage: Fraction = 0.9
    loss_at_failure: Fraction = 0.5
    exponent: Positive = 2.0

    def build(self) -> Softening:
        return Softening(self.onset_damage, self.loss_at_failure, self.exponent)


class FatigueConfig(_Model):
    """The fatigue law on one translational axis of the specimen."""

    axis: FatigueAxis = "z"
    material: FatigueMaterialConfig
    life_model: LifeModelKind = "strain-life"
    mean_stress: MeanStressCorrection = "morrow"
    softening: SofteningConfig = SofteningConfig()
    # Reversal gate (strain): excursions smaller than this are not cycles. Default: a tenth of
    # the elastic strain at the endurance limit (or at Basquin's 10^7 cycles without one).
    reversal_gate_strain: Positive | None = None
    # Allowed relative mismatch between the file's stiffness on the axis and E·A/L.
    stiffness_rtol: Annotated[float, Field(gt=0, le=0.2)] = 0.02

    @model_validator(mode="after")
    def _correction_fits_model(self) -> FatigueConfig:
        if self.life_model == "strain-life" and self.mean_stress == "goodman":
            raise ValueError(
                "mean_stress: goodman is a stress–life correction; with life_model: strain-life "
                "use morrow, swt or none"
            )
        if self.mean_stress == "goodman" and self.material.ultimate_strength_pa is None:
            raise ValueError("mean_stress: goodman needs material.ultimate_strength_pa")
        return self

    @property
    def axis_index(self) -> int:
        return AXIS_INDEX[self.axis]

    def gate_strain(self) -> float:
        if self.reversal_gate_strain is not None:
            return self.reversal_gate_strain
        m = self.material
        ref = m.endurance_limit_pa
        if ref is None:
            ref = m.fatigue_strength_coefficient_pa * (2e7) ** m.fatigue_strength_exponent
        return 0.1 * ref / m.youngs_modulus_pa
