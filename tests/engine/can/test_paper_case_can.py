"""The paper's cases over the emulated CAN path at the CAN rate (510 Hz), against the engine
issue's acceptance figures and against the in-process simulator at the same rate and on the same
plant.

The default CAN file carries the drives' filtered load cells (engine.can.machine), so the
emulator runs the resolved plant (8 substeps, linear CSP interpolation:
engine.can.factory.emulated_plant_config) and the simulator here does too, with its oversampled
cells; both take the estimator's previous timing. Measured (seed 0, session 13), bus /
simulator:

- 5.1 triangle p95 2.33/2.73/2.65 % / 2.38/2.71/2.64 % (Fz/Mx/Mz), stiffness error ≤ 0.79 %
  / 1.16 %;
- 5.1 square overshoot ≤ 0.86 % / 0.78 %; 5× stiffer ≤ 1.01 % / 1.12 %; 5× softer ≤ 0.86 % /
  0.78 %;
- 5.2 sine 0.97–1.04× / 0.97–1.05×, stiffness ≤ 0.69 % / 1.14 % from 0.1 s after the drop,
  gains ×9.9; triangle 1.03–1.12× / 0.99–1.18× (stiffness ≤ 1.24 % / 1.57 %); 5× stiffer sine
  ≤ 1.00× / 1.02×, triangle ≤ 1.12× / 1.14×;
- 5.2 rectangular, overshoot before the drop 1.68/0.78/0.45/1.19/1.01/1.40 % /
  1.56/0.89/0.47/1.15/1.14/0.60 %, after ≤ 1.40 % / 1.26 %. (7.0 % on Fx before the inertia
  feed-forward predicted the drives from the present nuts and with their linear interpolation:
  the excursion 26 ms after Fy's 10 kN step.) On the 5× stiffer specimen ≤ 2.95 % / 3.08 %
  before and ≤ 2.33 % / 2.14 % after (Mx 11.61 % before the retune transfer,
  engine.kernels_target.retune_transfer, and 5.89 % with it while the shaping's acceleration
  limit was 7.7 m/s² at this rate, engine.build.settings_for_rate).

With one cell sample a cycle (the map before session 12) the same plant failed 5.1's triangle
(Mz p95 12.5 %) and went unstable in 5.2 (Mx 307× its pre-drop error), docs/step-halving.md.
On the one-substep plant, whose implicit Euler damps the leg modes, both maps pass; the CAN-FD
file of test_machine.py (one force sample) still runs there, reading for reading against the
simulator.
"""

from __future__ import annotations

import tempfile
from functools import cache
from pathlib import Path

import numpy as np
import pytest
import yaml

from engine import analysis
from engine.can import load_can_config
from engine.can.factory import emulated_plant_config
from engine.machine_config import load_machine
from server.outputs import run_figures
from server.simulate import simulate

pytestmark = pytest.mark.slow


@cache
def _emulated_plant_file() -> str:
    """The machine file of the emulator's plant, for the simulator to run the same plant."""
    cfg = emulated_plant_config(load_machine(None), load_can_config(None))
    assert cfg.rates.plant_substeps == 8  # the default CAN file's filtered cells
    path = Path(tempfile.mkdtemp(prefix="hexatest-can-")) / "machine-emulated-plant.yaml"
    path.write_text(yaml.safe_dump(cfg.model_dump(mode="json"), sort_keys=False))
    return str(path)


@cache
def _run(
    kind: str, rate_hz: float | None, profile: str, variant: str, specimen: str | None = None
) -> tuple[dict, float]:
    data, summary, ctx = simulate(
        profile,
        variant=variant,
        specimen_ref=specimen,
        controller="adaptive",
        machine_file=None if kind != "sim" else _emulated_plant_file(),
        seed=0,
        machine_kind=kind,
        control_rate_hz=rate_hz,
    )
    assert summary.end_reason == "program completed"
    figs = run_figures(data, ctx["program"], ctx["specimen_schedule"])
    if variant == "rectangular":
        amps = [f["amplitude"] for f in figs["dofs"]]
        for key, window in (("before", analysis.BEFORE_DROP), ("after", analysis.AFTER_DROP)):
            figs[f"overshoot_{key}"] = [
                analysis.overshoot(data, i, a, window=window) for i, a in enumerate(amps)
            ]
    return figs, ctx["control_rate_hz"]


