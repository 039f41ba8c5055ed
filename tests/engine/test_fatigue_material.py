"""Ramberg–Osgood curve and Masing hysteresis (engine/fatigue/material.py, masing.py)."""

from __future__ import annotations

import itertools
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from engine.fatigue import FatigueMaterial, MasingMaterial, RambergOsgood

STEEL = FatigueMaterial(  # AISI 4340 constants of profiles/specimens/smooth-steel-4340.yaml
    name="AISI 4340",
    youngs_modulus_pa=207e9,
    fatigue_strength_coefficient_pa=1879e6,
    fatigue_strength_exponent=-0.0859,
    fatigue_ductility_coefficient=0.640,
    fatigue_ductility_exponent=-0.636,
    fitted_strength_coefficient_pa=1910e6,
    fitted_hardening_exponent=0.123,
)
CURVE = STEEL.curve()


def test_compatible_constants() -> None:
    """n' = b/c, K' = σ'f/ε'f^n' (Dowling eq. 14.7): 0.1351 and 1996 MPa for 4340."""
    assert CURVE.n == pytest.approx(0.0859 / 0.636, rel=1e-12)
    assert CURVE.k_pa == pytest.approx(1879e6 / 0.640 ** (0.0859 / 0.636), rel=1e-12)
    assert CURVE.k_pa == pytest.approx(1995.7e6, rel=1e-4)
    fitted = FatigueMaterial(**{**_fields(STEEL), "cyclic_curve": "fitted"}).curve()
    assert (fitted.k_pa, fitted.n) == (1910e6, 0.123)


def _fields(m: FatigueMaterial) -> dict[str, object]:
    return {k: getattr(m, k) for k in m.__slots__}  # type: ignore[attr-defined]


@given(st.floats(min_value=1e-9, max_value=0.2))
@settings(max_examples=200, deadline=None)
def test_stress_inverts_strain(eps: float) -> None:
    s = CURVE.stress(eps)
    assert CURVE.strain(s) == pytest.approx(eps, rel=1e-10)
    assert CURVE.stress(-eps) == -s


def _loop(mat: MasingMaterial, amplitude: float, n: int = 400) -> list[tuple[float, float]]:
    """One strain cycle +a → −a → +a in n steps; (ε, σ) pairs."""
    out = []
    for i in range(n + 1):
        eps = amplitude * math.cos(2 * math.pi * i / n)
        out.append((eps, mat.commit(eps)[0]))
    return out


@pytest.mark.parametrize("amplitude", [0.004, 0.01, 0.02])
def test_masing_loop_closes_with_the_analytic_energy(amplitude: float) -> None:
    """A stable loop of amplitude ε_a closes on itself, its tips sit on the cyclic curve and its
    area is ΔW = Δσ Δε_p (1 − n')/(1 + n')."""
    mat = MasingMaterial(CURVE)
    for i in range(101):  # virgin loading 0 → +a
        mat.commit(amplitude * i / 100)
    path = _loop(mat, amplitude, 2000)
    (e0, s0), (e1, s1) = path[0], path[-1]
    assert e1 == pytest.approx(e0) and s1 == pytest.approx(s0, rel=1e-9)
    sa = CURVE.stress(amplitude)
    assert s0 == pytest.approx(sa, rel=1e-9)
    assert path[1000][1] == pytest.approx(-sa, rel=1e-6)  # the valley tip, mirror image
    # ∮σ dε over the cycle (trapezoids): the dissipated energy per unit volume
    energy = sum(
        0.5 * (s_a + s_b) * (e_b - e_a) for (e_a, s_a), (e_b, s_b) in itertools.pairwise(path)
    )
    assert energy > 0
    assert energy == pytest.approx(CURVE.loop_energy(sa), rel=2e-3)


def test_memory_inner_loop_does_not_disturb_the_outer_branch() -> None:
    """Dowling §12.6: after an inner loop closes, the outer branch continues as if it had never
    happened (same stress at the same strain)."""
    plain, looped = MasingMaterial(CURVE), MasingMaterial(CURVE)
    for m in (plain, looped):
        m.commit(0.01)
        m.commit(-0.009)
    plain.commit(0.008)
    for eps in (0.004, 0.001, 0.004, 0.006):  # inner loop 0.004 ↔ 0.001, then on upwards
        looped.commit(eps)
    looped.commit(0.008)
    assert looped.stress_pa == pytest.approx(plain.stress_pa, rel=1e-12)
    assert looped.reversal_count == plain.reversal_count == 2


def test_trial_has_no_side_effects_and_step_size_does_not_matter() -> None:
    coarse, fine = MasingMaterial(CURVE), MasingMaterial(CURVE)
    for target in (0.01, -0.006, 0.004):
        coarse.trial(target * 0.5)
        coarse.commit(target)
        start = fine.strain
        for i in range(1, 51):
            fine.commit(start + (target - start) * i / 50)
    assert coarse.stress_pa == pytest.approx(fine.stress_pa, rel=1e-9)


def test_initial_tangent_is_youngs_modulus() -> None:
    mat = MasingMaterial(RambergOsgood(207e9, 1996e6, 0.135))
    _, tangent = mat.trial(1e-7)
    assert tangent == pytest.approx(207e9, rel=1e-6)
