"""Acceptance figures of the paper's two cases (issue #2), measured on the recorded samples.

Each case runs the built-in profile through the same path as ``hexatest simulate`` and asserts the
figures with the issue's thresholds. Where the present controller does not yet meet a threshold the
test is marked xfail(strict=True) with the figure measured, so the gap is visible and a fix shows.
"""

from __future__ import annotations

import itertools
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from engine import analysis
from engine import channels as ch
from engine.build import ControllerSettings, build_machine, build_run
from engine.commands import Program, Triangle
from engine.control import PidGains
from engine.machine_config import load_machine
from engine.profile import load_profile
from engine.specimens import load_specimen
from engine.units import WRENCH_NAMES
from server.outputs import run_figures
from server.simulate import simulate

pytestmark = pytest.mark.slow

PROFILES = Path(__file__).resolve().parents[2] / "profiles"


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


def test_case_5_2_triangle_adaptive_recovers() -> None:
    """Measured (seed 0) from 0.2 s after the drop: 0.98 / 1.25 / 0.94 / 1.06 / 0.91 / 0.94×
    (Fx..Mz), from 0.1 s: ≤ 1.18×; seeds 1-4 ≤ 1.20×. It was up to 2.06× (Mx) before the plant's
    Newton correction, the damped strut law of the estimator and the inertia compression of
    the feed-forward (see engine.kernels_plant.implicit_step_ws, engine.kernels_sensing.leg_lengths,
    engine.kernels_control.inertia_compression)."""
    _, figs = _run("six-component", "triangle", "adaptive")
    for d in figs["drop"]:
        assert d["ratio"] < 1.5, f"{d['dof']}: {d['ratio']:.3f}× pre-drop error"


def test_case_5_2_rectangular_adaptive_no_overshoot_before_drop() -> None:
    """Measured 3.0 / 1.9 / 2.6 / 2.8 / 3.3 / 3.6 % (Fx..Mz); 4.6 / 5.4 / 2.4 / 6.0 / 4.4 /
    3.1 % without the shaping's acceleration limit."""
    data, figs = _run("six-component", "rectangular", "adaptive")
    amps = np.array([f["amplitude"] for f in figs["dofs"]])
    for i, a in enumerate(amps):
        over = analysis.overshoot(data, i, a, window=analysis.BEFORE_DROP)
        assert over < 0.05, f"{WRENCH_NAMES[i]}: overshoot {over:.2%}"


def test_case_5_2_rectangular_adaptive_no_overshoot_after_drop() -> None:
    """The plateaus whose edge is at the drop's end (0.8 s) or later. Measured 0.9 / 0.0 / 0.7 /
    1.9 / 0.3 / 1.7 % (Fx..Mz; 0.6 / 0.0 / 0.5 / 1.9 / 0.3 / 1.6 % from 0.801 s, before the
    window took the edges at 0.8 s, engine.analysis.AFTER_DROP; 0.8 / 1.0 / 1.5 / 1.6 / 0.6 /
    1.8 % while shaped moves rested the feedback). The measured
    Mz was 11.7 % when the strut law ignored the legs' damper: at the end of each ~65 ms shaped
    move on the tenfold softer torsion the nuts decelerate hard, and the damper's force put
    0.4 µm into the estimated leg lengths, which eq. (4) differenced twice (the true Mz
    overshot 0.5 %)."""
    data, figs = _run("six-component", "rectangular", "adaptive")
    amps = np.array([f["amplitude"] for f in figs["dofs"]])
    for i, a in enumerate(amps):
        over = analysis.overshoot(data, i, a, window=analysis.AFTER_DROP)
        assert over < 0.05, f"{WRENCH_NAMES[i]}: overshoot {over:.2%}"


def _true_overshoots(data: np.ndarray, amps: np.ndarray) -> np.ndarray:
    """Largest overshoot of the simulator's true wrench over every plateau of the run, /A
    (the specimen sees it, whatever eq. (4) says)."""
    true_as_meas = data.copy()
    true_as_meas[:, ch.span("meas")] = data[:, ch.span("true")]
    return np.array([analysis.overshoot(true_as_meas, i, a) for i, a in enumerate(amps)])


