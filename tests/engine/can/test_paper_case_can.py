"""The paper's cases over the emulated CAN path at the CAN rate (5.1 against the simulator)."""

from __future__ import annotations

import pytest

from server.outputs import run_figures
from server.simulate import simulate

pytestmark = pytest.mark.slow


def _run(kind: str, rate_hz: float | None, profile: str, variant: str) -> tuple[dict, float]:
    data, summary, ctx = simulate(
        profile,
        variant=variant,
        specimen_ref=None,
        controller="adaptive",
        machine_file=None,
        seed=0,
        machine_kind=kind,
        control_rate_hz=rate_hz,
    )
    assert summary.end_reason == "program completed"
    return run_figures(data, ctx["program"], ctx["specimen_schedule"]), ctx["control_rate_hz"]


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
