"""The sample writer: one thread per live run, committing samples, cycles and events every ~100 ms.

Batching is what lets SQLite keep up with 1 kHz × all channels (one compressed block per commit,
not one row per tick). A run without a fatigue section stores every recorded row and counts its
cycles here (:class:`engine.cycles.CycleCounter`); a fatigue run's engine process ships only the
rows of its logged cycles, with the summary of every cycle (:class:`ShippedCycles` tallies them).
Everything committed is durable (WAL, synchronous=FULL): a crash loses at
most the last commit interval, never a committed block.

A run with checkpoints (a fatigue run, :mod:`engine.checkpoint`) is *gated*: its sample blocks,
cycles and waveform flags are held back until the checkpoint that covers them arrives, and all
go into one transaction with it. The stored data then always end where the stored checkpoint
does, and a run resumed from it after a crash repeats no cycle and skips none (a crash loses at
most the checkpoint interval, uncommitted). Events are never held (a trip must be on record at
once). Should checkpoints stop coming (``max_hold_s``), the held data are committed anyway and
the checkpoint is discarded: data before resumability.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict
from datetime import UTC, datetime
from typing import Any, Protocol

import numpy as np
from sqlalchemy.orm import Session, sessionmaker

from engine.commands import Program
from engine.cycles import CycleCounter, CycleRecord
from engine.profile import Profile

from ..db.models import Event
from ..store import checkpoints as checkpoint_store
from ..store import cycles as cycle_store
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

    def __init__(self, channel: str, target: int, done: int = 0) -> None:
        self.channel, self.target = channel, target
        self.done = done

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
        gated: bool = False,
        max_hold_s: float = 60.0,
        first_seq: int = 0,
        first_row: int = 0,
    ) -> None:
        self.run_id = run_id
        self._sessions = sessions
        self._counter = counter
        self._interval = commit_interval_s
        self._on_finished = on_finished
        self._q: queue.SimpleQueue[tuple[str, Any]] = queue.SimpleQueue()
        self._seq = first_seq  # a resumed run appends after what its checkpoint covers
        self.rows = first_row
        self._gated = gated
        self._max_hold_s = max_hold_s
        self._held = _Held()
        # the open cycle block per channel (a resumed run's is loaded from the database)
        self._cycles = cycle_store.Appender(run_id)
        self.checkpoints = 0  # committed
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
            checkpoint: dict[str, Any] | None = None
            lapsed = False
            # a gated run's data wait in self._held for their checkpoint
            data = self._held if self._gated else _Held(blocks, cycles, waveforms)
            while done is None:
                timeout = deadline - time.monotonic()
                if timeout <= 0:
                    break
                try:
                    kind, payload = self._q.get(timeout=timeout)
                except queue.Empty:
                    break
                if kind == "samples":
                    data.add(blocks=[payload])
                elif kind == "event":
                    events.append(payload)
                elif kind == "cycles":
                    data.add(cycles=payload)
                elif kind == "waveforms":
                    data.add(waveforms=payload)
                elif kind == "checkpoint":
                    if "error" in payload:  # cannot be taken: commit as an ungated run
                        self._gated = False
                    else:
                        checkpoint = payload
                    self._held.move_to(blocks, cycles, waveforms)
                    data = self._held if self._gated else _Held(blocks, cycles, waveforms)
                elif kind == "status":
                    self.status = payload
                    self.state = payload.get("state", self.state)
                elif kind == "done":
                    done = self._lost(payload, pending=checkpoint is not None)
            if done is not None or self._held.age() > self._max_hold_s:
                lapsed = done is None and bool(self._held)
                self._held.move_to(blocks, cycles, waveforms)
            if lapsed:
                msg = (
                    f"no checkpoint for {self._max_hold_s:.0f} s: data committed without one, "
                    "the stored checkpoint is discarded (no resume until the next)"
                )
                events.append({"t": 0.0, "kind": "checkpoint", "message": msg, "data": {}})
            try:
                self._commit(blocks, events, cycles, waveforms, checkpoint, discard=lapsed)
            except Exception:
                log.exception("run %s: sample commit failed", self.run_id)
                done = {"end_state": "fault", "end_reason": "console: storing samples failed"}
        self._on_finished(done)

    def _lost(self, done: dict[str, Any], *, pending: bool) -> dict[str, Any]:
        """The engine process died: a gated run with a committed checkpoint is interrupted,
        not ended — what came after its checkpoint is dropped (it was never committed), so a
        recovery continues exactly where the stored data end."""
        if not (done.get("engine_lost") and self._gated and (self.checkpoints or pending)):
            return done
        self._held = _Held()
        reason = (
            f"interrupted: {done.get('end_reason', 'the engine process died')}; "
            "resumable from its last checkpoint"
        )
        return {**done, "end_state": "interrupted", "end_reason": reason}

    def _commit(
        self,
        blocks: list[np.ndarray],
        events: list[dict[str, Any]],
        cycles: list[dict[str, Any]] | None = None,
        waveforms: list[int] | None = None,
        checkpoint: dict[str, Any] | None = None,
        *,
        discard: bool = False,
    ) -> None:
        cycles, waveforms = cycles or [], waveforms or []
        quiet = not blocks and not events and not cycles and not waveforms and not checkpoint
        if quiet and not discard and self.commits and self.status is self._committed:
            return  # nothing new since the last commit
        try:
            self._store(blocks, events, cycles, waveforms, checkpoint, discard=discard)
        except Exception:
            self._cycles.rolled_back()  # the open blocks stay as the database has them
            raise
        self._cycles.committed()
        self.commits += 1
        self.checkpoints += checkpoint is not None
        self._committed = self.status

    def _store(
        self,
        blocks: list[np.ndarray],
        events: list[dict[str, Any]],
        cycles: list[dict[str, Any]],
        waveforms: list[int],
        checkpoint: dict[str, Any] | None,
        *,
        discard: bool,
    ) -> None:
        """One transaction: the blocks, cycles, flags, events, checkpoint and run fields."""
        with self._sessions() as s:
            if blocks:
                block = np.concatenate(blocks) if len(blocks) > 1 else blocks[0]
                sample_store.add_block(s, self.run_id, self._seq, self.rows, block)
                self._seq += 1
                self.rows += int(block.shape[0])
                cycles = [asdict(c) for c in self._counter.feed(block)] + cycles
            if isinstance(self._counter, ShippedCycles):
                self._counter.note(cycles)
            # rewrites each channel's open block (and starts the next when it is full); the
            # blocks commit with the checkpoint in this transaction, like the sample blocks
            self._cycles.add(s, cycles)
            if waveforms and isinstance(self._counter, ShippedCycles):
                self._cycles.flag(s, self._counter.channel, waveforms)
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
            if checkpoint is not None:
                checkpoint_store.save(
                    s, self.run_id, checkpoint, rows=self.rows, next_seq=self._seq
                )
            elif discard:
                checkpoint_store.discard(s, self.run_id)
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


class _Held:
    """Sample blocks, cycles and waveform flags not yet committed (in arrival order)."""

    def __init__(
        self,
        blocks: list[np.ndarray] | None = None,
        cycles: list[dict[str, Any]] | None = None,
        waveforms: list[int] | None = None,
    ) -> None:
        self.blocks = [] if blocks is None else blocks
        self.cycles = [] if cycles is None else cycles
        self.waveforms = [] if waveforms is None else waveforms
        self._since: float | None = None

    def __bool__(self) -> bool:
        return bool(self.blocks or self.cycles or self.waveforms)

    def add(
        self,
        *,
        blocks: Sequence[np.ndarray] = (),
        cycles: Sequence[dict[str, Any]] = (),
        waveforms: Sequence[int] = (),
    ) -> None:
        if self._since is None:
            self._since = time.monotonic()
        self.blocks.extend(blocks)
        self.cycles.extend(cycles)
        self.waveforms.extend(waveforms)

    def age(self) -> float:
        return 0.0 if self._since is None else time.monotonic() - self._since

    def move_to(
        self, blocks: list[np.ndarray], cycles: list[dict[str, Any]], waveforms: list[int]
    ) -> None:
        """Append everything held to the given lists and empty the hold."""
        blocks.extend(self.blocks)
        cycles.extend(self.cycles)
        waveforms.extend(self.waveforms)
        self.blocks, self.cycles, self.waveforms, self._since = [], [], [], None
