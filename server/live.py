"""Live data to browsers and scripts: decimated frames at ≥ 30 Hz, never blocking the producer.

The host's reader thread hands every sample block to :class:`FrameBuilder`, which batches the
rows since the last frame (decimated to ``sample_hz``) and emits a frame dict every
``1/frame_hz`` s. :class:`Hub` fans frames and events out to subscribers, each with a bounded
queue (:class:`Mailbox`) filled from the producer thread through ``call_soon_threadsafe``; a full
queue drops its oldest frame (the subscriber is told how many it missed), so a slow client only
loses its own frames, and never an event.
"""

from __future__ import annotations

import asyncio
import itertools
import json
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from engine import channels as ch

LIVE_GROUPS = ("cmd", "meas", "disp", "kest", "kp", "leg_force")
LIVE_CHANNELS = ("t", *(n for n in ch.NAMES if n.rsplit("_", 1)[0] in LIVE_GROUPS), "state")
_LIVE_IDX = [ch.INDEX[n] for n in LIVE_CHANNELS]


def _finite(values: np.ndarray) -> list[float | None]:
    return [None if not np.isfinite(v) else float(v) for v in values]


class FrameBuilder:
    """Batches sample rows into frames (decimated), one per 1/frame_hz seconds of wall time."""

    def __init__(
        self,
        emit: Callable[[dict[str, Any]], None],
        *,
        rate_hz: float,
        frame_hz: float = 30.0,
        sample_hz: float = 200.0,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self._emit = emit
        self._stride = max(1, round(rate_hz / sample_hz))
        self._period = 1.0 / frame_hz
        self._clock = clock
        self._pending: list[np.ndarray] = []
        self._row = 0
        self._last = -1e9
        self.status: dict[str, Any] = {}

    def add(self, block: np.ndarray) -> None:
        start = (-self._row) % self._stride
        self._row += block.shape[0]
        picked = block[start :: self._stride][:, _LIVE_IDX]
        if picked.size:
            self._pending.append(picked)
        now = self._clock()
        if now - self._last >= self._period * 0.75:  # blocks come every ~10 ms
            self.flush(now)

    def flush(self, now: float | None = None) -> None:
        self._last = self._clock() if now is None else now
        rows = np.concatenate(self._pending) if self._pending else np.empty((0, len(_LIVE_IDX)))
        self._pending = []
        self._emit(
            {
                "type": "frame",
                "status": self.status,
                "n": int(rows.shape[0]),
                "samples": {name: _finite(rows[:, j]) for j, name in enumerate(LIVE_CHANNELS)},
            }
        )


@dataclass(frozen=True, slots=True)
class Message:
    """A live message and its JSON text, serialised once for every subscriber."""

    data: dict[str, Any]
    text: str


class Mailbox:
    """A subscriber's bounded queue; used on its event loop only. Full, it drops its oldest
    *frame*: events (faults, trips, state changes) and ``done`` are kept while there is a frame
    to drop, so a slow client loses samples, never the news."""

    def __init__(self, maxsize: int) -> None:
        self._items: deque[Message] = deque()
        self._max = maxsize
        self._ready = asyncio.Event()

    def qsize(self) -> int:
        return len(self._items)

    def full(self) -> bool:
        return len(self._items) >= self._max

    def put(self, message: Message) -> bool:
        """Queue ``message``; False if a message had to be dropped for it."""
        dropped = self.full()
        if dropped:
            frame = next((m for m in self._items if m.data.get("type") == "frame"), None)
            if frame is not None:
                self._items.remove(frame)
            else:
                self._items.popleft()
        self._items.append(message)
        self._ready.set()
        return not dropped

    def get_nowait(self) -> Message:
        if not self._items:
            raise asyncio.QueueEmpty
        return self._items.popleft()

    async def get(self) -> Message:
        while not self._items:
            self._ready.clear()
            await self._ready.wait()
        return self._items.popleft()


@dataclass
class Subscriber:
    queue: Mailbox
    loop: asyncio.AbstractEventLoop
    run_id: int | None
    dropped: int = 0
    id: int = field(default=0)


class Hub:
    """Publish/subscribe for live messages (frames, events, state); thread-safe publish."""

    def __init__(self, max_queue: int = 64) -> None:
        self._subs: dict[int, Subscriber] = {}
        self._lock = threading.Lock()
        self._ids = itertools.count(1)
        self._max = max_queue
        self.published = 0

    @property
    def clients(self) -> int:
        return len(self._subs)

    def subscribe(self, run_id: int | None = None, max_queue: int | None = None) -> Subscriber:
        """A new subscriber on the calling event loop (``run_id`` None: whatever run is live;
        ``max_queue``: its queue's bound, the hub's by default)."""
        sub = Subscriber(Mailbox(max_queue or self._max), asyncio.get_running_loop(), run_id)
        with self._lock:
            sub.id = next(self._ids)
            self._subs[sub.id] = sub
        return sub

    def unsubscribe(self, sub: Subscriber) -> None:
        with self._lock:
            self._subs.pop(sub.id, None)

    def publish(self, run_id: int, data: dict[str, Any]) -> None:
        """From any thread; never blocks. Serialises once, whatever the number of subscribers."""
        data = {**data, "run_id": run_id}
        message = Message(data, json.dumps(data, separators=(",", ":")))
        self.published += 1
        with self._lock:
            subs = list(self._subs.values())
        for sub in subs:
            if sub.run_id is not None and sub.run_id != run_id:
                continue
            try:
                sub.loop.call_soon_threadsafe(self._put, sub, message)
            except RuntimeError:  # its loop is closed: the client is gone
                self.unsubscribe(sub)

    @staticmethod
    def _put(sub: Subscriber, message: Message) -> None:
        if not sub.queue.put(message):
            sub.dropped += 1
