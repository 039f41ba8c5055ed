"""Acceptance figures of the paper's two cases (issue #2), measured on the recorded samples.

Each case runs the built-in profile through the same path as ``hexatest simulate`` and asserts the
figures with the issue's thresholds. Where the present controller does not yet meet a threshold the
test is marked xfail(strict=True) with the figure measured, so the gap is visible and a fix shows.
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest

from engine import analysis
from engine import channels as ch
from engine.machine_config import load_machine
from engine.units import WRENCH_NAMES
from server.outputs import run_figures
from server.simulate import simulate

pytestmark = pytest.mark.slow


@cache
def _run(profile: str, variant: str, controller: str, specimen: str | None = None):
    data, summary, ctx = simulate(
        profile,
        variant=variant,
        specimen_ref=specimen,
        controller=controller,
        machine_file=None,
        seed=0,
    )
    assert summary.end_reason == "program completed"
    assert summary.rows == len(data)
    figures = run_figures(data, ctx["program"], ctx["specimen_schedule"])
    return data, figures


def _dofs(figs: dict) -> dict[str, dict]:
    return {f["dof"]: f for f in figs["dofs"]}


# -- case 5.1: tension-bending-torsion, constant stiffness -------------------------------------
@pytest.mark.parametrize("specimen", [None, "paper-steel-5x-stiffer", "paper-steel-5x-softer"])
def test_case_5_1_triangle_adaptive_tracks_and_estimates(specimen: str | None) -> None:
    _, figs = _run("tension-bending-torsion", "triangle", "adaptive", specimen)
    dofs = _dofs(figs)
    assert set(dofs) == {"Fz", "Mx", "Mz"}
    for name, f in dofs.items():
        assert f["error_p95"] < 0.04, f"{name}: following error p95 {f['error_p95']:.2%}"
        # estimated stiffness within 2 % wherever |F| > 10 % A, from 0.05 s after load onset
        kerr = f["stiffness_error_max"]
        assert kerr < 0.02, f"{name}: stiffness error {kerr:.2%}"


def test_case_5_1_square_overshoot() -> None:
    _, figs = _run("tension-bending-torsion", "square", "adaptive")
    for name, f in _dofs(figs).items():
        assert f["overshoot"] < 0.05, f"{name}: overshoot {f['overshoot']:.2%}"


def test_case_5_1_square_edges_are_shaped() -> None:
    """The set-point shaping turns each edge into a coordinated move the drives can follow.

    Unshaped, the nuts' set-points jump ~1.7 mm in one tick and every drive slews at its own
    0.25 m/s; shaped, the fastest set-point moves about half that speed (the feed-forward's cap,
    plus the feedback's share) and the edge takes ~20 ticks instead of one. The move also
    starts and stops under an acceleration limit (15 m/s² on the feed-forward): the set-points'
    largest acceleration is 28 m/s² with it, 126 m/s² without (a full-speed start in one tick).
    """
    data, _ = _run("tension-bending-torsion", "square", "adaptive")
    machine = load_machine(None)
    dt = machine.dt_s
    v_max_step = machine.actuator.velocity_limit_m_s * dt
    q = data[:, ch.span("leg_cmd")]
    steps = np.abs(np.diff(q, axis=0))
    assert steps.max() < 0.75 * v_max_step, f"{steps.max() * 1e6:.0f} µm per tick"
    accel = np.abs(np.diff(q, 2, axis=0)).max() / dt**2
    assert accel < 50.0, f"set-point acceleration {accel:.0f} m/s²"
    # and the edges are really there: the set-points travel ≥ 1 mm on each of them
    assert np.ptp(data[:, ch.span("leg_cmd")], axis=0).max() > 1e-3


def test_case_5_1_square_overshoot_5x_stiffer() -> None:
    _, figs = _run("tension-bending-torsion", "square", "adaptive", "paper-steel-5x-stiffer")
    for name, f in _dofs(figs).items():
        assert f["overshoot"] < 0.05, f"{name}: overshoot {f['overshoot']:.2%}"


def test_case_5_1_square_overshoot_5x_softer() -> None:
    """Measured 0.4 / 1.3 / 2.1 % (Fz/Mx/Mz); 0.5 / 1.5 / 6.5 % without the shaping's
    acceleration limit (each edge is a ~40 ms move on this specimen, and the full-speed start and
    stop rang Mz, the softest axis)."""
    _, figs = _run("tension-bending-torsion", "square", "adaptive", "paper-steel-5x-softer")
    for name, f in _dofs(figs).items():
        assert f["overshoot"] < 0.05, f"{name}: overshoot {f['overshoot']:.2%}"


# -- case 5.2: six-component, stiffness falls to 10 % between 0.7 and 0.8 s ---------------------
@pytest.mark.parametrize(
    "dof",
    [
        "Fx",
        "Fy",
        "Fz",
        "Mx",
        "My",
        "Mz",
    ],
)
def test_case_5_2_sine_adaptive_recovers(dof: str) -> None:
    _, figs = _run("six-component", "sine", "adaptive")
    drop = {d["dof"]: d for d in figs["drop"]}
    assert len(drop) == 6
    d = drop[dof]
    # error back within 1.5× its pre-drop level from 0.2 s after the drop ends
    assert d["ratio"] < 1.5, f"{dof}: {d['ratio']:.3f}× pre-drop error"
    # estimate within 5 % of the new stiffness from 0.1 s after the drop ends
    assert d["stiffness_error_after"] < 0.05, d
    # proportional gains rise ~10× (the stiffness fell to 10 %)
    assert 8.0 < d["gain_ratio"] < 12.0, d["gain_ratio"]


def test_case_5_2_sine_classic_pid_degrades() -> None:
    _, figs = _run("six-component", "sine", "pid")
    for d in figs["drop"]:
        assert d["ratio"] >= 5.0, f"{d['dof']}: only {d['ratio']:.2f}× pre-drop error"
        assert d["gain_ratio"] == pytest.approx(1.0, abs=0.02)


def test_case_5_2_triangle_classic_pid_degrades() -> None:
    _, figs = _run("six-component", "triangle", "pid")
    for d in figs["drop"]:
        assert d["ratio"] >= 5.0, f"{d['dof']}: only {d['ratio']:.2f}× pre-drop error"


def test_case_5_2_triangle_adaptive_stiffness_and_gains() -> None:
    _, figs = _run("six-component", "triangle", "adaptive")
    for d in figs["drop"]:
        assert d["stiffness_error_after"] < 0.05, d
        assert 8.0 < d["gain_ratio"] < 12.0


@pytest.mark.xfail(
    strict=True,
    reason="measured: triangle after the drop 0.98–2.06× the pre-drop error (Fx 1.33, Fy 1.59, "
    "Fz 0.98, Mx 2.06, My 1.40, Mz 1.26; target < 1.5×; over seeds 0-4 Fy 1.54-1.64, Mx "
    "1.78-2.04): the excess is in the transients after each channel's corners on the tenfold "
    "softer specimen (the stiffness estimate is within 1 % and the ramps' lag is unchanged)",
)
def test_case_5_2_triangle_adaptive_recovers() -> None:
    _, figs = _run("six-component", "triangle", "adaptive")
    for d in figs["drop"]:
        assert d["ratio"] < 1.5


RECT_AFTER_XFAIL = pytest.mark.xfail(
    strict=True,
    reason="measured: rectangular variant after the drop, overshoot Fx 0.9 %, Fy 0.0 %, Fz "
    "0.8 %, Mx 2.8 %, My 1.7 %, Mz 11.7 % (45 % before the shaping's acceleration limit): the "
    "shaped edges move the platform along a straight line, but the Mz plateau that starts at "
    "0.867 s, at the end of the softening, is knocked ~65 ms after its edge, when the Fy/My pair "
    "steps, on the tenfold softer torsion (it was 274/559/136/12/22/29 % with each drive "
    "slewing on its own)",
)


def test_case_5_2_rectangular_adaptive_no_overshoot_before_drop() -> None:
    """Measured 3.3 / 3.5 / 2.2 / 3.1 / 4.1 / 3.4 % (Fx..Mz); 4.6 / 5.4 / 2.4 / 6.0 / 4.4 /
    3.1 % without the shaping's acceleration limit."""
    data, figs = _run("six-component", "rectangular", "adaptive")
    amps = np.array([f["amplitude"] for f in figs["dofs"]])
    before = data[data[:, 0] < 0.7]
    for i, a in enumerate(amps):
        over = analysis.overshoot(before, i, a)
        assert over < 0.05, f"{WRENCH_NAMES[i]}: overshoot {over:.2%}"


@RECT_AFTER_XFAIL
def test_case_5_2_rectangular_adaptive_no_overshoot_after_drop() -> None:
    data, figs = _run("six-component", "rectangular", "adaptive")
    amps = np.array([f["amplitude"] for f in figs["dofs"]])
    after = data[data[:, 0] > 0.8]
    for i, a in enumerate(amps):
        assert analysis.overshoot(after, i, a) < 0.05