@pytest.mark.parametrize("specimen", [None, "paper-softening-5x-stiffer"])
def test_case_5_2_rectangular_set_point_does_not_chatter(specimen: str | None) -> None:
    """The legs' set-point has no tick-to-tick alternation: |Δ²q| below 0.5 mm (two ticks of
    the shaped speed cap; measured 0.22 mm nominal, 0.05 mm on the 5× stiffer). With the
    slewing rest on shaped moves the nominal's alternated by 2.2 mm at 0.86 s: the nuts' lag
    on a shaped move sat at the rest's threshold, which switched the P action on and off."""
    data, _ = _run("six-component", "rectangular", "adaptive", specimen)
    q = data[data[:, 0] < 2.0][:, ch.span("leg_cmd")]
    worst = float(np.abs(np.diff(q, 2, axis=0)).max())
    assert worst < 0.5e-3, f"|Δ²q| {worst * 1e3:.2f} mm"


@pytest.mark.parametrize("variant", ["rectangular", "sine", "triangle"])
def test_case_5_2_set_point_never_outruns_the_drives(variant: str) -> None:
    """No leg's set-point moves more than the drives' velocity limit in a tick (the coherent
    rate limit, engine.kernels_control.rate_limit). Without it the softening's end asked for
    285 / 363 / 386 µm a tick (rectangular / sine / triangle, 250 µm the drives' limit): each
    drive then slews on its own and the platform's path detours."""
    data, _ = _run("six-component", variant, "adaptive")
    machine = load_machine()
    cap = machine.actuator.velocity_limit_m_s * machine.dt_s
    q = data[data[:, 0] < 2.0][:, ch.span("leg_cmd")]
    worst = float(np.abs(np.diff(q, axis=0)).max())
    assert worst <= cap * (1 + 1e-9), f"{worst * 1e6:.0f} µm in a tick, the drives {cap * 1e6:.0f}"


@pytest.mark.parametrize("specimen", [None, "paper-softening-5x-stiffer"])
def test_case_5_2_rectangular_adaptive_no_true_overshoot_on_any_plateau(
    specimen: str | None,
) -> None:
    """The issue's "< 5 % before and after the drop", as the specimen sees it: every plateau,
    the ones that straddle the softening's end included. Measured 2.9 / 3.0 / 2.6 / 2.3 / 3.2 /
    2.6 % (Fx..Mz) nominal, 2.5 / 2.5 / 2.0 / 3.7 / 2.5 / 2.8 % on the 5× stiffer specimen.
    Before the retune transfer (engine.kernels_target.retune_transfer) the estimate catching up
    with the ramp (~12 ms behind it, 2× the true stiffness at 0.8 s) added its deflection to
    the integral's: 2.9 / 4.7 / 4.3 / 2.3 / 6.1 / 4.2 % and 7.6 / 5.1 / 7.2 / 15.0 / 9.0 /
    7.9 % (Mx's plateau from 0.8 s), the worst at 0.82-0.83 s. Before shaped moves stopped
    resting the feedback (engine.kernels_control, the slewing rest) nominal Fx reached 176 % (a
    13.8 kN spike at 0.87 s), Fy 40 %, My 27 %, Fz 23 %, Mz 26 %; before the shaped feed-forward
    was held to its step while the compliance moves (engine.kernels_shaping.clamp_to_step), My
    8.6 %."""
    data, figs = _run("six-component", "rectangular", "adaptive", specimen)
    amps = np.array([f["amplitude"] for f in figs["dofs"]])
    over = _true_overshoots(data, amps)
    assert np.all(over < 0.05), dict(zip(WRENCH_NAMES, np.round(over * 100, 1), strict=True))


def test_case_5_2_rectangular_adaptive_settles() -> None:
    """No sustained oscillation after the drop: every plateau has settled before the next edge.

    Measured (mean |e|/A over a plateau's last 20 ms, after 0.8 s): ≤ 0.8 % on Fx, 1.8 % Fy,
    0.1 % Fz, 0.7 % Mx, 1.7 % My, 0.5 % Mz; a ringing step would end its plateau with the
    ringing's amplitude instead.
    """
    data, figs = _run("six-component", "rectangular", "adaptive")
    amps = np.array([f["amplitude"] for f in figs["dofs"]])
    t = data[:, 0]
    for i, a in enumerate(amps):
        cmd = data[:, ch.span("cmd")][:, i]
        meas = data[:, ch.span("meas")][:, i]
        edges = np.flatnonzero(np.abs(np.diff(cmd)) > 0.5 * a) + 1
        ends = [(t[e0], e1) for e0, e1 in itertools.pairwise(edges) if t[e0] > 0.8]
        assert len(ends) >= 4, WRENCH_NAMES[i]
        for start, end in ends:
            err = float(np.mean(np.abs(meas[end - 20 : end] - cmd[end - 20 : end]))) / a
            assert err < 0.025, f"{WRENCH_NAMES[i]} plateau from {start:.3f} s ends {err:.2%} off"


