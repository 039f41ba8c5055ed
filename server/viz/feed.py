"""The one place where the run manager's reader thread hands data to the 3-D view.

``post_*`` are called from the host's reader thread for every block, status and event; they only
append to bounded deques under a lock held for microseconds, so the run (and its writer) never
waits for the view. The view's own thread ``take``\\ s everything at its frame rate. When the
view falls behind, the oldest blocks are dropped and counted: the view is never the record.
"""

from __future__ import annotations

import threading
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np

MAX_BLOCKS = 256  # ~2.5 s of 10 ms blocks at 1 kHz: more than a view frame ever needs


@dataclass
class Batch:
    """What arrived since the last take."""

    run_id: int | None
    blocks: list[np.ndarray] = field(default_factory=list)
    status: dict[str, Any] | None = None
    events: list[dict[str, Any]] = field(default_factory=list)
    done: dict[str, Any] | None = None
    dropped: int = 0


class SceneFeed:
    """Bounded, thread-safe inbox: many posts from the reader thread, one taker (the view)."""

    def __init__(self, max_blocks: int = MAX_BLOCKS) -> None:
        self._lock = threading.Lock()
        self._blocks: deque[np.ndarray] = deque(maxlen=max_blocks)
        self._events: deque[dict[str, Any]] = deque(maxlen=64)
        self._status: dict[str, Any] | None = None
        self._done: dict[str, Any] | None = None
        self._run_id: int | None = None
        self._dropped = 0
        self.posted_blocks = 0

    def _switch(self, run_id: int) -> None:
        if run_id != self._run_id:
            self._run_id = run_id
            self._blocks.clear()
            self._events.clear()
            self._status = None
            self._done = None

    # -- producer side (reader thread) ------------------------------------------------------
    def post_samples(self, run_id: int, block: np.ndarray) -> None:
        with self._lock:
            self._switch(run_id)
            if len(self._blocks) == self._blocks.maxlen:
                self._dropped += 1
            self._blocks.append(block)
            self.posted_blocks += 1

    def post_status(self, run_id: int, status: dict[str, Any]) -> None:
        with self._lock:
            self._switch(run_id)
            self._status = status

    def post_event(self, run_id: int, event: dict[str, Any]) -> None:
        with self._lock:
            self._switch(run_id)
            self._events.append(event)

    def post_done(self, run_id: int, done: dict[str, Any]) -> None:
        with self._lock:
            self._switch(run_id)
            self._done = done

    # -- consumer side (the view's thread) -----------------------------------------------------
    def take(self) -> Batch:
        with self._lock:
            batch = Batch(
                self._run_id,
                list(self._blocks),
                self._status,
                list(self._events),
                self._done,
                self._dropped,
            )
            self._blocks.clear()
            self._events.clear()
            self._status = None
            self._done = None
            self._dropped = 0
        return batch