def _figures(kind: str, rate_hz: float | None) -> tuple[dict[str, dict], float]:
    figs, rate = _run(kind, rate_hz, "tension-bending-torsion", "triangle")
    return {f["dof"]: f for f in figs["dofs"]}, rate


def test_case_5_1_triangle_over_can_matches_the_simulator() -> None:
    can_figs, rate = _figures("can-emulated", None)
    assert rate == pytest.approx(510.2, abs=0.1)
    sim_figs, _ = _figures("sim", rate)
    for dof, f in can_figs.items():
        # the engine issue's acceptance figures, at the CAN rate
        assert f["error_p95"] < 0.04, f"{dof}: p95 {f['error_p95']:.2%}"
        assert f["stiffness_error_max"] < 0.02, f"{dof}: stiffness {f['stiffness_error_max']:.2%}"
        # agreement with the simulator: measured 2.31/2.69/2.62 % vs 2.35/2.71/2.55 % (Fz/Mx/Mz);
        # the rest is the drive's velocity feed-forward from the set-point difference, 16-bit
        # force counts and another noise sequence
        assert abs(f["error_p95"] - sim_figs[dof]["error_p95"]) < 0.005, dof


def test_case_5_2_sine_over_can_stays_stable_after_the_drop() -> None:
    """At 510 Hz the 1 kHz gains went unstable after the softening (error 9–98× its pre-drop
    level); settings_for_rate keeps the feedback's shape per tick. Measured over the bus:
    1.03/1.03/1.03/0.99/1.02/1.04× (Fx..Mz), gains ×9.9."""
    figs, _ = _run("can-emulated", None, "six-component", "sine")
    drop = {d["dof"]: d for d in figs["drop"]}
    assert len(drop) == 6
    for dof, d in drop.items():
        assert d["ratio"] < 2.0, f"{dof}: {d['ratio']:.2f}× its pre-drop error"
        assert 8.0 < d["gain_ratio"] < 12.0, (dof, d["gain_ratio"])


def test_case_5_2_sine_over_can_recovers_like_the_simulator() -> None:
    """Measured over the bus at 510 Hz: 1.03 / 1.03 / 1.03 / 0.99 / 1.02 / 1.04× (Fx..Mz); the
    in-process simulator on the same plant 1.02 / 1.07 / 1.03 / 0.97 / 1.01 / 1.03×. (With one
    cell sample a cycle this plant went unstable: Mx 307×.)"""
    figs, _ = _run("can-emulated", None, "six-component", "sine")
    for d in figs["drop"]:
        assert d["ratio"] < 1.5, f"{d['dof']}: {d['ratio']:.2f}× its pre-drop error"


CAN_RATE_HZ = 510.2
SPECIMENS = [None, "paper-steel-5x-stiffer", "paper-steel-5x-softer"]


@pytest.mark.parametrize("specimen", SPECIMENS)
def test_case_5_1_square_over_can_overshoots_like_the_simulator(specimen: str | None) -> None:
    bus, _ = _run("can-emulated", None, "tension-bending-torsion", "square", specimen)
    sim, _ = _run("sim", CAN_RATE_HZ, "tension-bending-torsion", "square", specimen)
    for b, m in zip(bus["dofs"], sim["dofs"], strict=True):
        assert b["overshoot"] < 0.05, f"{b['dof']}: overshoot {b['overshoot']:.2%} over the bus"
        assert abs(b["overshoot"] - m["overshoot"]) < 0.01, (
            b["dof"],
            b["overshoot"],
            m["overshoot"],
        )