@pytest.mark.parametrize("variant", ["sine", "triangle"])
def test_case_5_2_holds_on_a_5x_stiffer_specimen(variant: str) -> None:
    """The same controller, untuned, on a specimen five times the paper's falling to 10 %:
    measured 1.01-1.03× (sine) and 0.89-1.06× (triangle), stiffness ≤ 2.6 % from 0.1 s after
    the drop, gains ×9.7. (On a 5× *softer* one the paper's load levels leave the machine's
    workspace after the drop, 0.25 rad: see the README's known gaps.)"""
    _, figs = _run("six-component", variant, "adaptive", "paper-softening-5x-stiffer")
    for d in figs["drop"]:
        assert d["ratio"] < 1.5, f"{d['dof']}: {d['ratio']:.3f}× pre-drop error"
        assert d["stiffness_error_after"] < 0.05, d
        assert 8.0 < d["gain_ratio"] < 12.0, d["gain_ratio"]


def test_case_5_2_rectangular_holds_on_a_5x_stiffer_specimen() -> None:
    """Measured before the drop ≤ 3.7 %, after ≤ 4.1 % (Mx's plateau from 0.8 s; 7.6 / 5.1 /
    7.2 / 15.0 / 9.0 / 7.9 % true on that and the plateaus that straddle the softening before
    the retune transfer)."""
    data, figs = _run("six-component", "rectangular", "adaptive", "paper-softening-5x-stiffer")
    amps = np.array([f["amplitude"] for f in figs["dofs"]])
    for window in (analysis.BEFORE_DROP, analysis.AFTER_DROP):
        for i, a in enumerate(amps):
            over = analysis.overshoot(data, i, a, window=window)
            assert over < 0.05, f"{WRENCH_NAMES[i]}: overshoot {over:.2%}"


# -- what the inertia compression does ------------------------------------------------------------
def _mx_fy_run(inertia_feedforward: bool) -> list[analysis.DropFigures]:
    """Mx and Fy triangles of case 5.2 alone (phases 180° and 60°), softening specimen: the
    cross-coupling the legs' compliance makes under the platform's inertia, isolated."""
    profile = load_profile(PROFILES / "six-component.yaml")
    specimen = load_specimen(PROFILES / "specimens" / "paper-softening.yaml")
    program = Program(
        {
            "Fy": Triangle(amplitude=5000.0, frequency_hz=2.5, phase_deg=60.0),
            "Mx": Triangle(amplitude=100.0, frequency_hz=2.5, phase_deg=180.0),
        },
        duration_s=profile.duration_s,
    )
    sim = build_machine("sim", load_machine(None), specimen=specimen, seed=0)
    gains = PidGains(inertia_feedforward=inertia_feedforward)
    loop = build_run(sim, program, ControllerSettings(kind="adaptive", gains=gains))
    loop.submit("start")
    assert loop.run().end_reason == "program completed"
    data = np.concatenate(loop.recorder.drain())
    amplitudes = np.zeros(6)
    amplitudes[[1, 3]] = 5000.0, 100.0
    # against the true wrench: the coupling is physical, not an estimation error
    truth = data.copy()
    truth[:, ch.span("meas")] = data[:, ch.span("true")]
    return analysis.drop_figures(truth, amplitudes, 0.7, 0.8)


def test_inertia_compression_removes_the_mx_to_fy_coupling() -> None:
    """Measured (true wrench, after the drop vs before): Fy 1.09× with the inertia
    compression, 1.67× without; Mx 1.04× and 1.02×. At each Mx corner the platform's
    ~300 rad/s² loads the legs by ~1 kN, and their compression moves the platform sideways
    through the legs' coupled task-space compliance."""
    with_ff = {d.dof: d.ratio for d in _mx_fy_run(True)}
    without = {d.dof: d.ratio for d in _mx_fy_run(False)}
    assert without["Fy"] > 1.4, without
    assert with_ff["Fy"] < 1.25, with_ff
    assert with_ff["Mx"] < 1.2, with_ff
