"""The engine process: builds one run from a RunSpec, runs it, forwards what comes out.

The control loop runs in the engine's worker thread; this process's main thread only moves
commands in and messages out (it sleeps on the command queue between forwards, so it holds the
GIL for microseconds per forward). Nothing here imports the server's web or database layers.
"""

from __future__ import annotations

import multiprocessing
import multiprocessing.queues
import os
import pickle
import queue
import sys
import time
from dataclasses import asdict
from typing import Any

import numpy as np

from engine.build import build_machine, build_run
from engine.checkpoint import Checkpoint, Checkpointer
from engine.estimator import warm_up_filtered_cells
from engine.fatigue import WaveformLog
from engine.pacing import Backpressure, Pacer
from engine.profile import profile_from_dict
from engine.recorder import SampleRecorder
from engine.runloop import RunLoop

from .lateness import MeasuredWallClock
from .protocol import RunSpec, live_stride

FORWARD_S = 0.01
FAST_SWITCH_INTERVAL_S = 0.0005
FAST_BLOCK_ROWS = 250
FAST_MAX_BACKLOG_BLOCKS = 8  # fast pacing: ~2,000 rows ahead of the forwarder at most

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
        if spec.resume is not None:  # a crashed run: its own state, not a fresh start
            loop.restore(spec.resume.loop)
            if log is not None and spec.resume.log is not None:
                log = pickle.loads(spec.resume.log)
    except Exception as err:
        out.put(("error", {"message": f"{type(err).__name__}: {err}"}))
        return
    _warm_up(spec)
    scheduling = (
        realtime_priority(spec.rt_priority) if spec.pacing == "realtime" else "normal (fast pacing)"
    )
    if spec.pacing == "fast":
        # The loop never sleeps: each time this thread releases the GIL (a queue, a lock, a
        # numpy copy) it waits for the loop to drop it, by default after 5 ms.
        sys.setswitchinterval(FAST_SWITCH_INTERVAL_S)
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
    # through the console is tick for tick the run `hexatest simulate` makes (same seed). A
    # resumed run goes on in the state it was saved in.
    if spec.resume is None:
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
    a run stays tick for tick reproducible. For a CAN machine whose drives send filtered cells
    the scratch plant is the resolved one (its estimator takes the previous timing, as the CAN
    run's does) and the filtered-cells kernel is called once.
    """
    machine_cfg = spec.machine
    if spec.can is not None and spec.can.filtered_cells:  # the drives' filtered cells
        machine_cfg = machine_cfg.resolved_plant()  # the previous timing's kernels
        warm_up_filtered_cells()
    machine = build_machine("sim", machine_cfg, specimen=spec.specimen, seed=spec.seed)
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
    # Fast pacing makes rows ~10× faster than the wall clock: small blocks would cost the
    # forwarder a GIL hand-over each (numpy releases it to copy a block of > 500 values, and
    # gets it back only when the loop drops it), and it fell seconds behind.
    rows = spec.block_rows if spec.pacing == "realtime" else max(spec.block_rows, FAST_BLOCK_ROWS)
    recorder = SampleRecorder(block_rows=rows, max_blocks=100_000)
    pacer: Pacer = (
        MeasuredWallClock(spec.machine.dt_s)
        if spec.pacing == "realtime"
        else Backpressure(recorder.blocks.qsize, FAST_MAX_BACKLOG_BLOCKS)
    )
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
    if spec.checkpoint_interval_s is not None:
        loop.checkpointer = Checkpointer(spec.checkpoint_interval_s)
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

    A checkpoint of the loop (:mod:`engine.checkpoint`) goes out once the rows it covers have:
    with the waveform log's state at that row, so a resumed run neither repeats nor skips one.
    """

    def __init__(
        self, loop: RunLoop, out: Queue[tuple[str, Any]], log: WaveformLog | None, stride: int
    ) -> None:
        self._loop, self._out, self._log, self._stride = loop, out, log, stride
        self._row = 0  # rows seen, for the live decimation's phase and the checkpoints
        self._pending: list[Checkpoint] = []

    def forward(self, *, final: bool = False) -> None:
        ckpts = self._loop.checkpointer
        while ckpts is not None:  # before the rows: a checkpoint's rows are already handed over
            try:
                self._pending.append(ckpts.out.get_nowait())
            except queue.Empty:
                break
        blocks = self._loop.recorder.drain()
        for block in _batches(blocks, self._pending, self._row):
            if self._log is None:
                self._out.put(("samples", block))
            else:
                self._fatigue(block)
            self._row += block.shape[0]
            self._checkpoints()
        self._checkpoints()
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

    def _checkpoints(self) -> None:
        while self._pending and self._pending[0].rows <= self._row:
            c = self._pending.pop(0)
            if c.blob is None:
                self._out.put(("checkpoint", {"error": c.error}))
                continue
            log = self._log
            payload = {
                "program_time_s": c.program_time_s,
                "state": c.state,
                "cycles_done": log.cycles_done if log is not None else 0,
                "loop": c.blob,
                "log": pickle.dumps(log, protocol=5) if log is not None else None,
            }
            self._out.put(("checkpoint", payload))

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
        live = block[start :: self._stride]
        if live.shape[0]:
            self._out.put(("live", live))


def _batches(blocks: list[np.ndarray], pending: list[Checkpoint], row: int) -> list[np.ndarray]:
    """The drained blocks joined into batches that end where a pending checkpoint's rows do
    (the recorder flushes before each snapshot, so those are block boundaries)."""
    cuts = [c.rows for c in pending]
    out: list[np.ndarray] = []
    run: list[np.ndarray] = []
    for block in blocks:
        run.append(block)
        row += block.shape[0]
        if cuts and row >= cuts[0]:
            out.append(np.concatenate(run) if len(run) > 1 else run[0])
            run = []
            cuts = [r for r in cuts if r > row]
    if run:
        out.append(np.concatenate(run) if len(run) > 1 else run[0])
    return out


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
