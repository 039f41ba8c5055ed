"""The server side of the engine process: spawn it, send commands, dispatch what comes back.

One reader thread per live run turns the engine's messages into callbacks (the sample writer, the
live hub, the run manager). A callback must be quick; none of them can reach back into the
engine process, so a slow consumer never stalls the control loop.
"""

from __future__ import annotations

import logging
import multiprocessing as mp
import os
import queue
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import child
from .protocol import RunSpec

log = logging.getLogger(__name__)

_CTX = mp.get_context("spawn")  # never fork a process that runs uvicorn's threads
# The engine process's numpy runs its BLAS on one thread: its linear algebra is 6×6 (the compiled
# kernels do the rest), and OpenBLAS's worker threads, idle, spin on the core the web server
# needs (an unpinned loop's CPU time ran ~50 µs a tick above its wall time; bench_hosting,
# four alternating pairs: the loaded p99 lateness 170-220 → 130-180 µs). OpenBLAS reads this at
# load, so it must be in the environment at spawn; a value the operator set stays.
CHILD_ENVIRONMENT = {"OPENBLAS_NUM_THREADS": "1"}
READY_TIMEOUT_S = 60.0
DEAD_POLL_S = 0.5


@dataclass(frozen=True)
class HostCallbacks:
    on_samples: Callable[[np.ndarray], None]
    on_event: Callable[[dict[str, Any]], None]
    on_status: Callable[[dict[str, Any]], None]
    on_done: Callable[[dict[str, Any]], None]
    # fatigue runs: the live view's rows and the per-cycle summaries (see protocol.py)
    on_live: Callable[[np.ndarray], None] | None = None
    on_cycles: Callable[[list[dict[str, Any]]], None] | None = None
    on_waveforms: Callable[[list[int]], None] | None = None
    on_checkpoint: Callable[[dict[str, Any]], None] | None = None  # runs with checkpoints


class EngineHost:
    """One engine process running one test run."""

    def __init__(self, spec: RunSpec, callbacks: HostCallbacks) -> None:
        self.spec = spec
        self._cb = callbacks
        self._commands: Any = _CTX.Queue()
        self._out: Any = _CTX.Queue()
        self._process = _CTX.Process(
            target=child.main,
            args=(spec, self._commands, self._out),
            name="hexatest-engine",
            daemon=True,
        )
        self._reader: threading.Thread | None = None
        self.finished = threading.Event()
        self.ready = threading.Event()
        self.error: str | None = None

    def start(self) -> None:
        """Spawn the engine process and wait until its run is built and armed.

        Raises:
            RuntimeError: the engine could not build the run (the message says why).
        """
        for name, value in CHILD_ENVIRONMENT.items():  # inherited at spawn (see above)
            os.environ.setdefault(name, value)
        self._process.start()
        self._reader = threading.Thread(target=self._read, name="hexatest-host-reader", daemon=True)
        self._reader.start()
        if not self.ready.wait(READY_TIMEOUT_S) or self.error is not None:
            self.kill()
            raise RuntimeError(self.error or "engine process did not start")

    def send(self, command: str) -> None:
        self._commands.put(command)

    def kill(self) -> None:
        if self._process.is_alive():
            self._process.kill()
        self._process.join(5)

    def _read(self) -> None:
        done = False
        try:
            while not done:
                try:
                    kind, payload = self._out.get(timeout=DEAD_POLL_S)
                except queue.Empty:
                    if not self._process.is_alive():
                        self._engine_died()
                        return
                    continue
                done = self._dispatch(kind, payload)
        except Exception:  # a callback failed: record it, never leave the run dangling
            log.exception("engine host reader failed")
            self._cb.on_done({"end_state": "fault", "end_reason": "console: host reader failed"})
        finally:
            self.finished.set()
            self.ready.set()
            self._process.join(5)

    def _dispatch(self, kind: str, payload: Any) -> bool:
        if kind == "samples":
            self._cb.on_samples(payload)
        elif kind == "live":
            if self._cb.on_live is not None:
                self._cb.on_live(payload)
        elif kind == "cycles":
            if self._cb.on_cycles is not None:
                self._cb.on_cycles(payload)
        elif kind == "waveforms":
            if self._cb.on_waveforms is not None:
                self._cb.on_waveforms(payload)
        elif kind == "checkpoint":
            if self._cb.on_checkpoint is not None:
                self._cb.on_checkpoint(payload)
        elif kind == "event":
            self._cb.on_event(payload)
        elif kind == "status":
            self._cb.on_status(payload)
        elif kind == "ready":
            self.ready.set()
        elif kind == "error":
            self.error = payload["message"]
            self.ready.set()
            return True
        elif kind == "done":
            self._cb.on_done(payload)
            return True
        return False

    def _engine_died(self) -> None:
        code = self._process.exitcode
        self.error = self.error or f"engine process exited with code {code}"
        if self.ready.is_set():
            lost = {"end_state": "fault", "end_reason": f"fault: {self.error}", "engine_lost": True}
            self._cb.on_done(lost)
