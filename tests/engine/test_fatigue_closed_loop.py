"""Closed-loop smoke test: the AISI 4340 fatigue specimen under force control (engine.build +
RunLoop, as tests/engine/test_runloop.py does).

Fz = ±62 kN at 5 Hz, fully reversed (σ_a ≈ 1.23 GPa nominal, Basquin ≈ 100 cycles; the
strain-life model with the plastic loops gives ~75), with the fixed-gain PID and peak/valley
compensation, as profiles/hcf.yaml prescribes for this bar. The plain PID delivers ~0.65 of the
command on these plastic loops (secant stiffness ~0.4 of the elastic one), so the compensator's
amplitude factor settles near 1.6, above its default 1.5 clamp: the test allows 2.0. At 10 Hz
even 2.0 is not enough (the loop's lag grows with the plasticity it causes).

Measured (seed 0): the peaks within 0.2 % of ±62 kN from cycle 26; fracture after 73.5 cycles
with one plant substep, 75.0 on the resolved plant (8 substeps, linear set-points); the 10-cycle
secant-stiffness medians within 0.7 % / 1.2 % of their level; the last four cycles at 0.76 /
0.89 of it; the stiffness-drop criterion at cycle 72 / 74. The break lets the platform run away
under force control (as in any force-controlled break without a switch to displacement
control) until the machine's 40 mm displacement limit stops it.

The adaptive controller runs it too, with its adaptation 'unloading' (the chord stiffness of each
elastic unloading branch, engine.stiffness.unloading): fracture after 73.5 cycles, peaks within
0.7 % of ±62 kN from cycle 20 (0.2 % from cycle 29), the estimate 2.13-2.17e8 N/m through the
life and 1.94e8 in the last cycles before the break. With the RLS adaptation (the paper's) it
does not hold a sine on this bar (``test_the_adaptive_loop_holds_a_sine_on_the_plastic_bar``, a
strict xfail).
"""

from __future__ import annotations

import numpy as np
import pytest

from engine import channels as ch
from engine.build import ControllerSettings, EstimatorSettings, build_machine, build_run
from engine.commands import Program, Sine
from engine.cycles import CycleCounter
from engine.fatigue import EndCriteria, EndOfTest, FatigueSpecimen
from engine.fatigue.compensation import CompensationSettings, PeakValleyCompensation
from engine.machine import SimMachine
from engine.machine_config import MachineConfig
from engine.specimens import load_specimen
from engine.states import RunState

from .conftest import PROFILES

AMPLITUDE_N = 62e3
FREQUENCY_HZ = 5.0
DURATION_S = 30.0  # 150 cycles: twice the life


UNLOADING = ControllerSettings(kind="adaptive", estimator=EstimatorSettings(adaptation="unloading"))


@pytest.mark.parametrize(
    "controller", [ControllerSettings(kind="pid"), UNLOADING], ids=["pid", "adaptive-unloading"]
)
def test_fatigue_specimen_softens_and_breaks_under_force_control(
    machine_config: MachineConfig, controller: ControllerSettings
) -> None:
    cfg = load_specimen(PROFILES / "specimens" / "smooth-steel-4340.yaml")
    machine = build_machine("sim", machine_config, specimen=cfg, seed=0)
    assert isinstance(machine, SimMachine)
    spec = machine.plant.specimen
    assert isinstance(spec, FatigueSpecimen)
    program = Program(
        {"Fz": Sine(amplitude=AMPLITUDE_N, frequency_hz=FREQUENCY_HZ)}, duration_s=DURATION_S
    )
    settings = CompensationSettings(max_amplitude_factor=2.0)
    comp = PeakValleyCompensation(program, {"Fz": [0]}, settings)
    loop = build_run(machine, program, controller, compensation=comp)
    loop.submit("start")
    summary = loop.run()

    assert spec.broken
    assert summary.end_state in (RunState.FINISHED, RunState.TRIPPED), summary.end_reason
    if summary.end_state is RunState.TRIPPED:
        assert summary.end_reason.startswith("limit machine.displacement on z"), summary.end_reason
    assert spec.fracture_time_s is not None
    load_cycles = spec.fracture_time_s * FREQUENCY_HZ
    assert 50 < load_cycles < 110

    rows = np.concatenate(loop.recorder.drain())
    records = [r for r in CycleCounter(program).feed(rows) if r.channel == "Fz"]
    k = np.array([r.stiffness or 0.0 for r in records])
    n_break = int(load_cycles)
    on_target = records[20 : n_break - 10]
    assert max(abs(r.peak / AMPLITUDE_N - 1) for r in on_target) < 0.01  # compensated
    assert max(abs(r.valley / AMPLITUDE_N + 1) for r in on_target) < 0.01
    medians = [float(np.median(k[i : i + 10])) for i in range(20, n_break - 15, 10)]
    stable = float(np.median(medians))
    assert max(abs(m / stable - 1) for m in medians) < 0.03  # level: measured 0.7 % / 1.2 %
    # then it softens (from D = 0.9): the last four cycles read below every 10-cycle window of
    # the life and 5 % below its level (measured 0.76 and 0.89 of it, the windows ≥ 0.99)
    last = float(np.median(k[n_break - 4 : n_break]))
    assert last < min(medians), (last / stable, min(medians) / stable)
    assert last < 0.95 * stable, last / stable
    assert abs(rows[-200:, ch.span("meas").start + 2]).max() < 0.02 * AMPLITUDE_N  # broken

    criteria = EndCriteria(
        control="force",
        stiffness_drop=0.30,
        displacement_growth=1.0,
        stable_window=10,
        stable_tolerance=0.05,
        stable_by_cycle=120,
    )
    end = EndOfTest(criteria)
    reason = next(r for rec in records if (r := end.update_record(rec)) is not None)
    assert reason.kind in ("stiffness-drop", "displacement-growth")
    # the drop criterion ends the test in the last cycles before fracture
    assert load_cycles - 30 < reason.cycle <= load_cycles + 1


