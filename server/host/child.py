"""The engine process: builds one run from a RunSpec, runs it, forwards what comes out.

The control loop runs in the engine's worker thread; this process's main thread only moves
commands in and messages out (it sleeps on the command queue between forwards, so it holds the
GIL for microseconds per forward). Nothing here imports the server's web or database layers.
"""

from __future__ import annotations

import multiprocessing
import multiprocessing.queues
import os
import queue
import time
from dataclasses import asdict
from typing import Any

import numpy as np

from engine.build import build_machine, build_run
from engine.fatigue import WaveformLog
from engine.pacing import Pacer, SimulatedTime
from engine.profile import profile_from_dict
from engine.recorder import SampleRecorder
from engine.runloop import RunLoop

from .lateness import MeasuredWallClock
from .protocol import RunSpec, live_stride

FORWARD_S = 0.01

Queue = multiprocessing.queues.Queue


def realtime_priority(priority: int) -> str:
    """Give this process (and the threads it starts next) real-time scheduling, if allowed.

    A paced control loop must not wait for a web server's threads: SCHED_FIFO lets the engine
    preempt them the moment a tick is due (the kernel's RT throttling keeps 5 % for others).
    Without the privilege, a high nice value is the next best; otherwise the normal policy.
    Returns what was obtained, for the run's events.
    """
    if priority <= 0:
        return "normal scheduling (real-time priority disabled)"
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        return f"SCHED_FIFO priority {priority}"
    except (PermissionError, OSError, AttributeError):
        pass
    try:
        os.nice(-10)
        return "nice -10 (no permission for SCHED_FIFO)"
    except (PermissionError, OSError):
        return "normal scheduling (no permission for SCHED_FIFO or a negative nice value)"


def main(spec: RunSpec, commands: Queue[str], out: Queue[tuple[str, Any]]) -> None:
    """Process entry point (spawned): never raises, reports failures as messages."""
    try:
        loop, pacer, log = _build(spec)
    except Exception as err:
        out.put(("error", {"message": f"{type(err).__name__}: {err}"}))
        return
    _warm_up(spec)
    scheduling = (
        realtime_priority(spec.rt_priority) if spec.pacing == "realtime" else "normal (fast pacing)"
    )
    out.put(("ready", {"rate_hz": spec.machine.rates.control_rate_hz}))
    out.put(
        (
            "event",
            {
                "t": 0.0,
                "kind": "engine",
                "message": f"engine process: {scheduling}",
                "data": {"scheduling": scheduling, "pid": os.getpid()},
            },
        )
    )
    # The host spawns a process only to run: start is queued before the first tick, so a run
    # through the console is tick for tick the run `hexatest simulate` makes (same seed).
    loop.submit("start")
    fwd = Forwarder(loop, out, log, live_stride(spec.machine.rates.control_rate_hz))
    thread = loop.start_thread()
    last_status = 0.0
    parent = multiprocessing.parent_process()
    orphaned = False
    while thread.is_alive():
        if not orphaned and parent is not None and not parent.is_alive():
            # The console died (kill -9, power of its PC...): nobody can stop this run any more,
            # so it stops itself — abort disables the drives at once. Checked every ~10 ms.
            loop.submit("abort")
            orphaned = True
            # Nobody reads the queue any more, and this process holds its read end too, so a
            # full pipe would block the exit forever: do not wait for the queue's flush.
            out.cancel_join_thread()
        _take_commands(loop, commands, FORWARD_S)
        fwd.forward()
        now = time.monotonic()
        if now - last_status >= spec.status_interval_s:
            out.put(("status", _status(loop, pacer, log)))
            last_status = now
    thread.join()
    loop.machine.close()
    if orphaned:
        return  # the run is aborted and the drives are off; there is no one to report to
    fwd.forward(final=True)
    summary = loop.last_summary
    done = asdict(summary) if summary is not None else {}
    done["end_state"] = str(loop.state)
    if log is not None:
        done["cycles_done"] = _cycles_done(loop, log)
    done["lateness"] = _lateness(pacer)
    out.put(("done", done))


def _warm_up(spec: RunSpec) -> None:
    """Load every compiled kernel before the first paced tick.

    A kernel's first call in a process loads it from numba's cache (milliseconds) or, on a fresh
    install, compiles it (seconds): either would make the first paced ticks late and trip the
    deadline watchdog. A scratch run on a simulated machine (same machine file, specimen and
    controller) takes those first calls for 40 ticks; the run's own objects are untouched, so
    a run stays tick for tick reproducible.
    """
    machine = build_machine("sim", spec.machine, specimen=spec.specimen, seed=spec.seed)
    program = profile_from_dict(spec.profile, "run profile").program(spec.variant)
    scratch = build_run(
        machine, program, spec.controller, gauge_length_m=spec.specimen.geometry.gauge_length_m
    )
    scratch.begin()
    scratch.submit("start")
    for tick in range(40):
        if not scratch.step(tick):
            break
    scratch.machine.disable()


