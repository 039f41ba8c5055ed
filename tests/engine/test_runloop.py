"""The run loop (engine/runloop.py) driving the real simulated machine.

Each test runs a short program (0.3 s unless said otherwise) on the default machine with the
paper's specimen: Fz 10 kN and Mx 100 N·m sines at 2.5 Hz, both starting from zero. Operator
commands are injected at chosen ticks through the loop's ``on_tick`` hook, which runs in the loop's
thread after each tick; a command submitted after tick k takes effect at tick k + 1.
"""

from __future__ import annotations

import math
import threading
import time

import numpy as np
import pytest
from numpy.typing import NDArray

from engine import channels as ch
from engine.build import ControllerSettings, build_machine, build_run
from engine.commands import Program, Sine
from engine.machine import LegCommand, Machine, Reading, SimMachine
from engine.machine_config import MachineConfig
from engine.pacing import WallClock
from engine.plant import PlantTruth
from engine.recorder import SampleRecorder
from engine.runloop import Event, RunLoop, RunSummary
from engine.specimens import SpecimenConfig
from engine.states import STATE_CODES, RunState

Array = NDArray[np.float64]

DURATION_S = 0.3
AMPLITUDE = np.array([0.0, 0.0, 10e3, 100.0, 0.0, 0.0])  # N, N·m
_CMD, _MEAS = ch.span("cmd"), ch.span("meas")
_STATE = ch.INDEX["state"]
JOIN_TIMEOUT_S = 60.0  # generous: the machine is shared; a hang is what these guard against


# -- fixtures and helpers -----------------------------------------------------------------------
@pytest.fixture(params=["default", "one-substep"])
def sim_machine(
    request: pytest.FixtureRequest, machine_config: MachineConfig, paper_steel: SpecimenConfig
) -> SimMachine:
    """The default machine (its plant resolved, docs/step-halving.md: the estimator's previous
    timing records each row a tick late, stamped with its own instant), and the same with the
    one-substep plant (the present timing: each row in its own tick)."""
    config = machine_config if request.param == "default" else machine_config.one_substep_plant()
    machine = build_machine("sim", config, specimen=paper_steel, seed=0)
    assert isinstance(machine, SimMachine)
    return machine


@pytest.fixture
def program() -> Program:
    return Program(
        {
            "Fz": Sine(amplitude=AMPLITUDE[2], frequency_hz=2.5),
            "Mx": Sine(amplitude=AMPLITUDE[3], frequency_hz=2.5),
        },
        duration_s=DURATION_S,
    )


def make_loop(machine: Machine, program: Program, **kwargs: object) -> RunLoop:
    return build_run(machine, program, ControllerSettings(kind="adaptive"), **kwargs)  # type: ignore[arg-type]


class Script:
    """``on_tick`` hook submitting operator commands after given ticks."""

    def __init__(self, loop: RunLoop, commands: dict[int, str | list[str]]) -> None:
        self.loop = loop
        self.commands = {k: [v] if isinstance(v, str) else v for k, v in commands.items()}
        self.states: list[RunState] = []
        loop.on_tick = self

    def __call__(self, tick: int, state: RunState) -> None:
        self.states.append(state)
        for cmd in self.commands.get(tick, []):
            self.loop.submit(cmd)


def samples(loop: RunLoop) -> Array:
    blocks = loop.recorder.drain()
    return np.concatenate(blocks) if blocks else np.empty((0, ch.N_CHANNELS))


def events(loop: RunLoop) -> list[Event]:
    out = []
    while not loop.events.empty():
        out.append(loop.events.get())
    return out


def state_codes(data: Array) -> Array:
    return data[:, _STATE].astype(int)


def lag(loop: RunLoop) -> int:
    """Rows the run is short of its recorded ticks: with the estimator's previous timing a row is
    written with the next tick's state (of the row's instant), so the last one never is."""
    return loop.estimator.lag_ticks