def _sine_on_the_bar(
    machine_config: MachineConfig, controller: ControllerSettings, frequency_hz: float
) -> tuple[float, np.ndarray]:
    """±62 kN on the 4340 bar for 4 s: the residual of the measured Fz after a least-squares
    fit of mean + sine (RMS, a fraction of the amplitude) from 1 s on, and the recorded z
    stiffness estimate there."""
    cfg = load_specimen(PROFILES / "specimens" / "smooth-steel-4340.yaml")
    machine = build_machine("sim", machine_config, specimen=cfg, seed=0)
    program = Program(
        {"Fz": Sine(amplitude=AMPLITUDE_N, frequency_hz=frequency_hz)}, duration_s=4.0
    )
    loop = build_run(machine, program, controller)
    loop.submit("start")
    loop.run()
    rows = np.concatenate(loop.recorder.drain())
    t, fz = rows[:, 0], rows[:, ch.span("meas").start + 2]
    m = (t >= 1.0) & (t < 3.95)  # past the first loading, before the unload
    w = 2 * np.pi * frequency_hz
    basis = np.column_stack([np.ones(m.sum()), np.sin(w * t[m]), np.cos(w * t[m])])
    coef, *_ = np.linalg.lstsq(basis, fz[m], rcond=None)
    residual = fz[m] - basis @ coef
    return float(residual.std() / AMPLITUDE_N), rows[m, ch.span("kest").start + 2]


@pytest.mark.xfail(
    strict=True,
    reason="issue #2: the adaptive loop with the RLS adaptation chatters on a plastic specimen "
    "(its adaptation 'unloading' holds it: the test below)",
)
def test_the_adaptive_loop_holds_a_sine_on_the_plastic_bar(machine_config: MachineConfig) -> None:
    """The adaptive controller (the RLS adaptation, the paper's) on the 4340 bar at ±62 kN,
    5 Hz: the measured Fz should be a sine (residual under 10 % of the amplitude). The fixed-gain
    PID's is 6.1 % (one substep and the resolved plant). The adaptive loop's is 43 % / 37 %,
    peaks of the residual 1.07 / 0.95 of the amplitude: the RLS estimate of this bar's tangent
    swings between its bounds at every reversal (elastic unloading after a plastic branch ~20×
    softer), and the feed-forward δ = K̂⁻¹ F_d with it."""
    residual, _ = _sine_on_the_bar(machine_config, ControllerSettings(kind="adaptive"), 5.0)
    assert residual < 0.10, residual


@pytest.mark.parametrize("frequency_hz", [5.0, 20.0])
def test_the_adaptive_loop_with_unloading_adaptation_holds_a_sine_on_the_plastic_bar(
    machine_config: MachineConfig, frequency_hz: float
) -> None:
    """The same with the adaptation 'unloading' (engine.stiffness.unloading): the law follows
    the chord stiffness of each elastic unloading branch, once per half cycle, and holds the
    sine as the PID does. Measured: residual 6.1 % at 5 Hz and 5.3 % at 20 Hz (the PID's 6.1 %
    and 5.9 %); the estimate 2.110e8 / 2.198e8 N/m, steady to 0.1 %, against the bar's elastic
    2.081e8 (the chord over a quarter of the range, from the estimator's F̂_e and δ)."""
    residual, k = _sine_on_the_bar(machine_config, UNLOADING, frequency_hz)
    assert residual < 0.08, residual
    assert abs(np.median(k) / 2.081e8 - 1) < 0.08, np.median(k)
    assert k.max() / k.min() < 1.01  # steady: no swing at the reversals
