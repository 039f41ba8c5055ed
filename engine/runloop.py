"""The run loop: read → estimate → control → limit → write, at the control rate, in a worker thread.

Crossing the thread boundary happens in three named places only: operator commands come in through
``commands`` (a queue polled without blocking once per tick), sample blocks go out through the
recorder's bounded queue, events through ``events``. Any exception inside the loop moves the run
to FAULT and disables the drives before the thread ends.
"""

from __future__ import annotations

import itertools
import queue
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from . import channels as ch
from .commands import Program
from .control import ControlOutput, ForceController
from .errors import EngineError
from .estimator import MachineState, StateEstimator
from .machine import Machine, TruthSource
from .observer import StiffnessObserver
from .pacing import Pacer, SimulatedTime
from .plant import PlantTruth
from .recorder import SampleRecorder
from .states import LIVE, STATE_CODES, RunState, next_state

Array = NDArray[np.float64]

_CMD, _MEAS, _DISP = ch.span("cmd"), ch.span("meas"), ch.span("disp")
_KEST, _KTRUE, _KP = ch.span("kest"), ch.span("ktrue"), ch.span("kp")
_LF, _LL, _FD, _LC = ch.span("leg_force"), ch.span("leg_length"), ch.span("fd"), ch.span("leg_cmd")
_TRUE, _TDISP = ch.span("true"), ch.span("true_disp")
_STATE = ch.INDEX["state"]
# The six-wide groups of a row in the order _record fills them. When they tile the row between
# t and state, as they do, one concatenate writes them all (~12 slice assignments saved).
_GROUPS = (_CMD, _MEAS, _DISP, _KEST, _KTRUE, _KP, _LF, _LL, _FD, _LC, _TRUE, _TDISP)
_BODY = slice(_GROUPS[0].start, _GROUPS[-1].stop)
_CONTIGUOUS = all(a.stop == b.start for a, b in itertools.pairwise(_GROUPS))
_NAN6 = np.full(6, np.nan)
_NAN6.setflags(write=False)
_RECORDED = frozenset({RunState.RUNNING, RunState.PAUSED, RunState.STOPPING})
# What an operator may ask for; 'complete', 'unloaded' and 'fault' belong to the loop itself.
OPERATOR_COMMANDS = frozenset({"start", "pause", "resume", "stop", "abort", "reset"})


@dataclass(frozen=True, slots=True)
class Event:
    """Something the operator or the record must know: a state change, a fault, a trip."""

    t: float
    kind: str
    message: str
    data: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True, slots=True)
class RunSummary:
    end_state: RunState
    end_reason: str
    ticks: int
    rows: int
    dropped_blocks: int
    missed_deadlines: int
    duration_s: float


