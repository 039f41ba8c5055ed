"""The limits tests' harness: a machine that logs every write, a probe of the loop's events
and a scripted operator, and the loop built around them."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from engine import channels as ch
from engine.build import ControllerSettings, build_machine, build_run
from engine.commands import Program, Ramp
from engine.estimator import MachineState
from engine.events import Event
from engine.limits import (
    MACHINE_OFF,
    MachineLimits,
    RunLimits,
)
from engine.machine import LegCommand, Reading, SimMachine
from engine.machine_config import MachineConfig
from engine.runloop import RunLoop
from engine.specimens import SpecimenConfig
from engine.states import RunState

Array = NDArray[np.float64]
S = RunState
_DISP = ch.span("disp")
HALF_STROKE = 0.06


# -- a machine and a loop that log what happens, tick by tick ---------------------------------
class SpyMachine:
    """A SimMachine wrapper logging every write with the loop's state at that moment; it can
    corrupt readings (NaN, a leg-force spike, a frozen timestamp) from a chosen read on."""

    kind = "sim"

    def __init__(self, inner: SimMachine) -> None:
        self.inner, self.config = inner, inner.config
        self.loop: RunLoop | None = None
        self.writes: list[tuple[RunState, Array, Array]] = []
        self.disables = 0
        self.nan = False
        self.spike_n = 0.0
        self.stale: Reading | None = None
        self.freeze_t = False

    def read(self) -> Reading:
        r = self.inner.read()
        if self.freeze_t:
            self.stale = self.stale or r
            return self.stale
        force = r.leg_force_n
        if self.nan:
            force = force.copy()
            force[4] = np.nan
        elif self.spike_n:
            force = force + np.array([self.spike_n, 0, 0, 0, 0, 0])
        return Reading(r.t, force, r.nut_position_m, r.nut_velocity_m_s, r.enabled)

    def write(self, command: LegCommand) -> None:
        state = self.loop.state if self.loop is not None else S.IDLE
        if state is not S.IDLE:  # not the tare's holds before the first tick: one per tick
            self.writes.append((state, command.position_m.copy(), command.velocity_m_s.copy()))
        self.inner.write(command)

    def enable(self) -> None:
        self.inner.enable()

    def disable(self) -> None:
        self.disables += 1
        self.inner.disable()

    def close(self) -> None:
        self.inner.close()

    def start_test_clock(self) -> None:
        self.inner.start_test_clock()

    def truth(self) -> Any:
        return self.inner.truth()


@dataclass
class Probe:
    """What each tick measured and commanded (from the estimator and controller calls)."""

    states: list[MachineState] = field(default_factory=list)  # one per tick (tare excluded)
    commands: list[Array] = field(default_factory=list)  # wrench commanded, one per tick
    events: list[tuple[int, Event]] = field(default_factory=list)
    run_states: list[RunState] = field(default_factory=list)


def attach(loop: RunLoop, script: dict[int, str] | None = None) -> Probe:
    probe = Probe()
    est_update, ctl_update = loop.estimator.update, loop.controller.update
    first = [True]

    def update(reading: Reading) -> MachineState:
        ms = est_update(reading)
        if first[0]:
            first[0] = False  # the begin() estimate after the tare
        else:
            probe.states.append(ms)
            probe.commands.append(loop._wrench_cmd.copy())  # the command this state answers
        return ms

    def control(wrench: Array, ms: MachineState) -> Any:
        assert np.all(np.isfinite(wrench)), "a command computed from a non-finite value"
        assert np.all(np.isfinite(ms.wrench)) and np.all(np.isfinite(ms.nut_position_m))
        return ctl_update(wrench, ms)

    def on_tick(tick: int, state: RunState) -> None:
        probe.run_states.append(state)
        while not loop.events.empty():
            probe.events.append((tick, loop.events.get()))
        for cmd in (script or {}).get(tick, "").split():
            if cmd.startswith("spike="):  # a disturbance on load cell 1 from the next read on
                loop.machine.spike_n = float(cmd[6:])  # type: ignore[attr-defined]
            else:
                loop.submit(cmd)

    loop.estimator.update = update  # type: ignore[method-assign]
    loop.controller.update = control  # type: ignore[method-assign]
    loop.on_tick = on_tick
    return probe


def make(
    machine_config: MachineConfig,
    specimen: SpecimenConfig,
    program: Program,
    *,
    machine_limits: MachineLimits = MACHINE_OFF,
    limits: RunLimits | None = None,
    script: dict[int, str] | None = None,
    start: bool = True,
) -> tuple[RunLoop, SpyMachine, Probe]:
    inner = build_machine("sim", machine_config, specimen=specimen, seed=0)
    assert isinstance(inner, SimMachine)
    spy = SpyMachine(inner)
    loop = build_run(
        spy,  # type: ignore[arg-type]
        program,
        ControllerSettings(kind="adaptive"),
        machine_limits=machine_limits,
        limits=limits,
    )
    spy.loop = loop
    probe = attach(loop, script)
    if start:
        loop.submit("start")
    return loop, spy, probe


def limit_events(probe: Probe) -> list[tuple[int, Event]]:
    return [(k, e) for k, e in probe.events if e.kind == "limit"]


FZ_RAMP = Program(
    {"Fz": [Ramp(to=20e3, duration_s=0.2), Ramp(to=20e3, duration_s=0.2)]}, duration_s=0.4
)


def _six(i: int, v: float) -> list[float | None]:
    """A six-wide threshold list with ``v`` on DOF ``i`` only."""
    out: list[float | None] = [None] * 6
    out[i] = v
    return out
