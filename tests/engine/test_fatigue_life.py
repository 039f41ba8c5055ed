"""Life curves and mean-stress corrections (engine/fatigue/life.py)."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from engine.fatigue import FatigueMaterial, LifeModel

STEEL = FatigueMaterial(
    name="AISI 4340",
    youngs_modulus_pa=207e9,
    fatigue_strength_coefficient_pa=1879e6,
    fatigue_strength_exponent=-0.0859,
    fatigue_ductility_coefficient=0.640,
    fatigue_ductility_exponent=-0.636,
    ultimate_strength_pa=1468e6,
    endurance_limit_pa=540e6,
)


@given(st.floats(min_value=1.0, max_value=1e7))
@settings(max_examples=100, deadline=None)
def test_coffin_manson_round_trip(n: float) -> None:
    m = STEEL
    two_n = 2 * n
    ea = (
        m.fatigue_strength_coefficient_pa / m.youngs_modulus_pa * two_n**m.fatigue_strength_exponent
        + m.fatigue_ductility_coefficient * two_n**m.fatigue_ductility_exponent
    )
    assert LifeModel(STEEL).coffin_manson_cycles(ea) == pytest.approx(n, rel=1e-9)


def test_basquin_and_endurance_limit() -> None:
    life = LifeModel(STEEL, "stress-life", "none")
    assert life.basquin_cycles(1879e6 * (2e5) ** -0.0859) == pytest.approx(1e5, rel=1e-9)
    assert life.basquin_cycles(539e6) == math.inf  # below σ_e = 540 MPa: runout
    assert life.basquin_cycles(541e6) == pytest.approx(0.5 * (541 / 1879) ** (1 / -0.0859))


def test_compatible_constants_make_strain_and_stress_life_agree() -> None:
    """With n' = b/c, K' = σ'f/ε'f^n', the RO strain of a stress amplitude has Basquin's life
    under Coffin–Manson (zero mean)."""
    curve = STEEL.curve()
    life = LifeModel(STEEL, "strain-life", "none")
    for sa in (600e6, 800e6, 1100e6):
        n_strain = life.cycles_to_failure(
            strain_amplitude=curve.strain(sa), stress_amplitude=sa, mean_stress=0.0
        )
        assert n_strain == pytest.approx(life.basquin_cycles(sa), rel=1e-9)


@pytest.mark.parametrize("correction", ["goodman", "morrow", "swt"])
def test_tensile_mean_stress_shortens_life(correction: str) -> None:
    life = LifeModel(STEEL, "stress-life", correction)  # type: ignore[arg-type]
    assert life.basquin_cycles(700e6, 200e6) < life.basquin_cycles(700e6, 0.0)
    assert life.equivalent_amplitude_pa(700e6, 0.0) == pytest.approx(700e6)


def test_mean_stress_formulas() -> None:
    goodman = LifeModel(STEEL, "stress-life", "goodman")
    assert goodman.equivalent_amplitude_pa(500e6, 734e6) == pytest.approx(1000e6)
    swt = LifeModel(STEEL, "stress-life", "swt")
    assert swt.equivalent_amplitude_pa(400e6, 500e6) == pytest.approx(math.sqrt(900e6 * 400e6))
    assert swt.basquin_cycles(400e6, -500e6) == math.inf  # σ_max ≤ 0: no damage under SWT


def test_goodman_needs_stress_life() -> None:
    with pytest.raises(ValueError, match="stress–life correction"):
        LifeModel(STEEL, "strain-life", "goodman")
