"""Paper case 5.1 over the emulated CAN path at the CAN rate, against the simulator at that rate."""

from __future__ import annotations

import pytest

from server.outputs import run_figures
from server.simulate import simulate

pytestmark = pytest.mark.slow


def _figures(kind: str, rate_hz: float | None) -> tuple[dict[str, dict], float]:
    data, summary, ctx = simulate(
        "tension-bending-torsion",
        variant="triangle",
        specimen_ref=None,
        controller="adaptive",
        machine_file=None,
        seed=0,
        machine_kind=kind,
        control_rate_hz=rate_hz,
    )
    assert summary.end_reason == "program completed"
    figs = run_figures(data, ctx["program"], ctx["specimen_schedule"])
    return {f["dof"]: f for f in figs["dofs"]}, ctx["control_rate_hz"]


def test_case_5_1_triangle_over_can_matches_the_simulator() -> None:
    can_figs, rate = _figures("can-emulated", None)
    assert rate == pytest.approx(510.2, abs=0.1)
    sim_figs, _ = _figures("sim", rate)
    for dof, f in can_figs.items():
        # the engine issue's acceptance figures, at the CAN rate
        assert f["error_p95"] < 0.04, f"{dof}: p95 {f['error_p95']:.2%}"
        assert f["stiffness_error_max"] < 0.02, f"{dof}: stiffness {f['stiffness_error_max']:.2%}"
        # agreement with the simulator: measured 2.05/2.21/2.03 % vs 1.97/1.98/1.88 % (Fz/Mx/Mz);
        # the rest is the drive's velocity feed-forward from the set-point difference, 16-bit
        # force counts and another noise sequence (an exact mapping agrees to 0.002 points)
        assert abs(f["error_p95"] - sim_figs[dof]["error_p95"]) < 0.005, dof
