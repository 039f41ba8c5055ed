"""The fatigue specimen driven with synthetic histories (no closed loop): LCF against
Coffin–Manson, HCF against Basquin, runout below the endurance limit, determinism, and the
specimen file (engine/fatigue/specimen.py, profiles/specimens/fatigue-*.yaml).

Strain control prescribes δz = ε·L at the reversal points (the Masing law depends only on the
reversal points, so two points per cycle are exact). Force control finds δz for each target
force with a bracketed Newton iteration on the specimen's own evaluate(), as an ideal force
controller would.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from engine.config_files import read_yaml_mapping
from engine.errors import ConfigError
from engine.fatigue import FatigueSpecimen
from engine.specimens import (
    ElastoPlasticSpecimen,
    LinearSpecimen,
    build_specimen,
    load_specimen,
    specimen_from_dict,
)

SPECIMENS = Path(__file__).resolve().parents[2] / "profiles" / "specimens"
STEEL = SPECIMENS / "smooth-steel-4340.yaml"
ALUMINIUM = SPECIMENS / "smooth-aluminium-7075.yaml"
ZERO = np.zeros(6)


def _specimen(path: Path = STEEL) -> FatigueSpecimen:
    spec = build_specimen(load_specimen(path))
    assert isinstance(spec, FatigueSpecimen)
    return spec


def _strain_cycles(spec: FatigueSpecimen, amplitude: float, max_cycles: int) -> int:
    """Fully reversed strain cycles until fracture; returns the cycle in which it broke."""
    length = 0.050
    delta, t = np.zeros(6), 0.0
    for n in range(1, max_cycles + 1):
        for eps in (amplitude, -amplitude):
            delta[2] = eps * length
            t += 0.025
            spec.commit(t, delta, ZERO)
            if spec.broken:
                return n
    return max_cycles


def _axial_delta(spec: FatigueSpecimen, t: float, force: float, guess: float) -> np.ndarray:
    """δ with F_z(δ) = force (bracketed Newton on evaluate; F_z increases with δz)."""
    delta = np.zeros(6)

    def f(d: float) -> tuple[float, float]:
        delta[2] = d
        wrench, tangent = spec.evaluate(t, delta, ZERO)
        return wrench[2] - force, tangent[2, 2]

    lo, hi = -1e-2, 1e-2  # ±10 mm: far beyond any stable cycle of a 50 mm gauge length
    d = min(max(guess, lo), hi)
    for _ in range(100):
        r, k = f(d)
        if abs(r) <= 1e-9 * abs(force) + 1e-6:
            break
        lo, hi = (lo, d) if r > 0 else (d, hi)
        d_new = d - r / k
        d = d_new if lo < d_new < hi else 0.5 * (lo + hi)
    delta[2] = d
    return delta


def _force_cycles(spec: FatigueSpecimen, peak_n: float, valley_n: float, max_cycles: int) -> int:
    t, guesses = 0.0, [0.0, 0.0]
    for n in range(1, max_cycles + 1):
        for j, force in enumerate((peak_n, valley_n)):
            t += 0.025
            delta = _axial_delta(spec, t, force, guesses[j])
            guesses[j] = float(delta[2])
            spec.commit(t, delta, ZERO)
            if spec.broken:
                return n
    return max_cycles


# -- acceptance figures ----------------------------------------------------------------------
@pytest.mark.parametrize("amplitude", [0.01, 0.006])
def test_lcf_strain_control_fails_at_coffin_manson(amplitude: float) -> None:
    """ε_a = 1.0 %: Coffin–Manson 951.2 cycles, simulated fracture in cycle 953; ε_a = 0.6 %:
    4 820 vs 4 822 (strain control: softening does not feed back into the damage)."""
    spec = _specimen()
    predicted = spec.life.coffin_manson_cycles(amplitude)
    broke = _strain_cycles(spec, amplitude, int(2 * predicted))
    assert spec.broken
    assert broke == pytest.approx(predicted, rel=0.20)
    assert broke == pytest.approx(
        predicted, rel=0.01
    )  # strain control: softening does not feed back


def test_hcf_force_control_fails_at_basquin() -> None:
    """σ_a = 760 MPa, R = −1: Basquin 18 853 cycles, simulated 17 650 (−6.4 %: the end-of-life
    softening raises the effective stress under force control and brings fracture forward)."""
    spec = _specimen()
    area = math.pi * 0.008**2 / 4
    sa = 760e6
    predicted = spec.life.basquin_cycles(sa)
    broke = _force_cycles(spec, sa * area, -sa * area, int(2 * predicted))
    assert spec.broken
    assert broke == pytest.approx(predicted, rel=0.20)
    assert broke < predicted  # softening only ever shortens a force-controlled life


def test_hcf_force_control_with_mean_stress() -> None:
    """R = 0.1 (the issue's HCF profile), σ_a = 500 MPa, σ_m = 611 MPa: Morrow–Basquin predicts
    σ_ar = σ_a/(1 − σ_m/σ'f) = 741 MPa, 25 317 cycles; the strain–life simulation (modified
    Morrow) breaks in cycle 23 538 (−7.0 %)."""
    spec = _specimen()
    area = math.pi * 0.008**2 / 4
    sa, r = 500e6, 0.1
    smax = 2 * sa / (1 - r)
    sm = smax - sa
    predicted = spec.life.basquin_cycles(sa, sm)
    broke = _force_cycles(spec, smax * area, r * smax * area, int(2 * predicted))
    assert spec.broken
    assert broke == pytest.approx(predicted, rel=0.20)


def test_below_endurance_runs_out() -> None:
    """σ_a = 530 MPa < σ_e = 540 MPa: no damage at all, so the 10^7-cycle runout is reached."""
    spec = _specimen()
    area = math.pi * 0.008**2 / 4
    assert spec.life.basquin_cycles(530e6) == math.inf
    done = _force_cycles(spec, 530e6 * area, -530e6 * area, 5000)
    assert done == 5000 and not spec.broken
    assert spec.damage == 0.0 and spec.cycles >= 4998


def test_softening_then_fracture_under_strain_control() -> None:
    """The load amplitude falls from D = 0.9 (10 % lower near D ≈ 0.95) and the section
    cracks at D = 1; the events say so."""
    spec = _specimen()
    delta, t = np.zeros(6), 0.0
    loads: list[float] = []
    for _ in range(2000):
        peak = 0.0
        for eps in (0.01, -0.01):
            delta[2] = eps * 0.05
            t += 0.025
            spec.commit(t, delta, ZERO)
            peak = max(peak, spec.evaluate(t, delta, ZERO)[0][2])
        loads.append(peak)
        if spec.broken:
            break
    stable = loads[10]
    first_drop = next(i for i, f in enumerate(loads) if f < 0.9 * stable)
    nf = spec.life.coffin_manson_cycles(0.01)
    assert first_drop == pytest.approx(0.95 * nf, rel=0.02)
    events = spec.pop_events()
    assert any("stiffness starts to fall" in e for e in events)
    assert any("Miner damage reached 1" in e for e in events)
    assert spec.true_stiffness(t + 1.0)[2, 2] < 1e-3 * spec.elastic_stiffness[2, 2]


def test_deterministic() -> None:
    a, b = _specimen(), _specimen()
    ra = _strain_cycles(a, 0.008, 5000)
    rb = _strain_cycles(b, 0.008, 5000)
    assert ra == rb and a.damage == b.damage and a.pop_events() == b.pop_events()
    a.reset()
    assert a.damage == 0.0 and a.cycles == 0.0 and not a.broken
    assert _strain_cycles(a, 0.008, 5000) == rb


def test_aluminium_preset() -> None:
    """7075-T6 (fitted cyclic curve, SWT, no endurance limit): ε_a = 1 % follows Coffin–Manson
    (775 cycles)."""
    spec = _specimen(ALUMINIUM)
    assert spec.material.endurance_limit_pa is None
    nf = spec.life.coffin_manson_cycles(0.01)
    length = 0.025
    delta, t, broke = np.zeros(6), 0.0, 0
    for n in range(1, int(2 * nf)):
        for eps in (0.01, -0.01):
            delta[2] = eps * length
            t += 0.025
            spec.commit(t, delta, ZERO)
        if spec.broken:
            broke = n
            break
    assert broke == pytest.approx(nf, rel=0.05)


# -- the specimen file -----------------------------------------------------------------------
def _steel_dict() -> dict[str, Any]:
    return dict(read_yaml_mapping(STEEL, "specimen file"))


def test_without_fatigue_section_nothing_changes() -> None:
    assert isinstance(build_specimen(load_specimen(SPECIMENS / "paper-steel.yaml")), LinearSpecimen)
    plastic = build_specimen(load_specimen(SPECIMENS / "steel-elastic-plastic.yaml"))
    assert isinstance(plastic, ElastoPlasticSpecimen)
    assert load_specimen(SPECIMENS / "paper-steel.yaml").fatigue is None


@pytest.mark.parametrize(
    ("change", "needle"),
    [
        ({"stiffness": [2e8, 2e8, 1.5e8, 2e4, 2e4, 2e4]}, "E·A/L"),
        ({"geometry": {"gauge_length_m": 0.05}}, "diameter_m"),
        ({"plastic": {"yield": [None, None, 1e4, None, None, None]}}, "exclude each other"),
        ({"fatigue": {"material": {"name": "x"}}}, "youngs_modulus_pa"),
    ],
)
def test_bad_fatigue_files_rejected(change: dict[str, Any], needle: str) -> None:
    data = {**_steel_dict(), **change}
    with pytest.raises(ConfigError, match=needle):
        specimen_from_dict(data)


def test_goodman_needs_stress_life_in_file() -> None:
    data = _steel_dict()
    data["fatigue"] = {**data["fatigue"], "mean_stress": "goodman"}
    with pytest.raises(ConfigError, match="stress–life correction"):
        specimen_from_dict(data)
    data["fatigue"]["life_model"] = "stress-life"
    assert specimen_from_dict(data).fatigue is not None


@pytest.mark.parametrize("with_schedule", [False, True])
def test_the_substeps_factors_are_stiffness_factor_at_each_time(with_schedule: bool) -> None:
    """stiffness_factors_at (the plant's period) fills m(t) in one go where m cannot depend on t
    and calls stiffness_factor at each time otherwise: the same floats either way, also after
    damage has softened the bar."""
    doc = dict(read_yaml_mapping(STEEL, "specimen file"))
    if with_schedule:
        doc["schedule"] = [{"start_s": 0.10, "end_s": 0.20, "factor": 0.5}]
    spec = build_specimen(specimen_from_dict(doc))
    assert isinstance(spec, FatigueSpecimen)
    spec._soft = 0.8125  # as after Miner damage past the softening onset (engine.fatigue.damage)
    times = 0.095 + np.arange(1, 40) * 1e-3  # across the ramp's start
    out = np.full(len(times), np.nan)
    spec.stiffness_factors_at(times.tolist(), out)  # a list, as the plant's period passes
    expected = np.array([spec.stiffness_factor(float(t)) for t in times])
    np.testing.assert_array_equal(out, expected)
    assert (len(set(expected.tolist())) > 1) == with_schedule  # the ramp shows in the factors


def test_the_detector_goes_to_the_compiled_substeps_and_back() -> None:
    """prepare_substeps packs the reversal detector's state for the kernel's gate_update and
    book_substeps takes it back (and books what it confirmed): fed in runs of 8 substeps that way,
    the detector ends in the state, and the specimen with the damage, of one fed sample by
    sample through commit's own detector update."""
    from engine import kernels_plant_fatigue as kpf
    from engine.fatigue.counting import ReversalDetector

    compiled, python = _specimen(), _specimen()
    width = compiled._detector.gate
    rng = np.random.default_rng(3)
    values = (np.cumsum(rng.normal(0.0, 1.0, 800)) * width).tolist()
    times = (np.arange(1, 801) * 1.25e-4).tolist()
    stresses = [v * 2.0e11 for v in values]
    for i in range(0, 800, 8):
        gate = compiled.prepare_substeps(8)
        for t, v, s in zip(times[i : i + 8], values[i : i + 8], stresses[i : i + 8], strict=True):
            if python._t_fracture is None:  # as commit
                python._book(t, v, s)
            if kpf.gate_update(gate, v, s, t):
                compiled.book_substeps(gate, t)
                gate = compiled.prepare_substeps(8)
        compiled.book_substeps(gate, None)
    assert compiled._detector.state() == python._detector.state()
    assert compiled._miner.cycles == python._miner.cycles > 20
    assert compiled._miner.damage == python._miner.damage > 0.0
    assert compiled._t_fracture == python._t_fracture
    fresh = ReversalDetector(width)
    assert fresh.state() != python._detector.state()  # the comparison can fail