def unload_ticks(loop: RunLoop) -> int:
    """Ticks of the controlled unload: the ramp's unload_s/dt steps plus the one at zero."""
    return round(loop.unload_s / loop.dt_s) + 1


def run_in_thread(loop: RunLoop) -> RunSummary:
    """Run in a plain thread so that a hang fails the test instead of freezing the session."""
    th = threading.Thread(target=loop.run, daemon=True)
    th.start()
    th.join(JOIN_TIMEOUT_S)
    assert not th.is_alive(), "run loop did not finish"
    assert loop.last_summary is not None
    return loop.last_summary


RUNNING, PAUSED, STOPPING = (
    STATE_CODES[s] for s in (RunState.RUNNING, RunState.PAUSED, RunState.STOPPING)
)


# -- recording ------------------------------------------------------------------------------------
def test_one_row_per_tick_at_the_control_period(sim_machine: SimMachine, program: Program) -> None:
    loop = make_loop(sim_machine, program)
    loop.submit("start")
    summary = loop.run()
    data = samples(loop)
    n_program = round(DURATION_S / loop.dt_s)

    assert summary.end_state is RunState.FINISHED
    assert summary.end_reason == "program completed"
    assert summary.ticks == summary.rows + lag(loop) == len(data) + lag(loop)
    assert abs(summary.ticks - (n_program + unload_ticks(loop))) <= 1
    assert summary.dropped_blocks == 0
    assert summary.duration_s == pytest.approx(DURATION_S, abs=1e-9)
    # t: one control period apart (accumulated in floating point: exact to round-off)
    t = data[:, 0]
    assert t[0] == 0.0
    np.testing.assert_allclose(np.diff(t), loop.dt_s, rtol=0, atol=1e-12)
    np.testing.assert_allclose(t, loop.dt_s * np.arange(len(t)), rtol=0, atol=1e-10)
    # the program for exactly n_program rows, then the unload
    codes = state_codes(data)
    assert np.all(codes[:n_program] == RUNNING)
    assert np.all(codes[n_program:] == STOPPING)
    np.testing.assert_allclose(
        data[:n_program, _CMD], program.sample_many(t[:n_program]), rtol=0, atol=1e-6
    )
    # the truth columns are filled on the simulator
    assert np.all(np.isfinite(data[:, ch.span("true")]))
    log = events(loop)
    assert log[0].kind == "tare"  # before the program: test_tare_is_recorded_with_each_offset
    kinds = [(e.kind, e.message) for e in log[1:]]
    assert kinds == [
        ("state", "idle → armed"),
        ("state", "armed → running"),
        ("state", "running → stopping"),
        ("state", "stopping → finished"),
    ]


def test_tare_is_recorded_with_each_offset(sim_machine: SimMachine, program: Program) -> None:
    """The run's log says how the cells were tared and what each one's zero error was: the
    simulated cells' offsets, to the mean of 100 noisy readings (σ 3 N / √100 = 0.3 N)."""
    loop = make_loop(sim_machine, program)
    loop.submit("start")
    loop.run()
    tare = next(e for e in events(loop) if e.kind == "tare")
    assert tare.t == 0.0
    assert tare.data["readings"] == 100
    assert tare.data["duration_s"] == pytest.approx(0.1)
    offsets = np.array(tare.data["offsets_n"])
    np.testing.assert_allclose(offsets, sim_machine.load_cells.offset_n, atol=1.5)
    assert np.abs(offsets).max() > 1.5  # the cells' offsets are there to be taken out
    assert tare.message.startswith("load cells tared over 0.100 s (100 readings): offsets ")
    assert tare.message.count(",") == 5 and tare.message.endswith(" N")


