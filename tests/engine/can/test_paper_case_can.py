"""The paper's cases over the emulated CAN path at the CAN rate (510 Hz), against the engine
issue's acceptance figures and against the in-process simulator at the same rate.

Measured (seed 0), bus / simulator at 510 Hz:

- 5.1 triangle p95 1.94/2.04/2.08 % / 1.98/1.97/1.97 % (Fz/Mx/Mz), stiffness error ≤ 0.40 %;
- 5.1 square overshoot 1.8/1.9/1.8 % / 1.8/1.9/1.5 %; 5× softer ≤ 1.2 % / 1.2 %; 5× stiffer
  ≤ 2.3 % / 2.8 % (18 % and 45 % over the bus before the drive model of engine.can.drive_model:
  the drives derived a velocity feed-forward from the set-point difference on every edge);
- 5.2 sine 1.04/1.03/1.04/1.01/1.01/1.02× / 1.02/1.06/1.04/0.94/1.03/0.97×, stiffness ≤ 1.05 %
  / 1.17 % from 0.1 s after the drop (8.4 % on Fz before the RLS's per-sample constants were
  carried to the rate); triangle ≤ 1.17× / 1.19×; rectangular overshoot before the drop
  ≤ 4.2 % / 4.3 %, after ≤ 1.4 % / 1.5 %;
- 5.2 on the 5× stiffer specimen over the bus: sine ≤ 1.02×, triangle ≤ 1.16×, rectangular
  ≤ 3.8 % before and ≤ 3.0 % after the drop (5.7 % after with the 1 kHz shaping acceleration).
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest

from engine import analysis
from server.outputs import run_figures
from server.simulate import simulate

pytestmark = pytest.mark.slow


@cache
def _run(
    kind: str, rate_hz: float | None, profile: str, variant: str, specimen: str | None = None
) -> tuple[dict, float]:
    data, summary, ctx = simulate(
        profile,
        variant=variant,
        specimen_ref=specimen,
        controller="adaptive",
        machine_file=None,
        seed=0,
        machine_kind=kind,
        control_rate_hz=rate_hz,
    )
    assert summary.end_reason == "program completed"
    figs = run_figures(data, ctx["program"], ctx["specimen_schedule"])
    if variant == "rectangular":
        amps = [f["amplitude"] for f in figs["dofs"]]
        t = data[:, 0]
        for key, part in (("before", data[t < 0.7]), ("after", data[t > 0.8])):
            figs[f"overshoot_{key}"] = [analysis.overshoot(part, i, a) for i, a in enumerate(amps)]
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
        # agreement with the simulator: measured 1.68/1.88/1.87 % vs 1.98/1.97/1.99 % (Fz/Mx/Mz);
        # the rest is the drive's velocity feed-forward from the set-point difference, 16-bit
        # force counts and another noise sequence (an exact mapping agrees to 0.002 points)
        assert abs(f["error_p95"] - sim_figs[dof]["error_p95"]) < 0.005, dof


def test_case_5_2_sine_over_can_stays_stable_after_the_drop() -> None:
    """At 510 Hz the 1 kHz gains went unstable after the softening (error 9–98× its pre-drop
    level); settings_for_rate keeps the feedback's shape per tick. Measured over the bus:
    1.03/1.04/1.05/0.98/0.99/1.03× (Fx..Mz), gains ×9.9."""
    figs, _ = _run("can-emulated", None, "six-component", "sine")
    drop = {d["dof"]: d for d in figs["drop"]}
    assert len(drop) == 6
    for dof, d in drop.items():
        assert d["ratio"] < 2.0, f"{dof}: {d['ratio']:.2f}× its pre-drop error"
        assert 8.0 < d["gain_ratio"] < 12.0, (dof, d["gain_ratio"])


def test_case_5_2_sine_over_can_recovers_like_the_simulator() -> None:
    """Measured over the bus at 510 Hz: 1.03 / 1.04 / 1.05 / 0.98 / 0.99 / 1.03× (Fx..Mz); the
    in-process simulator at the same rate 1.01 / 1.07 / 1.04 / 0.94 / 1.04 / 0.97×. (Before the
    plant's Newton correction, the estimator's damped strut law and the inertia compression it
    was up to 1.57× over the bus.)"""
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


def test_case_5_2_rectangular_over_can_does_not_overshoot() -> None:
    bus, _ = _run("can-emulated", None, "six-component", "rectangular")
    sim, _ = _run("sim", CAN_RATE_HZ, "six-component", "rectangular")
    for key in ("before", "after"):
        b, m = np.array(bus[f"overshoot_{key}"]), np.array(sim[f"overshoot_{key}"])
        assert np.all(b < 0.05), f"{key} the drop: {np.round(100 * b, 2)} %"
        assert np.all(np.abs(b - m) < 0.01), f"{key}: bus {b}, simulator {m}"


def test_case_5_2_over_can_holds_on_a_5x_stiffer_specimen() -> None:
    stiff = "paper-softening-5x-stiffer"
    for variant in ("sine", "triangle"):
        bus, _ = _run("can-emulated", None, "six-component", variant, stiff)
        for d in bus["drop"]:
            assert d["ratio"] < 1.5, (variant, d["dof"], d["ratio"])
            assert d["stiffness_error_after"] < 0.05, (
                variant,
                d["dof"],
                d["stiffness_error_after"],
            )
    bus, _ = _run("can-emulated", None, "six-component", "rectangular", stiff)
    for key in ("before", "after"):
        over = np.array(bus[f"overshoot_{key}"])
        assert np.all(over < 0.05), f"{key} the drop: {np.round(100 * over, 2)} %"
