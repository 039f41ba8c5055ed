"""The sample writer: one thread per live run, committing samples, cycles and events every ~100 ms.

Batching is what lets SQLite keep up with 1 kHz × all channels (one compressed block per commit,
not one row per tick). Everything committed is durable (WAL, synchronous=FULL): a crash loses at
most the last commit interval, never a committed block.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from collections.abc import Callable
from datetime import UTC, datetime
from typing import Any

import numpy as np
from sqlalchemy.orm import Session, sessionmaker

from engine.cycles import CycleCounter

from ..db.models import Cycle, Event
from ..store import runs as run_store
from ..store import samples as sample_store

log = logging.getLogger(__name__)


class SampleWriter:
    """Consumes the engine's messages for one run and stores them."""

    def __init__(
        self,
        run_id: int,
        sessions: sessionmaker[Session],
        counter: CycleCounter,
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
                elif kind == "status":
                    self.status = payload
                    self.state = payload.get("state", self.state)
                elif kind == "done":
                    done = payload
            try:
                self._commit(blocks, events)
            except Exception:
                log.exception("run %s: sample commit failed", self.run_id)
                done = {"end_state": "fault", "end_reason": "console: storing samples failed"}
        self._on_finished(done)

    def _commit(self, blocks: list[np.ndarray], events: list[dict[str, Any]]) -> None:
        if not blocks and not events and self.commits and self.status is self._committed:
            return  # nothing new since the last commit
        with self._sessions() as s:
            if blocks:
                block = np.concatenate(blocks) if len(blocks) > 1 else blocks[0]
                sample_store.add_block(s, self.run_id, self._seq, self.rows, block)
                self._seq += 1
                self.rows += int(block.shape[0])
                for c in self._counter.feed(block):
                    s.add(
                        Cycle(
                            run_id=self.run_id,
                            channel=c.channel,
                            cycle=c.cycle,
                            t_start=c.t_start,
                            t_end=c.t_end,
                            peak=c.peak,
                            valley=c.valley,
                            cmd_peak=c.cmd_peak,
                            cmd_valley=c.cmd_valley,
                            disp_peak=c.disp_peak,
                            disp_valley=c.disp_valley,
                            stiffness=c.stiffness,
                            energy=c.energy,
                        )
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
