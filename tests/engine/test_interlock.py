"""The run state machine under random operator commands and injected trips (hypothesis):
after any trip, no new command until reset."""

from __future__ import annotations

import numpy as np
from hypothesis import settings
from hypothesis import strategies as st
from hypothesis.stateful import RuleBasedStateMachine, initialize, invariant, rule
from numpy.typing import NDArray

from engine.commands import Program, Sine
from engine.events import OPERATOR_COMMANDS
from engine.limits import (
    MachineLimits,
    RunLimits,
)
from engine.machine_config import MachineConfig
from engine.specimens import SpecimenConfig
from engine.states import LATCHED, RunState
from tests.engine.limits_harness import S, _six, make

Array = NDArray[np.float64]

# -- the run state machine under random commands and injected trips --------------------------
LONG = Program({"Fz": Sine(amplitude=10e3, frequency_hz=2.5)}, duration_s=30.0)
MOVING = frozenset({S.ARMED, S.RUNNING, S.PAUSED, S.STOPPING})


class Interlock(RuleBasedStateMachine):
    """Operator commands, injected trips (a leg-force spike with a drawn action, NaN readings)
    and ticks, in random order, against the real loop on the simulator. Invariant: after any
    trip no new command is written until a reset — in HELD/CLEARED every write is the frozen
    set-point, UNLOADING only unloads, a terminal state writes nothing, program time stands."""

    @initialize(
        action=st.sampled_from(["hold", "stop", "disable"]),
        nan_action=st.sampled_from(["hold", "stop"]),
    )
    def build(self, action: str, nan_action: str) -> None:
        machine_config = _MACHINE[0]
        off = {"enabled": False}
        watchdog = {"deadlines": off, "stale": off, "non_finite": {"action": nan_action}}
        lim = MachineLimits.model_validate({"watchdog": watchdog})
        limits = RunLimits.model_validate(
            {"leg_force": {"enabled": True, "abs": _six(0, 25e3), "action": action}}
        )
        self.loop, self.spy, self.probe = make(
            machine_config, _SPECIMEN[0], LONG, machine_limits=lim, limits=limits, start=False
        )
        self.loop.begin()
        self.tick = 0
        self.frozen: Array | None = None  # the set-point frozen by the last latching trip
        self.reset_since_trip = True

    @rule(command=st.sampled_from(sorted(OPERATOR_COMMANDS | {"jump"})))
    def operator(self, command: str) -> None:
        self.loop.submit(command)

    @rule()
    def spike(self) -> None:
        self.spy.spike_n = 40e3  # leg 1 reads 40 kN for one tick

    @rule()
    def nan(self) -> None:
        self.spy.nan = True

    @rule(n=st.integers(1, 15))
    def ticks(self, n: int) -> None:
        for _ in range(n):
            if self.loop.state not in LIVE_STATES:
                return
            self._one_tick()

    def _one_tick(self) -> None:
        loop, spy = self.loop, self.spy
        n_writes, t_prog = len(spy.writes), loop.program_time_s
        last = spy.writes[-1][1] if spy.writes else None
        before = loop.state
        loop.step(self.tick)
        self.tick += 1
        spy.spike_n, spy.nan = 0.0, False
        after, new = loop.state, spy.writes[n_writes:]
        reset_in_tick = False
        for _, e in self.probe.events:
            if e.kind == "rejected":
                assert e.data["command"] != "stop", "stop was refused"
            # a reset and a resume or stop queued together are handled in one tick: the state
            # passes through CLEARED within it (HELD → CLEARED → RUNNING), which is allowed
            if e.kind == "state" and e.data.get("event") == "reset":
                reset_in_tick = True
        self.probe.events.clear()
        if after in LATCHED and before not in LATCHED:
            # a trip on the very first tick: the frozen set-point is the one that tick wrote
            # (hold), or there is none (disable writes nothing)
            self.frozen = last if last is not None else (spy.writes[-1][1] if spy.writes else None)
            self.reset_since_trip = False
        if (before is S.HELD and after is S.CLEARED) or reset_in_tick:  # only a reset does this
            self.reset_since_trip = True
        if not self.reset_since_trip or after is S.CLEARED:
            assert loop.program_time_s == t_prog, "the program advanced after a trip"
        if after in (S.HELD, S.CLEARED) or (after is S.UNLOADING and before is not S.UNLOADING):
            assert self.frozen is not None
            for _, pos, vel in new:
                np.testing.assert_array_equal(pos, self.frozen)
                np.testing.assert_array_equal(vel, 0.0)
        if after is S.TRIPPED and before is not S.UNLOADING:
            assert new == [] and not spy.inner.plant.actuators.enabled
        if not self.reset_since_trip:
            assert after not in MOVING - {S.ARMED}, f"{before} → {after} before a reset"

    @invariant()
    def terminal_writes_nothing(self) -> None:
        if hasattr(self, "loop") and self.loop.state in TERMINAL_STATES:
            n = len(self.spy.writes)
            self.loop.step(self.tick)
            assert len(self.spy.writes) == n


_MACHINE: list[MachineConfig] = []
_SPECIMEN: list[SpecimenConfig] = []
LIVE_STATES = frozenset(RunState) - {S.IDLE, S.FINISHED, S.ABORTED, S.FAULT, S.TRIPPED}
TERMINAL_STATES = frozenset({S.FINISHED, S.ABORTED, S.FAULT, S.TRIPPED})

Interlock.TestCase.settings = settings(max_examples=40, stateful_step_count=30, deadline=None)


def test_interlock_state_machine(
    machine_config: MachineConfig, paper_steel: SpecimenConfig
) -> None:
    _MACHINE[:], _SPECIMEN[:] = [machine_config], [paper_steel]
    Interlock.TestCase("runTest").runTest()