def _build(spec: RunSpec) -> tuple[RunLoop, Pacer, WaveformLog | None]:
    machine = build_machine(
        spec.machine_kind, spec.machine, specimen=spec.specimen, seed=spec.seed, can=spec.can
    )
    profile = profile_from_dict(spec.profile, "run profile")
    pacer: Pacer = (
        MeasuredWallClock(spec.machine.dt_s) if spec.pacing == "realtime" else SimulatedTime()
    )
    recorder = SampleRecorder(block_rows=spec.block_rows, max_blocks=100_000)
    loop = build_run(
        machine,
        profile.program(spec.variant),
        spec.controller,
        pacer=pacer,
        recorder=recorder,
        limits=spec.limits,
        compensation=profile.compensation(spec.variant),
        end_of_test=profile.end_of_test(spec.variant),
        gauge_length_m=spec.specimen.geometry.gauge_length_m,  # for strain-controlled channels
    )
    loop.unload_s = spec.unload_s
    return loop, pacer, profile.waveform_log(spec.variant)


def _take_commands(loop: RunLoop, commands: Queue[str], timeout: float) -> None:
    try:
        loop.submit(commands.get(timeout=timeout))
        while True:
            loop.submit(commands.get_nowait())
    except queue.Empty:
        return


class Forwarder:
    """Moves the loop's sample blocks and events to the host.

    A run without a fatigue section ships every recorded row as ``samples``. A fatigue run's rows
    go through its :class:`~engine.fatigue.WaveformLog` here, before the pipe: only the rows of
    the logged cycles are shipped (``samples``, all stored), with the summary of every completed
    cycle (``cycles``) and every ``stride``-th row for the live view (``live``, never stored).
    """

    def __init__(
        self, loop: RunLoop, out: Queue[tuple[str, Any]], log: WaveformLog | None, stride: int
    ) -> None:
        self._loop, self._out, self._log, self._stride = loop, out, log, stride
        self._row = 0  # rows seen, for the live decimation's phase

    def forward(self, *, final: bool = False) -> None:
        blocks = self._loop.recorder.drain()
        if blocks:
            block = np.concatenate(blocks) if len(blocks) > 1 else blocks[0]
            if self._log is None:
                self._out.put(("samples", block))
            else:
                self._fatigue(block)
        if final and self._log is not None:
            tail = self._log.finish()
            if tail.shape[0]:
                self._out.put(("samples", tail))
            self._released()
        while True:
            try:
                ev = self._loop.events.get_nowait()
            except queue.Empty:
                break
            self._out.put(("event", asdict(ev)))

    def _released(self) -> None:
        assert self._log is not None
        released = self._log.take_released()
        if released:
            self._out.put(("waveforms", released))

    def _fatigue(self, block: np.ndarray) -> None:
        assert self._log is not None
        kept, cycles = self._log.feed(block)
        if kept.shape[0]:
            self._out.put(("samples", kept))
        if cycles:
            rows = [{**asdict(c), "waveform": self._log.stores_waveform(c)} for c in cycles]
            self._out.put(("cycles", rows))
        self._released()
        start = (-self._row) % self._stride
        self._row += block.shape[0]
        live = block[start :: self._stride]
        if live.shape[0]:
            self._out.put(("live", live))


def _status(loop: RunLoop, pacer: Pacer, log: WaveformLog | None) -> dict[str, Any]:
    fatigue = {}
    if log is not None:
        fatigue = {"cycles_done": _cycles_done(loop, log), "rows_kept": log.rows_kept}
    return {
        **fatigue,
        "state": str(loop.state),
        "program_time_s": loop.program_time_s,
        "rows": loop.recorder.rows_written,
        "dropped_blocks": loop.recorder.dropped_blocks,
        "missed": getattr(pacer, "missed", 0),
        "tripped": sorted(loop.limits.tripped),  # latched limits, cleared by reset
        "lateness": _lateness(pacer),
    }


def _cycles_done(loop: RunLoop, log: WaveformLog) -> int:
    """The end-of-test monitor's count (a cycle ends with its command period; the summary's
    count waits for the next upward crossing), else the summaries'."""
    monitored = getattr(loop.end_of_test, "cycles", None)
    return int(monitored) if isinstance(monitored, int) else log.cycles_done


def _lateness(pacer: Pacer) -> dict[str, float]:
    hist = getattr(pacer, "histogram", None)
    return hist.stats() if hist is not None else {}
