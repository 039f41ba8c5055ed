"""The sample writer: one thread per live run, committing samples, cycles and events every ~100 ms.

Batching is what lets SQLite keep up with 1 kHz × all channels (one compressed block per commit,
not one row per tick). A run without a fatigue section stores every recorded row and counts its
cycles here (:class:`engine.cycles.CycleCounter`); a fatigue run's engine process ships only the
rows of its logged cycles, with the summary of every cycle (:class:`ShippedCycles` tallies them).
Everything committed is durable (WAL, synchronous=FULL): a crash loses at
most the last commit interval, never a committed block.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from collections.abc import Callable
from dataclasses import asdict
from datetime import UTC, datetime
from typing import Any, Protocol

import numpy as np
from sqlalchemy import update
from sqlalchemy.orm import Session, sessionmaker

from engine.commands import Program
from engine.cycles import CycleCounter, CycleRecord
from engine.profile import Profile

from ..db.models import Cycle, Event
from ..store import runs as run_store
from ..store import samples as sample_store

log = logging.getLogger(__name__)


class CycleTally(Protocol):
    """Cycles done and the target of a live run, for progress and the run record."""

    @property
    def done(self) -> int: ...

    target: int

    def feed(self, block: np.ndarray) -> list[CycleRecord]: ...


class ShippedCycles:
    """The tally of a fatigue run: its cycles are counted in the engine process (the stored rows
    are not every tick), so :meth:`feed` counts nothing and :meth:`note` takes the shipped ones.

    Args:
        channel: the cycled channel (its count is the run's).
        target: the cycles target, else the runout.
    """

    def __init__(self, channel: str, target: int) -> None:
        self.channel, self.target = channel, target
        self.done = 0

    def feed(self, block: np.ndarray) -> list[CycleRecord]:
        return []

    def note(self, cycles: list[dict[str, Any]]) -> None:
        for c in cycles:
            if c["channel"] == self.channel:
                self.done = max(self.done, int(c["cycle"]))


def counter_for(profile: Profile, program: Program) -> CycleTally:
    """A CycleCounter on the stored rows, or the shipped tally of a fatigue run."""
    f = profile.fatigue
    if f is None:
        return CycleCounter(program)
    return ShippedCycles(f.channel, f.cycles_target or f.runout_cycles)


class SampleWriter:
    """Consumes the engine's messages for one run and stores them."""

    def __init__(
        self,
        run_id: int,
        sessions: sessionmaker[Session],
        counter: CycleTally,
        *,
        commit_interval_s: float,
        on_finished: Callable[[dict[str, Any]], None],
    ) -> None:
        self.run_id = run_id
        self._sessions = sessions
        self._counter = counter
        self._interval = commit_interval_s
        self._on_finished = on_finished
        self._q: queue.SimpleQueue[tuple[str, Any]] = queue.SimpleQueue()
        self._seq = 0
        self.rows = 0
        self.state = "armed"
        self.status: dict[str, Any] = {}
        self._committed: dict[str, Any] | None = None  # the status the last commit wrote
        self.commits = 0
        self._thread = threading.Thread(target=self._run, name=f"writer-{run_id}", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def join(self, timeout: float | None = None) -> None:
        self._thread.join(timeout)

    # producer side (the host reader thread) — never blocks
    def put(self, kind: str, payload: Any) -> None:
        self._q.put((kind, payload))

    def _run(self) -> None:
        done: dict[str, Any] | None = None
        while done is None:
            deadline = time.monotonic() + self._interval
            blocks: list[np.ndarray] = []
            events: list[dict[str, Any]] = []
            cycles: list[dict[str, Any]] = []
            waveforms: list[int] = []
            while done is None:
                timeout = deadline - time.monotonic()
                if timeout <= 0:
                    break
                try:
                    kind, payload = self._q.get(timeout=timeout)
                except queue.Empty:
                    break
                if kind == "samples":
                    blocks.append(payload)
                elif kind == "event":
                    events.append(payload)
                elif kind == "cycles":
                    cycles.extend(payload)
                elif kind == "waveforms":
                    waveforms.extend(payload)
                elif kind == "status":
                    self.status = payload
                    self.state = payload.get("state", self.state)
                elif kind == "done":
                    done = payload
            try:
                self._commit(blocks, events, cycles, waveforms)
            except Exception:
                log.exception("run %s: sample commit failed", self.run_id)
                done = {"end_state": "fault", "end_reason": "console: storing samples failed"}
        self._on_finished(done)

    def _commit(
        self,
        blocks: list[np.ndarray],
        events: list[dict[str, Any]],
        cycles: list[dict[str, Any]] | None = None,
        waveforms: list[int] | None = None,
    ) -> None:
        cycles, waveforms = cycles or [], waveforms or []
        quiet = not blocks and not events and not cycles and not waveforms
        if quiet and self.commits and self.status is self._committed:
            return  # nothing new since the last commit
        with self._sessions() as s:
            if blocks:
                block = np.concatenate(blocks) if len(blocks) > 1 else blocks[0]
                sample_store.add_block(s, self.run_id, self._seq, self.rows, block)
                self._seq += 1
                self.rows += int(block.shape[0])
                cycles = [asdict(c) for c in self._counter.feed(block)] + cycles
            if isinstance(self._counter, ShippedCycles):
                self._counter.note(cycles)
            for c in cycles:
                s.add(Cycle(run_id=self.run_id, **c))
            if waveforms and isinstance(self._counter, ShippedCycles):
                s.flush()
                s.execute(
                    update(Cycle)
                    .where(
                        Cycle.run_id == self.run_id,
                        Cycle.channel == self._counter.channel,
                        Cycle.cycle.in_(waveforms),
                    )
                    .values(waveform=True)
                )
            for e in events:
                s.add(
                    Event(
                        run_id=self.run_id,
                        t=float(e.get("t", 0.0)),
                        at=datetime.now(UTC),
                        kind=str(e.get("kind", "")),
                        message=str(e.get("message", "")),
                        data=e.get("data") or {},
                    )
                )
            live: dict[str, Any] = {}
            if self.state in run_store.HOLDING:
                # the end state is written once, with the summary, by finish_run: a reader never
                # sees a run "finished" without its figures
                live["state"] = self.state
            run_store.set_fields(
                s,
                self.run_id,
                rows=self.rows,
                cycles_done=self._counter.done,
                duration_s=float(self.status.get("program_time_s", 0.0)),
                missed_deadlines=int(self.status.get("missed", 0)),
                **live,
            )
            s.commit()
        self.commits += 1
        self._committed = self.status