class RunLoop:
    """One test run on one machine.

    Args:
        machine: the machine (simulated or real) behind the narrow interface.
        estimator: joint-space sensors → task-space state.
        stiffness: the online specimen stiffness estimator (updated every tick while loaded).
        controller: the force controller (classic or adaptive; same loop either way).
        program: the wrench command program.
        pacer: simulated time (default) or the wall clock.
        recorder: where sample rows go.
        unload_s: duration of the controlled unload ramp after the program or on Stop.
        on_tick: an optional hook called after each tick with (tick, state) — progress bars.
    """

    def __init__(
        self,
        machine: Machine,
        estimator: StateEstimator,
        stiffness: StiffnessObserver,
        controller: ForceController,
        program: Program,
        *,
        pacer: Pacer | None = None,
        recorder: SampleRecorder | None = None,
        unload_s: float = 0.1,
        on_tick: Callable[[int, RunState], None] | None = None,
    ) -> None:
        self.machine = machine
        self.estimator = estimator
        self.stiffness = stiffness
        self.controller = controller
        self.program = program
        self.pacer = pacer or SimulatedTime()
        self.recorder = recorder or SampleRecorder()
        self.unload_s = unload_s
        self.on_tick = on_tick
        self.dt_s = machine.config.dt_s
        self.commands: queue.SimpleQueue[str] = queue.SimpleQueue()
        self.events: queue.SimpleQueue[Event] = queue.SimpleQueue()
        self.state = RunState.IDLE
        self.end_reason = ""
        self.program_time_s = 0.0
        self._truth: TruthSource | None = machine if isinstance(machine, TruthSource) else None
        self._wrench_cmd = np.zeros(6)
        self._unload_from = np.zeros(6)
        self._unload_t = 0.0
        self._t = 0.0
        self._thread: threading.Thread | None = None
        self.last_summary: RunSummary | None = None

    # -- the thread boundary -------------------------------------------------------------------
    def submit(self, command: str) -> None:
        """Queue an operator command: start, pause, resume, stop, abort (never blocks)."""
        self.commands.put(command)

    def start_thread(self, name: str = "hexatest-runloop") -> threading.Thread:
        self._thread = threading.Thread(target=self.run, name=name, daemon=True)
        self._thread.start()
        return self._thread

    def join(self, timeout: float | None = None) -> None:
        if self._thread is not None:
            self._thread.join(timeout)

    # -- state handling ------------------------------------------------------------------------
    def _transition(self, event: str, reason: str = "") -> None:
        new = next_state(self.state, event)
        if new is not self.state:
            self.events.put(Event(self._t, "state", f"{self.state} → {new}", {"event": event}))
            if event in ("stop", "complete"):
                self._unload_from = self._wrench_cmd.copy()
                self._unload_t = 0.0
            self.state = new
        if reason:
            self.end_reason = reason

    def _handle_commands(self) -> None:
        while True:
            try:
                cmd = self.commands.get_nowait()
            except queue.Empty:
                return
            if cmd not in OPERATOR_COMMANDS:
                msg = f"'{cmd}' is not an operator command ({', '.join(sorted(OPERATOR_COMMANDS))})"
                self.events.put(Event(self._t, "rejected", msg, {"command": cmd}))
                continue
            reason = {"stop": "stopped by operator", "abort": "aborted by operator"}.get(cmd, "")
            try:
                self._transition(cmd, reason)
            except EngineError as err:
                self.events.put(Event(self._t, "rejected", str(err), {"command": cmd}))
            if self.state is RunState.ABORTED:
                self.machine.disable()

    # -- the loop ------------------------------------------------------------------------------
    def run(self) -> RunSummary:
        """Run until a terminal state; returns the summary. Never raises for loop faults."""
        tick = 0
        try:
            self.machine.enable()
            reading = self.machine.read()
            self.estimator.tare(reading)
            state = self.estimator.update(reading)
            self.controller.start(state)
            self._transition("arm")
            self.pacer.start()
            while self.state in LIVE:
                self.pacer.wait(tick)
                self._handle_commands()
                if self.state not in LIVE:
                    break
                self._tick(tick)
                tick += 1
        except Exception as err:  # the loop must never die silently with the drives on
            self.machine.disable()
            self.end_reason = f"fault: {type(err).__name__}: {err}"
            self.events.put(Event(self._t, "fault", self.end_reason))
            self.state = next_state(self.state, "fault")
        finally:
            self.recorder.flush()
        if self.state is not RunState.FINISHED:
            self.machine.disable()
        self.last_summary = RunSummary(
            end_state=self.state,
            end_reason=self.end_reason,
            ticks=tick,
            rows=self.recorder.rows_written,
            dropped_blocks=self.recorder.dropped_blocks,
            missed_deadlines=getattr(self.pacer, "missed", 0),
            duration_s=self.program_time_s,
        )
        return self.last_summary

    def _setpoint(self) -> Array:
        s = self.state
        if s is RunState.RUNNING:
            cmd = self.program.sample(self.program_time_s)
            self.program_time_s += self.dt_s
            if self.program_time_s > self.program.duration_s - 0.5 * self.dt_s:
                self._transition("complete", "program completed")
            return cmd
        if s is RunState.STOPPING:
            frac = max(0.0, 1.0 - self._unload_t / self.unload_s)
            self._unload_t += self.dt_s
            if frac == 0.0:
                self._transition("unloaded")
            return self._unload_from * frac
        if s is RunState.PAUSED:
            return self._wrench_cmd  # program hold: keep the load where it is
        return np.zeros(6)  # ARMED: hold zero load

    def _tick(self, tick: int) -> None:
        reading = self.machine.read()  # read
        recording = self.state in _RECORDED
        truth = self._truth.truth() if (recording and self._truth is not None) else None
        state = self.estimator.update(reading)  # estimate
        if recording:
            self.stiffness.update(state.wrench, state.deformation)
        rec_state = self.state
        wrench_cmd = self._setpoint()
        self._wrench_cmd = wrench_cmd
        out = self.controller.update(wrench_cmd, state)  # control
        # limit: the limits layer (its own component) comes with the safety issue; the stroke is
        # already enforced on the set-point by the controller.
        self.machine.write(out.command)  # write
        self.estimator.note_command(out.command)
        if recording:
            self._record(rec_state, wrench_cmd, state, out, truth)
            self._t += self.dt_s
        if self.on_tick is not None:
            self.on_tick(tick, self.state)

    def _record(
        self,
        rec_state: RunState,
        cmd: Array,
        state: MachineState,
        out: ControlOutput,
        truth: PlantTruth | None,
    ) -> None:
        r = self.recorder.row()
        r[0] = self._t
        if truth is not None:
            k_true, true_wrench, true_disp = (
                truth.stiffness.diagonal(),
                truth.wrench,
                truth.deformation,
            )
        else:
            k_true = true_wrench = true_disp = _NAN6
        values = (
            cmd,
            state.wrench,
            state.deformation,
            self.stiffness.stiffness,
            k_true,
            out.kp_effective_m_n,
            state.leg_force_n,
            state.legs.lengths,
            out.desired_leg_force_n,
            out.command.position_m,
            true_wrench,
            true_disp,
        )
        if _CONTIGUOUS:
            np.concatenate(values, out=r[_BODY])
        else:
            for span, value in zip(_GROUPS, values, strict=True):
                r[span] = value
        r[_STATE] = STATE_CODES[rec_state]
