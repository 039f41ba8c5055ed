"""Displacement and strain control per DOF (engine.modes, engine.control), through the run loop
on the simulated machine, with the default machine limits on.

Measured (1 Hz triangles, ticks after the first second):
- pure displacement control of z on the paper steel, ±0.2 mm: worst |x_d − x̂| 3.1 µm (1.6 % of
  the amplitude: the drives' lag at the corners), rms 0.6 µm; the force DOFs stay at 0 load;
- axial strain ±1 % on the AISI 4340 preset (plastic: F ±49 kN) with torsion Mz ±100 N·m sine
  in force control (ASTM E2207): strain worst 1.5 % of its amplitude, Mz worst 2 N·m (2 %).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from engine import channels as ch
from engine.build import ControllerSettings, build_machine, build_run
from engine.channels import command_units
from engine.commands import Program, Sine, Triangle
from engine.errors import ConfigError
from engine.machine_config import MachineConfig
from engine.modes import ControlModes
from engine.recorder import SampleRecorder
from engine.specimens import load_specimen
from engine.states import RunState

SPECIMENS = Path(__file__).resolve().parents[2] / "profiles" / "specimens"


def run(
    machine_config: MachineConfig, specimen: str, program: Program, *, kind: str = "adaptive"
) -> tuple[np.ndarray, str]:
    cfg = load_specimen(SPECIMENS / specimen)
    machine = build_machine("sim", machine_config, specimen=cfg, seed=0)
    rec = SampleRecorder()
    loop = build_run(
        machine,
        program,
        ControllerSettings(kind=kind),  # type: ignore[arg-type]
        recorder=rec,
        gauge_length_m=cfg.geometry.gauge_length_m,
    )
    loop.submit("start")
    summary = loop.run()
    assert summary.end_state is RunState.FINISHED, summary.end_reason
    return np.concatenate(rec.drain()), summary.end_reason


def col(rows: np.ndarray, name: str) -> np.ndarray:
    return rows[:, ch.INDEX[name]]


@pytest.mark.parametrize("kind", ["adaptive", "pid"])
def test_displacement_control_tracks_the_pose(machine_config: MachineConfig, kind: str) -> None:
    amp = 2e-4
    prog = Program(
        {"Fz": Triangle(amplitude=amp, frequency_hz=1.0)},
        duration_s=3.0,
        control={"Fz": "displacement"},
    )
    rows, reason = run(machine_config, "paper-steel.yaml", prog, kind=kind)
    assert reason == "program completed"  # no limit tripped (following error: force DOFs only)
    running = (col(rows, "t") > 1.0) & (col(rows, "t") < 3.0)
    err = col(rows, "cmd_Fz")[running] - col(rows, "disp_z")[running]
    assert np.abs(err).max() < 0.03 * amp
    assert np.sqrt(np.mean(err**2)) < 0.01 * amp
    # a real load: the pose is held against the specimen (k_z = 2e8 N/m)
    assert np.abs(col(rows, "meas_Fz")[running]).max() == pytest.approx(2e8 * amp, rel=0.05)
    for name in ("Fx", "Fy", "Mx", "My", "Mz"):  # the force DOFs are held at zero load
        limit = 50.0 if name.startswith("F") else 5.0
        assert np.abs(col(rows, f"meas_{name}")[running]).max() < limit, name


def test_axial_strain_with_torsional_force(machine_config: MachineConfig) -> None:
    """ASTM E2207-style mixed mode: axial strain control, torsional force control."""
    ea, mz = 0.01, 100.0
    prog = Program(
        {
            "Fz": Triangle(amplitude=ea, frequency_hz=1.0),
            "Mz": Sine(amplitude=mz, frequency_hz=1.0),
        },
        duration_s=3.0,
        control={"Fz": "strain"},
    )
    rows, _ = run(machine_config, "smooth-steel-4340.yaml", prog)
    length = 0.050
    running = (col(rows, "t") > 1.0) & (col(rows, "t") < 3.0)
    strain = col(rows, "disp_z")[running] / length
    assert np.abs(col(rows, "cmd_Fz")[running] - strain).max() < 0.03 * ea
    assert np.abs(col(rows, "cmd_Mz")[running] - col(rows, "meas_Mz")[running]).max() < 0.04 * mz
    # plastic: the axial force is well below the elastic E·ε·A (on the cyclic curve)
    fz = np.abs(col(rows, "meas_Fz")[running]).max()
    assert fz < 0.6 * 2.081e8 * ea * length


def test_strain_control_needs_a_gauge_length(machine_config: MachineConfig) -> None:
    prog = Program(
        {"Fz": Triangle(amplitude=0.01, frequency_hz=1.0)}, duration_s=1.0, control={"Fz": "strain"}
    )
    cfg = load_specimen(SPECIMENS / "paper-steel.yaml")
    machine = build_machine("sim", machine_config, specimen=cfg, seed=0)
    with pytest.raises(ConfigError, match="needs the specimen's gauge length"):
        build_run(machine, prog, ControllerSettings())


def test_measured_values_are_in_the_command_units() -> None:
    modes = ControlModes(("force", "force", "strain", "displacement", "force", "force"), 0.05)
    wrench = np.arange(6.0) * 100
    deformation = np.full(6, 1e-3)
    got = modes.measured(wrench, deformation)
    assert got[2] == pytest.approx(0.02) and got[3] == 1e-3
    assert got[0] == 0.0 and got[5] == 500.0
    assert modes.units() == ("N", "N", "1", "rad", "N·m", "N·m")
    assert ControlModes().measured(wrench, deformation) is wrench  # all force: no copy


def test_command_columns_units_follow_the_modes() -> None:
    units = command_units(("force", "force", "strain", "displacement", "force", "force"))
    assert units["cmd_Fz"] == "1" and units["cmd_Mx"] == "rad" and units["cmd_Fx"] == "N"