@pytest.mark.parametrize("specimen", SPECIMENS[1:])
def test_case_5_1_triangle_over_can_holds_for_other_specimens(specimen: str) -> None:
    bus, _ = _run("can-emulated", None, "tension-bending-torsion", "triangle", specimen)
    for f in bus["dofs"]:
        assert f["error_p95"] < 0.04, f"{f['dof']}: p95 {f['error_p95']:.2%}"
        assert f["stiffness_error_max"] < 0.02, f"{f['dof']}: {f['stiffness_error_max']:.2%}"


@pytest.mark.parametrize("variant", ["sine", "triangle"])
def test_case_5_2_over_can_estimates_the_new_stiffness(variant: str) -> None:
    """Estimate within 5 % of the new stiffness from 0.1 s after the drop, gains ~10×."""
    bus, _ = _run("can-emulated", None, "six-component", variant)
    for d in bus["drop"]:
        assert d["stiffness_error_after"] < 0.05, (d["dof"], d["stiffness_error_after"])
        assert 8.0 < d["gain_ratio"] < 12.0, (d["dof"], d["gain_ratio"])


def test_case_5_2_triangle_over_can_recovers_like_the_simulator() -> None:
    bus, _ = _run("can-emulated", None, "six-component", "triangle")
    sim, _ = _run("sim", CAN_RATE_HZ, "six-component", "triangle")
    for b, m in zip(bus["drop"], sim["drop"], strict=True):
        assert b["ratio"] < 1.5, f"{b['dof']}: {b['ratio']:.2f}× its pre-drop error"
        assert abs(b["ratio"] - m["ratio"]) < 0.15, (b["dof"], b["ratio"], m["ratio"])


STIFF = "paper-softening-5x-stiffer"


@pytest.mark.parametrize("specimen", [None, STIFF])
def test_case_5_2_rectangular_over_can_overshoots_like_the_simulator(
    specimen: str | None,
) -> None:
    """Measured: within 0.6 points of the simulator on the same plant, before and after."""
    bus, _ = _run("can-emulated", None, "six-component", "rectangular", specimen)
    sim, _ = _run("sim", CAN_RATE_HZ, "six-component", "rectangular", specimen)
    for key in ("before", "after"):
        b, m = np.array(bus[f"overshoot_{key}"]), np.array(sim[f"overshoot_{key}"])
        assert np.all(np.abs(b - m) < 0.01), f"{key}: bus {b}, simulator {m}"


def test_case_5_2_rectangular_over_can_does_not_overshoot() -> None:
    """Measured over the bus: 1.68/0.78/0.45/1.19/1.01/1.40 % before the drop, ≤ 1.40 % after
    (7.02 % before the controller's inertia feed-forward predicted the drives from the present
    nuts with their linear interpolation: Fx's excursion 26 ms after Fy's step)."""
    bus, _ = _run("can-emulated", None, "six-component", "rectangular")
    for key in ("before", "after"):
        b = np.array(bus[f"overshoot_{key}"])
        assert np.all(b < 0.05), f"{key} the drop: {np.round(100 * b, 2)} %"


def test_case_5_2_rectangular_over_can_on_a_5x_stiffer_specimen() -> None:
    """Measured over the bus ≤ 2.95 % before the drop and ≤ 2.33 % after. Mx after was 11.6 %
    before the retune transfer and 5.9 % with it while the shaping's acceleration limit kept its
    velocity step per tick at 510 Hz (7.7 m/s², now 3.9: engine.build.settings_for_rate)."""
    bus, _ = _run("can-emulated", None, "six-component", "rectangular", STIFF)
    for key in ("before", "after"):
        b = np.array(bus[f"overshoot_{key}"])
        assert np.all(b < 0.05), f"{key} the drop: {np.round(100 * b, 2)} %"


def test_case_5_2_over_can_holds_on_a_5x_stiffer_specimen() -> None:
    for variant in ("sine", "triangle"):
        bus, _ = _run("can-emulated", None, "six-component", variant, STIFF)
        for d in bus["drop"]:
            assert d["ratio"] < 1.5, (variant, d["dof"], d["ratio"])
            assert d["stiffness_error_after"] < 0.05, (
                variant,
                d["dof"],
                d["stiffness_error_after"],
            )
