"""Closed-loop smoke test: the AISI 4340 fatigue specimen under the existing adaptive force
controller (engine.build + RunLoop, as tests/engine/test_runloop.py does).

Fz = ±62 kN at 10 Hz (σ_a ≈ 1.23 GPa nominal; Basquin ≈ 100 cycles, but the plain loop
delivers ~53/−58 kN, and the life is 200–300 cycles: the closed loop on this strongly
nonlinear specimen is sensitive, a 4e-5 change of the area moved fracture from 199 to 300
cycles). The per-cycle secant stiffness from :class:`engine.cycles.CycleCounter` is noisy
while the adaptive loop settles (±30 % cycle to cycle in the first ~100 cycles, up to ±15 %
later, so the drop criterion here is 30 %, not the 10 % a lab would use), stays level
for most of the life, then falls; the specimen breaks; the force-control end-of-test criterion
sees the drop; the loop ends without a fault: the break lets the platform run away under force
control (as in any force-controlled break without a switch to displacement control) until the
stroke clamp holds it or the machine's 40 mm displacement limit stops it; which one depends on
the noise (with the tare from one reading it stopped 0.4 mm short of the limit, with the 0.1 s
tare it crosses it by 0.06 mm).
"""

from __future__ import annotations

import numpy as np

from engine import channels as ch
from engine.build import ControllerSettings, build_machine, build_run
from engine.commands import Program, Sine
from engine.cycles import CycleCounter
from engine.fatigue import EndCriteria, EndOfTest, FatigueSpecimen
from engine.machine import SimMachine
from engine.machine_config import MachineConfig
from engine.specimens import load_specimen
from engine.states import RunState

from .conftest import PROFILES

AMPLITUDE_N = 62e3
FREQUENCY_HZ = 10.0
DURATION_S = 45.0


def test_fatigue_specimen_softens_and_breaks_under_force_control(
    machine_config: MachineConfig,
) -> None:
    cfg = load_specimen(PROFILES / "specimens" / "smooth-steel-4340.yaml")
    machine = build_machine("sim", machine_config, specimen=cfg, seed=0)
    assert isinstance(machine, SimMachine)
    spec = machine.plant.specimen
    assert isinstance(spec, FatigueSpecimen)
    program = Program(
        {"Fz": Sine(amplitude=AMPLITUDE_N, frequency_hz=FREQUENCY_HZ)}, duration_s=DURATION_S
    )
    loop = build_run(machine, program, ControllerSettings(kind="adaptive"))
    loop.submit("start")
    summary = loop.run()

    assert spec.broken
    assert summary.end_state in (RunState.FINISHED, RunState.TRIPPED), summary.end_reason
    if summary.end_state is RunState.TRIPPED:
        assert summary.end_reason.startswith("limit machine.displacement on z"), summary.end_reason
    assert spec.fracture_time_s is not None
    load_cycles = spec.fracture_time_s * FREQUENCY_HZ
    assert 100 < load_cycles < 440  # a few hundred cycles, before the program ends

    rows = np.concatenate(loop.recorder.drain())
    records = [r for r in CycleCounter(program).feed(rows) if r.channel == "Fz"]
    k = np.array([r.stiffness or 0.0 for r in records])
    n_break = int(load_cycles)
    medians = [float(np.median(k[i : i + 10])) for i in range(20, n_break - 15, 10)]
    stable = float(np.median(medians))
    assert max(abs(m / stable - 1) for m in medians) < 0.15  # level for most of the life
    # then it softens: the last four cycles read below every 10-cycle window of the life and
    # 10 % below its level (measured 0.87 of it, the windows ≥ 0.93; seeds 1-3 0.66-0.76, the
    # windows ≥ 0.90. It read 0.63 before session 10 held a shaped tick's feed-forward to its
    # step, engine.kernels_shaping.clamp_to_step: near the break the estimate hits its bounds
    # every cycle and the shaping acts; the end of this strongly nonlinear run moves with it)
    last = float(np.median(k[n_break - 4 : n_break]))
    assert last < min(medians), (last / stable, min(medians) / stable)
    assert last < 0.9 * stable, last / stable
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
