"""The run loop: read → estimate → control → limit → write, at the control rate, in a worker thread.

The limits (:mod:`engine.limits`, their own component) gate the command: the watchdog checks the
reading before anything is computed from it, the limit monitor checks the measured state before
the controller is called, and the controller's output is checked for finiteness before it is
written. A trip above *indicate* stops the controller from being called at all (the frozen leg
set-points are written instead) until the operator's reset and a resume or stop.

Crossing the thread boundary happens in three named places only: operator commands come in through
``commands`` (a queue polled without blocking once per tick), sample blocks go out through the
recorder's bounded queue, events through ``events``. Any exception inside the loop moves the run
to FAULT and disables the drives before the thread ends.

Two optional collaborators watch the cycles of the running program (tick by tick, pure, in
program time): a *compensation* turns the program's target into the command the controller
follows (peak/valley compensation, :mod:`engine.fatigue.compensation`; the recorded ``cmd``
columns stay the target, the limits and a program hold see the drive, the correction is logged
as ``compensation`` events) and an *end of test* ends the program with its own end reason
(:mod:`engine.fatigue.monitor`: stiffness drop, runout, …). Both see the measured state after
the limits and before the setpoint.
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Callable
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from . import checkpoint as ckpt
from .commands import Program
from .control import ControlOutput, ForceController
from .errors import EngineError
from .estimator import MachineState, StateEstimator
from .events import OPERATOR_COMMANDS, Event, RunSummary
from .limits import MACHINE_OFF, LimitMonitor, Trip, Watchdog
from .limits.kernel import all_finite
from .machine import LegCommand, Machine, Reading, TruthSource
from .observer import StiffnessObserver
from .pacing import Pacer, SimulatedTime
from .plant import PlantTruth
from .recorder import SampleRecorder
from .rows import fill_row
from .states import (
    ACTION_RANK,
    LATCHED,
    LIVE,
    POSITION_HOLD,
    STATE_CODES,
    TRIP_EVENTS,
    RunState,
    next_state,
)
from .tick_sampler import TickSampler

Array = NDArray[np.float64]

_RECORDED = frozenset(
    {RunState.RUNNING, RunState.PAUSED, RunState.STOPPING}
    | {RunState.HELD, RunState.CLEARED, RunState.UNLOADING}
)
_ZERO6 = np.zeros(6)
_ZERO6.setflags(write=False)
TARE_S = 0.1  # load-cell averaging before the program: 100 readings at 1 kHz


class Compensation(Protocol):
    """Turns the program's target into the controller's command (e.g. peak/valley)."""

    def drive(self, t: float, target: Array) -> Array:
        """The (6,) command at program time t for the (6,) target (a new array)."""
        ...

    def observe(
        self, t: float, wrench: Array, deformation: Array
    ) -> list[tuple[str, dict[str, Any]]]:
        """The measured state at program time t; log lines (message, data) for events."""
        ...


class EndOfTestMonitor(Protocol):
    """Ends the program when a test criterion is met (e.g. fatigue: stiffness drop, runout)."""

    def observe(
        self, t: float, wrench: Array, deformation: Array
    ) -> tuple[str, dict[str, Any]] | None:
        """The measured state at program time t; the end reason (message, data) once met."""
        ...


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
        limits: the limit monitor (default: none; the non-finite guard is always on).
        watchdog: the reading and deadline watchdog (default: the non-finite guard only).
        compensation: turns the target into the controller's command while running (default:
            none, the controller follows the target).
        end_of_test: ends the program with its own end reason (default: the program's end).
        checkpointer: takes snapshots to resume the run after a crash (default: none), see
            :mod:`engine.checkpoint`.
        tare_s: how long the load cells are averaged for the tare before the program starts,
            the drives holding their position (at least one reading).
    """

    # With the estimator's previous timing (lag_ticks 1): the last tick's row but its state,
    # (t, state code, command, truth, controller output), written with the next tick's state,
    # which is of that instant: rows are stamped with the instant they describe, and the run's
    # last instant is not recorded. None: the last tick was not recorded. A class default:
    # checkpoints from before it existed restore with None.
    _lagged_record: tuple[float, int, Array, PlantTruth | None, ControlOutput] | None = None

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
        limits: LimitMonitor | None = None,
        watchdog: Watchdog | None = None,
        compensation: Compensation | None = None,
        end_of_test: EndOfTestMonitor | None = None,
        checkpointer: ckpt.Checkpointer | None = None,
        tare_s: float = TARE_S,
    ) -> None:
        self.machine = machine
        self.estimator = estimator
        self.stiffness = stiffness
        self.controller = controller
        self.program = program
        self._sampler = TickSampler(program, machine.config.dt_s)  # a cache: not checkpointed
        self.pacer = pacer or SimulatedTime()
        self.recorder = recorder or SampleRecorder()
        self.unload_s = unload_s
        self.on_tick = on_tick
        self.dt_s = machine.config.dt_s
        self.limits = limits or LimitMonitor(MACHINE_OFF, None, home_nut_m=_ZERO6, stroke_m=1.0)
        self.watchdog = watchdog or Watchdog(MACHINE_OFF.watchdog, self.dt_s)
        self.compensation = compensation
        self.end_of_test = end_of_test
        self.checkpointer = checkpointer
        self.tare_ticks = max(1, round(tare_s / self.dt_s))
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
        self._meas_wrench = np.zeros(6)
        self._last_out = ControlOutput(LegCommand(_ZERO6, _ZERO6), _ZERO6, _ZERO6, _ZERO6)
        self._held: ControlOutput | None = None  # ... frozen (zero velocity), made on demand
        self._frozen = False  # this tick computes no command
        self._drives_off = False
        self.ticks = 0  # ticks run, over every process that ran this run (see restore)
        self._resumed = False
        self._lagged_record = None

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

    @property
    def record_time_s(self) -> float:
        """The time of the next recorded row (the ``t`` column; events carry it)."""
        return self._t

    def restore(self, blob: bytes) -> None:
        """Continue a checkpointed run on this loop (built afresh from the same description):
        :meth:`run` then goes on from the snapshot's tick instead of enabling and taring.

        Raises:
            CheckpointError: the checkpoint cannot be read or does not fit this loop.
        """
        fresh = self.machine
        ckpt.restore(self, blob)
        if self.machine is not fresh:
            fresh.close()  # the snapshot brought its own (simulated) machine
        self._resumed = True

    # -- state handling ------------------------------------------------------------------------
    def _transition(self, event: str, reason: str = "") -> None:
        new = next_state(self.state, event)
        if new is not self.state:
            self.events.put(Event(self._t, "state", f"{self.state} → {new}", {"event": event}))
            if event in ("stop", "complete"):
                # from a position hold the command is stale (a broken specimen carries nothing):
                # unload from the load that is there
                held = self.state in POSITION_HOLD
                self._unload_from = (self._meas_wrench if held else self._wrench_cmd).copy()
                self._unload_t = 0.0
            self.state = new
            if self.checkpointer is not None:
                self.checkpointer.due = True
        if reason:
            self.end_reason = reason

    def _handle_commands(self) -> None:
        while self.commands.qsize():  # the usual tick has none: no exception raised and caught
            try:
                cmd = self.commands.get_nowait()
            except queue.Empty:
                return
            if cmd not in OPERATOR_COMMANDS:
                msg = f"'{cmd}' is not an operator command ({', '.join(sorted(OPERATOR_COMMANDS))})"
                self.events.put(Event(self._t, "rejected", msg, {"command": cmd}))
                continue
            reason = {"stop": "stopped by operator", "abort": "aborted by operator"}.get(cmd, "")
            standing = self.limits.standing() if cmd == "resume" else []
            if self.state is RunState.CLEARED and standing:
                msg = f"resume refused: {', '.join(standing)} not yet back inside; stop to unload"
                self.events.put(Event(self._t, "rejected", msg, {"command": cmd}))
                continue
            if cmd == "stop" and self.state in LATCHED:
                msg = f"stop in '{self.state}': latched, nothing moves until reset"
                self.events.put(Event(self._t, "latched", msg, {"command": cmd}))
            try:
                self._transition(cmd, reason)
            except EngineError as err:
                self.events.put(Event(self._t, "rejected", str(err), {"command": cmd}))
                continue
            if cmd == "reset":  # clears the latch; a standing condition only allows the unload
                self.limits.rearm()
                self.watchdog.rearm()
            if self.state is RunState.ABORTED:
                self.machine.disable()

    # -- the loop ------------------------------------------------------------------------------
    def run(self) -> RunSummary:
        """Run until a terminal state; returns the summary. Never raises for loop faults."""
        tick = 0
        try:
            if self._resumed:
                msg = f"resumed from a checkpoint at program time {self.program_time_s:.3f} s"
                data = {"program_time_s": self.program_time_s, "state": str(self.state)}
                self.events.put(Event(self._t, "resumed", msg, data))
            else:
                self.begin()
            self.pacer.start()
            while self.state in LIVE:
                late_s = self.pacer.wait(tick)
                if not self.step(tick, late_s):
                    break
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
            ticks=self.ticks,
            rows=self.recorder.rows_written,
            dropped_blocks=self.recorder.dropped_blocks,
            missed_deadlines=getattr(self.pacer, "missed", 0),
            duration_s=self.program_time_s,
        )
        return self.last_summary

    def begin(self) -> None:
        """Enable, tare, start the controller from the present state, arm."""
        self.machine.enable()
        readings = self._tare_readings()
        self.estimator.tare(readings)
        self._record_tare(len(readings))
        self.machine.start_test_clock()
        state = self.estimator.update(readings[-1])
        self.controller.start(state)
        self._meas_wrench = self.controller.measured(state)
        self._last_out = ControlOutput(
            LegCommand(state.nut_position_m.copy(), _ZERO6), _ZERO6, _ZERO6, _ZERO6
        )
        self._transition("arm")

    def _record_tare(self, readings: int) -> None:
        """The tare as an event for the run's log and report: how long the cells were averaged
        and each cell's offset (its zero error; the platform's own weight, J_l⁻ᵀ G, is not part
        of it), so an operator sees a cell that drifted or a specimen preloaded in the grips."""
        offsets = [round(float(v), 3) for v in self.estimator.offset_n]
        duration = readings * self.dt_s
        listed = ", ".join(f"{v:+.1f}" for v in offsets)
        msg = f"load cells tared over {duration:.3f} s ({readings} readings): offsets {listed} N"
        data = {"duration_s": duration, "readings": readings, "offsets_n": offsets}
        self.events.put(Event(self._t, "tare", msg, data))

    def _tare_readings(self) -> list[Reading]:
        """``tare_ticks`` readings, one per control period, the drives holding the nuts where
        they are: one reading would leave its load-cell noise in every later wrench as a bias
        (σ 3 N per cell gives ~4.5 N and ~0.5 N·m); n readings leave σ/√n."""
        first = self.machine.read()
        readings = [first]
        hold = LegCommand(first.nut_position_m.copy(), _ZERO6)
        for _ in range(self.tare_ticks - 1):
            self.machine.write(hold)
            readings.append(self.machine.read())
        return readings

    def step(self, tick: int, late_s: float = 0.0) -> bool:
        """Take the operator's commands, then one tick; False if the run ended before it."""
        self._handle_commands()
        if self.state not in LIVE:
            return False
        self._tick(tick, late_s)
        self.ticks += 1
        if self.checkpointer is not None:
            self.checkpointer.after_tick(self)
        return True

    def _setpoint(self) -> tuple[Array, Array]:
        """(the command to record, the command the controller follows): they differ only
        while running with a compensation (the target, and the compensated drive)."""
        s = self.state
        if s is RunState.RUNNING:
            t = self.program_time_s
            cmd = self._sampler.sample(t)
            drive = cmd if self.compensation is None else self.compensation.drive(t, cmd)
            self.program_time_s += self.dt_s
            if self.program_time_s > self.program.duration_s - 0.5 * self.dt_s:
                self._transition("complete", "program completed")
            return cmd, drive
        cmd = self._hold_setpoint(s)
        return cmd, cmd

    def _hold_setpoint(self, s: RunState) -> Array:
        if s is RunState.STOPPING or s is RunState.UNLOADING:
            frac = max(0.0, 1.0 - self._unload_t / self.unload_s)
            self._unload_t += self.dt_s
            if frac == 0.0:
                self._transition("unloaded")
            return self._unload_from * frac
        if s is RunState.PAUSED:
            return self._wrench_cmd  # program hold: keep the load where it is
        return np.zeros(6)  # ARMED: hold zero load

    def _watch_cycles(self, state: MachineState) -> None:
        """Compensation and end of test see the measured state of a running program."""
        t = self.program_time_s
        if self.compensation is not None:
            for msg, data in self.compensation.observe(t, state.wrench, state.deformation):
                self.events.put(Event(self._t, "compensation", msg, data))
        if self.end_of_test is not None:
            end = self.end_of_test.observe(t, state.wrench, state.deformation)
            if end is not None:
                msg, data = end
                self.events.put(Event(self._t, "end_of_test", msg, data))
                self._transition("complete", msg)

    def _tick(self, tick: int, late_s: float = 0.0) -> None:
        self._frozen = False
        reading = self.machine.read()  # read
        trips = self.watchdog.check(reading, late_s)  # limit: the reading, before any use
        if trips is not None:
            self._trip(trips)
        if not self.watchdog.finite:  # nothing is computed from a non-finite value
            self._lagged_record = None  # nor the state of the last tick's instant
            self._write(self._hold_output())
            if self.on_tick is not None:
                self.on_tick(tick, self.state)
            return
        recording = self.state in _RECORDED
        lagged = self.estimator.lag_ticks == 1  # its state is of the previous tick
        wanted = recording or lagged
        truth = self._truth.truth() if (wanted and self._truth is not None) else None
        state = self.estimator.update(reading)  # estimate
        self._meas_wrench = self.controller.measured(state)  # in the command's units
        if recording:
            self.stiffness.update(state.wrench, state.deformation)
        trips = self.limits.check(self.state, self._wrench_cmd, state)  # limit: measured state
        if trips is not None:
            self._trip(trips)
        watched = self.compensation is not None or self.end_of_test is not None
        if watched and self.state is RunState.RUNNING and not self._frozen and self.limits.finite:
            self._watch_cycles(state)
        rec_state = self.state
        if self._frozen or not self.limits.finite or rec_state in POSITION_HOLD:
            out = self._hold_output()  # no new command: the frozen leg set-points
            wrench_cmd = self._wrench_cmd
        else:
            wrench_cmd, drive = self._setpoint()
            self._wrench_cmd = drive
            out = self.controller.update(drive, state)  # control
            cmd = out.command
            if all_finite(cmd.position_m, cmd.velocity_m_s, out.desired_leg_force_n):  # limit
                self._last_out, self._held = out, None
            else:
                nan, act = float("nan"), self.watchdog.config.non_finite.action
                self._trip([Trip("watchdog.non_finite", "command", nan, nan, act)])
                out = self._hold_output()
        self._write(out)  # write
        code = STATE_CODES[rec_state]
        if lagged:  # the row of the state's own instant: the last tick's, this tick's state
            row = (self._t, code, wrench_cmd, truth, out) if recording else None
            row, self._lagged_record = self._lagged_record, row
            if row is not None:
                t_row, code_row, cmd_row, truth_row, out_row = row
                r = self.recorder.row()
                k_est = self.stiffness.stiffness_now()  # copied into the row at once
                fill_row(r, t_row, code_row, cmd_row, state, k_est, out_row, truth_row)
        elif recording:
            r = self.recorder.row()
            k_est = self.stiffness.stiffness_now()  # copied into the row at once
            fill_row(r, self._t, code, wrench_cmd, state, k_est, out, truth)
        if recording:
            self._t += self.dt_s
        if self.on_tick is not None:
            self.on_tick(tick, self.state)

    def _write(self, out: ControlOutput) -> None:
        if not self._drives_off:  # nothing after a disable trip
            self.machine.write(out.command)
            self.estimator.note_command(out.command)

    def _hold_output(self) -> ControlOutput:
        """The last command written, frozen: same leg set-points, zero velocity."""
        if self._held is None:
            last = self._last_out  # the last command written (begin(): the nuts at the start)
            self._held = ControlOutput(
                LegCommand(last.command.position_m, _ZERO6),
                last.desired_leg_force_n,
                last.error_n,
                last.kp_effective_m_n,
            )
        return self._held

    def _trip(self, trips: list[Trip]) -> None:
        """Record every trip; act on the worst if it is above what the state already does."""
        for trip in trips:
            self.events.put(Event(self._t, "limit", trip.message, trip.data()))
        worst = max(trips, key=lambda t: t.rank)
        if worst.rank <= ACTION_RANK[self.state]:  # indicate, or no escalation
            return
        self._frozen = True  # the trip's tick writes the frozen set-points
        if worst.action == "stop":
            self._unload_from = self._meas_wrench.copy()  # a break carries nothing: no reload
            self._unload_t = 0.0
        self._transition(TRIP_EVENTS[worst.action], worst.message)
        if worst.action == "disable":
            self.machine.disable()
            self._drives_off = True