def test_program_is_followed(sim_machine: SimMachine, program: Program) -> None:
    """Not a controller test; a sanity figure that the loop closes around the right signals."""
    loop = make_loop(sim_machine, program)
    loop.submit("start")
    loop.run()
    data = samples(loop)
    running = state_codes(data) == RUNNING
    err = np.abs(data[running][:, _CMD] - data[running][:, _MEAS])
    assert np.percentile(err[:, 2], 95) < 0.1 * AMPLITUDE[2]
    assert np.percentile(err[:, 3], 95) < 0.1 * AMPLITUDE[3]


# -- operator commands ----------------------------------------------------------------------------
PAUSE_AT, RESUME_AT = 100, 180  # paused ticks 101..180


def test_pause_holds_the_command_and_resume_continues(
    sim_machine: SimMachine, program: Program
) -> None:
    loop = make_loop(sim_machine, program)
    Script(loop, {PAUSE_AT: "pause", RESUME_AT: "resume"})
    loop.submit("start")
    summary = loop.run()
    data = samples(loop)
    codes = state_codes(data)
    n_program = round(DURATION_S / loop.dt_s)
    paused = np.flatnonzero(codes == PAUSED)

    assert summary.end_state is RunState.FINISHED
    assert summary.end_reason == "program completed"
    np.testing.assert_array_equal(paused, np.arange(PAUSE_AT + 1, RESUME_AT + 1))
    assert summary.rows + lag(loop) == summary.ticks == n_program + len(paused) + unload_ticks(loop)
    # the command is frozen at the last running value
    held = data[PAUSE_AT, _CMD]
    assert np.abs(held[2]) > 0.5 * AMPLITUDE[2]  # paused at a real load (t = 0.1 s: the peak)
    np.testing.assert_array_equal(data[paused][:, _CMD], np.broadcast_to(held, (len(paused), 6)))
    # program time frozen: the running rows, pause removed, are the program at k·dt
    running = np.flatnonzero(codes == RUNNING)
    assert len(running) == n_program
    t_program = loop.dt_s * np.arange(n_program)
    np.testing.assert_allclose(
        data[running][:, _CMD], program.sample_many(t_program), rtol=0, atol=1e-6
    )
    assert summary.duration_s == pytest.approx(DURATION_S, abs=1e-9)
    # the machine holds the load while paused (last half of the pause)
    late = paused[len(paused) // 2 :]
    err = np.abs(data[late][:, _MEAS] - held)
    assert np.max(err[:, 2]) < 0.02 * AMPLITUDE[2]
    assert np.max(err[:, 3]) < 0.05 * AMPLITUDE[3]


STOP_AT = 120


def test_stop_unloads_under_control_and_finishes(sim_machine: SimMachine, program: Program) -> None:
    loop = make_loop(sim_machine, program)
    Script(loop, {STOP_AT: "stop"})
    loop.submit("start")
    summary = loop.run()
    data = samples(loop)
    codes = state_codes(data)
    stopping = np.flatnonzero(codes == STOPPING)

    assert summary.end_state is RunState.FINISHED
    assert summary.end_reason == "stopped by operator"
    assert stopping[0] == STOP_AT + 1
    assert abs(len(stopping) - unload_ticks(loop)) <= 1
    assert summary.rows == summary.ticks - lag(loop) == STOP_AT + 1 + len(stopping)
    assert summary.duration_s == pytest.approx((STOP_AT + 1) * loop.dt_s, abs=1e-9)
    # a linear ramp from the last command to zero over unload_s
    start = data[STOP_AT, _CMD]
    frac = np.clip(1 - loop.dt_s * np.arange(len(stopping)) / loop.unload_s, 0, 1)
    np.testing.assert_allclose(data[stopping][:, _CMD], frac[:, None] * start, rtol=0, atol=1e-6)
    # it ends at zero (with the previous timing that last instant is the one not recorded)
    assert 1 - loop.dt_s * (len(stopping) - 1 + lag(loop)) / loop.unload_s <= 1e-9
    if not lag(loop):
        np.testing.assert_array_equal(data[-1, _CMD], 0.0)
    # the specimen is unloaded at the end (controller lag allowed) and the drives stay on
    assert np.abs(data[-1, _MEAS][2]) < 0.05 * AMPLITUDE[2]
    assert np.abs(data[-1, _MEAS][3]) < 0.05 * AMPLITUDE[3]
    assert sim_machine.plant.actuators.enabled
    assert ("state", "running → stopping") in [(e.kind, e.message) for e in events(loop)]


class RecordingMachine:
    """A SimMachine wrapper that logs every call, so the order of reads, writes and disables
    can be checked. Optionally fails: ``read`` raises or returns NaN, or ``write`` raises, on the
    ``fail_on``-th call of that method (1-based; the first ``tare_ticks`` reads are the tare's)."""

    kind = "sim"

    def __init__(
        self, inner: SimMachine, *, fail_on: int | None = None, how: str = "read-raises"
    ) -> None:
        self.inner = inner
        self.config = inner.config
        self.fail_on = fail_on
        self.how = how
        self.log: list[str] = []
        self.reads = 0
        self.writes = 0

    def read(self) -> Reading:
        self.reads += 1
        self.log.append("read")
        reading = self.inner.read()
        if self.fail_on is not None and self.reads >= self.fail_on:
            if self.how == "read-raises":
                raise RuntimeError("load-cell bus timeout")
            if self.how == "read-nan":
                force = reading.leg_force_n.copy()
                force[4] = np.nan
                return Reading(
                    reading.t, force, reading.nut_position_m, reading.nut_velocity_m_s, True
                )
        return reading

    def write(self, command: LegCommand) -> None:
        self.writes += 1
        if self.fail_on is not None and self.how == "write-raises" and self.writes >= self.fail_on:
            self.log.append("write-failed")
            raise OSError("drive 3 reports following error")
        self.log.append("write")
        self.inner.write(command)

    def enable(self) -> None:
        self.log.append("enable")
        self.inner.enable()

    def disable(self) -> None:
        self.log.append("disable")
        self.inner.disable()

    def close(self) -> None:
        self.inner.close()

    def start_test_clock(self) -> None:
        self.log.append("start-clock")
        self.inner.start_test_clock()

    def truth(self) -> PlantTruth:
        return self.inner.truth()


def test_recording_machine_is_a_machine(sim_machine: SimMachine) -> None:
    assert isinstance(RecordingMachine(sim_machine), Machine)


def test_the_tare_averages_with_the_drives_holding_then_the_test_clock_starts(
    sim_machine: SimMachine, program: Program
) -> None:
    machine = RecordingMachine(sim_machine)
    loop = make_loop(machine, program)
    loop.submit("start")
    summary = loop.run()
    n = loop.tare_ticks
    assert n == 100  # 0.1 s at 1 kHz
    clock = machine.log.index("start-clock")
    assert machine.log[:clock] == ["enable", "read"] + ["write", "read"] * (n - 1)
    # the specimen's schedule counts from the program's start, not from before the tare
    dt = sim_machine.config.dt_s
    assert sim_machine.plant.test_time_s == pytest.approx(summary.ticks * dt)
    assert sim_machine.plant.t == pytest.approx((summary.ticks + n - 1) * dt)


def test_abort_disables_the_drives_at_once(sim_machine: SimMachine, program: Program) -> None:
    machine = RecordingMachine(sim_machine)
    loop = make_loop(machine, program)
    Script(loop, {STOP_AT: "abort"})
    loop.submit("start")
    summary = loop.run()

    assert summary.end_state is RunState.ABORTED
    assert summary.end_reason == "aborted by operator"
    assert not sim_machine.plant.actuators.enabled
    # no tick after the abort: nothing read, written or recorded past tick STOP_AT
    assert summary.ticks == summary.rows + lag(loop) == STOP_AT + 1
    assert machine.writes == STOP_AT + 1 + loop.tare_ticks - 1  # the tare holds between reads
    first_disable = machine.log.index("disable")
    assert "write" not in machine.log[first_disable:]
    assert "read" not in machine.log[first_disable:]
    assert ("state", "running → aborted") in [(e.kind, e.message) for e in events(loop)]


FAIL_ON_READ = 150  # the 150th read (or write) of the run fails
# A NaN reading no longer faults: the watchdog holds (tests/engine/test_limits.py).


@pytest.mark.parametrize(
    ("how", "cause"),
    [
        ("read-raises", "RuntimeError: load-cell bus timeout"),
        ("write-raises", "OSError: drive 3 reports following error"),
    ],
)
def test_exception_in_the_loop_faults_and_disables(
    sim_machine: SimMachine, program: Program, how: str, cause: str
) -> None:
    machine = RecordingMachine(sim_machine, fail_on=FAIL_ON_READ, how=how)
    loop = make_loop(machine, program)
    loop.submit("start")
    summary = loop.run()
    evs = events(loop)

    assert summary.end_state is RunState.FAULT
    assert loop.state is RunState.FAULT
    assert not sim_machine.plant.actuators.enabled
    faults = [e for e in evs if e.kind == "fault"]
    assert len(faults) == 1
    assert cause in faults[0].message
    assert summary.end_reason == f"fault: {cause}"
    # the run stopped at the failing tick: rows are the completed ticks, and the drives were
    # disabled right after the failing call — no command written after the fault
    n = loop.tare_ticks  # the tare reads n times and holds n − 1 times
    if how == "write-raises":
        completed = FAIL_ON_READ - n  # write n + k is tick k's
        failing = machine.log.index("write-failed")
    else:
        completed = FAIL_ON_READ - n - 1  # read n + 1 + k is tick k's
        failing = [i for i, c in enumerate(machine.log) if c == "read"][FAIL_ON_READ - 1]
    assert summary.ticks == summary.rows + lag(loop) == completed
    assert machine.log[failing + 1] == "disable"
    assert "write" not in machine.log[failing + 1 :]
    assert "read" not in machine.log[failing + 1 :]
    # the rows written before the fault are intact and finite
    data = samples(loop)
    assert len(data) == completed - lag(loop)
    assert np.all(np.isfinite(data[:, _MEAS]))


@pytest.mark.parametrize(
    ("command", "state"),
    [("resume", "running"), ("start", "running"), ("reset", "running"), ("jump", "running")],
)
def test_illegal_command_is_rejected_and_the_run_goes_on(
    sim_machine: SimMachine, program: Program, command: str, state: str
) -> None:
    loop = make_loop(sim_machine, program)
    Script(loop, {50: command, 100: ["pause", "pause"], 120: "resume"})
    loop.submit("start")
    summary = loop.run()
    rejected = [e for e in events(loop) if e.kind == "rejected"]

    assert summary.end_state is RunState.FINISHED
    assert summary.end_reason == "program completed"
    assert [e.data["command"] for e in rejected] == [command, "pause"]
    if command == "jump":
        assert "'jump' is not an operator command" in rejected[0].message
    else:
        assert f"'{command}' is not allowed in state '{state}'" in rejected[0].message
    assert "'pause' is not allowed in state 'paused'" in rejected[1].message
    n_program = round(DURATION_S / loop.dt_s)
    assert summary.rows + lag(loop) == n_program + 20 + unload_ticks(loop)  # paused ticks 101..120


def test_internal_events_are_not_operator_commands(
    sim_machine: SimMachine, program: Program
) -> None:
    loop = make_loop(sim_machine, program)
    Script(loop, {100: "stop", 110: "unloaded"})
    loop.submit("start")
    loop.run()
    data = samples(loop)
    rejected = [e.data["command"] for e in events(loop) if e.kind == "rejected"]
    assert rejected == ["unloaded"]
    assert np.abs(data[-1, _MEAS][2]) < 0.05 * AMPLITUDE[2]


def test_stop_before_start_ends_the_run(sim_machine: SimMachine, program: Program) -> None:
    loop = make_loop(sim_machine, program)
    loop.submit("stop")
    thread = loop.start_thread()
    thread.join(2.0)
    try:
        assert not thread.is_alive(), f"still running in state {loop.state}"
        assert not sim_machine.plant.actuators.enabled or loop.state is RunState.FINISHED
    finally:
        loop.submit("fault")  # end the spinning thread either way
        loop.join(JOIN_TIMEOUT_S)
    assert not thread.is_alive()


# -- the thread boundary ----------------------------------------------------------------------
def test_recorder_never_blocks_the_loop(sim_machine: SimMachine, program: Program) -> None:
    recorder = SampleRecorder(block_rows=10, max_blocks=1)  # and nobody drains it
    loop = make_loop(sim_machine, program, recorder=recorder)
    loop.submit("start")
    summary = run_in_thread(loop)

    assert summary.end_state is RunState.FINISHED
    assert summary.rows == summary.ticks - lag(loop)
    assert summary.dropped_blocks == math.ceil(summary.rows / 10) - 1
    assert summary.dropped_blocks >= 30
    blocks = recorder.drain()
    assert len(blocks) == 1  # the first block, kept; every later one dropped
    np.testing.assert_allclose(blocks[0][:, 0], loop.dt_s * np.arange(10), atol=1e-12)
    assert not blocks[0].flags.writeable  # samples are immutable once handed over


def test_worker_thread_runs_and_joins(sim_machine: SimMachine, program: Program) -> None:
    loop = make_loop(sim_machine, program)
    script = Script(loop, {})
    thread = loop.start_thread()
    assert thread.name == "hexatest-runloop"
    assert thread.daemon
    time.sleep(0.05)  # ARMED: the loop ticks, holding zero load, until Start
    loop.submit("start")
    loop.join(JOIN_TIMEOUT_S)

    assert not thread.is_alive()
    summary = loop.last_summary
    assert summary is not None
    assert summary.end_state is RunState.FINISHED
    assert summary.end_reason == "program completed"
    armed = sum(s is RunState.ARMED for s in script.states)
    assert armed > 0
    # ARMED ticks are not recorded; everything from the start on is
    assert summary.rows == summary.ticks - armed - lag(loop)
    assert abs(summary.rows + lag(loop) - (round(DURATION_S / loop.dt_s) + unload_ticks(loop))) <= 1
    assert STATE_CODES[RunState.ARMED] not in set(state_codes(samples(loop)))


def test_stop_from_another_thread(sim_machine: SimMachine) -> None:
    long_program = Program({"Fz": Sine(amplitude=10e3, frequency_hz=2.5)}, duration_s=60.0)
    loop = make_loop(sim_machine, long_program)
    loop.submit("start")
    thread = loop.start_thread()
    deadline = time.monotonic() + JOIN_TIMEOUT_S
    while loop.program_time_s < 0.05 and time.monotonic() < deadline:
        time.sleep(0.005)
    loop.submit("stop")
    loop.join(JOIN_TIMEOUT_S)

    assert not thread.is_alive()
    summary = loop.last_summary
    assert summary is not None
    assert summary.end_state is RunState.FINISHED
    assert summary.end_reason == "stopped by operator"
    assert 0.05 <= summary.duration_s < 60.0


# -- pacing ---------------------------------------------------------------------------------------
def test_wall_clock_pacing_keeps_to_the_clock(
    machine_config: MachineConfig, paper_steel: SpecimenConfig
) -> None:
    program = Program({"Fz": Sine(amplitude=10e3, frequency_hz=2.5)}, duration_s=0.2)
    # A kernel's first call in a process loads it from numba's cache: alone, this run's first
    # tick took 55-81 ms and the deadline watchdog tripped it at tick 51 (every tick late behind
    # it). The console's engine process warms its kernels with a scratch run before a paced
    # run (server/host/child.py, _warm_up); so does this test, not relying on earlier tests.
    scratch = make_loop(build_machine("sim", machine_config, specimen=paper_steel), program)
    scratch.submit("start")
    assert scratch.run().end_state is RunState.FINISHED
    machine = build_machine("sim", machine_config, specimen=paper_steel)
    pacer = WallClock(machine_config.dt_s, keep_lateness=True)
    loop = make_loop(machine, program, pacer=pacer)
    loop.unload_s = 0.01  # keep the run at ~0.2 s of wall time
    loop.submit("start")
    t0 = time.perf_counter()
    summary = loop.run()
    wall_s = time.perf_counter() - t0
    schedule_s = (summary.ticks - 1) * loop.dt_s  # the last tick is due at t0 + (n − 1)·dt

    assert summary.end_state is RunState.FINISHED
    assert summary.ticks == 200 + 11
    # never faster than the clock (absolute schedule), and not absurdly slower on a busy machine
    assert wall_s >= schedule_s - 1e-3
    assert wall_s >= 0.19
    assert wall_s < 3 * schedule_s + 0.5
    assert len(pacer.lateness) == summary.ticks
    assert min(pacer.lateness) >= 0.0
    assert 0 <= summary.missed_deadlines <= summary.ticks


# -- cycle hooks: compensation and end of test ----------------------------------------------------
class ScaleFz:
    """A stand-in compensation: the controller gets 0.5 × the target on Fz; logs every 100 ms."""

    def __init__(self) -> None:
        self.seen: list[float] = []

    def drive(self, t: float, target: Array) -> Array:
        out = target.copy()
        out[2] *= 0.5
        return out

    def observe(self, t: float, wrench: Array, deformation: Array) -> list[tuple[str, dict]]:
        self.seen.append(t)
        return [("tick", {"t": t})] if round(t * 1000) % 100 == 0 else []


class EndAt:
    """A stand-in end of test: ends the program at program time ``t_end``."""

    def __init__(self, t_end: float) -> None:
        self.t_end = t_end

    def observe(self, t: float, wrench: Array, deformation: Array) -> tuple[str, dict] | None:
        return ("criterion met", {"t": t}) if t >= self.t_end else None


def test_compensation_drives_the_controller_and_the_record_keeps_the_target(
    sim_machine: SimMachine, program: Program
) -> None:
    comp = ScaleFz()
    loop = make_loop(sim_machine, program)
    loop.compensation = comp
    loop.submit("start")
    summary = loop.run()
    assert summary.end_reason == "program completed"
    rows = samples(loop)
    running = rows[:, _STATE] == STATE_CODES[RunState.RUNNING]
    t = rows[running, 0]
    # the record's command is the program's target ...
    np.testing.assert_allclose(rows[running, _CMD][:, 2], program.sample_many(t)[:, 2], atol=1e-9)
    # ... and the load follows the halved drive (10 kN → ~5 kN at the crest)
    assert 4.0e3 < np.abs(rows[running, _MEAS][:, 2]).max() < 6.0e3
    assert len(comp.seen) == running.sum()  # observed every running tick, in program time
    assert comp.seen[:3] == pytest.approx([0.0, 0.001, 0.002])
    kinds = [e.kind for e in events(loop)]
    assert kinds.count("compensation") == 3  # at 0.0, 0.1 and 0.2 s of the 0.3 s program


def test_end_of_test_ends_the_program_with_its_reason(
    sim_machine: SimMachine, program: Program
) -> None:
    loop = make_loop(sim_machine, program)
    loop.end_of_test = EndAt(0.1)
    loop.submit("start")
    summary = loop.run()
    assert summary.end_state is RunState.FINISHED
    assert summary.end_reason == "criterion met"
    assert summary.duration_s == pytest.approx(0.1, abs=1.5e-3)  # not the program's 0.3 s
    ends = [e for e in events(loop) if e.kind == "end_of_test"]
    assert len(ends) == 1 and ends[0].message == "criterion met"
