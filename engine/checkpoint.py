"""Checkpoints of a run: the loop's whole state at a tick boundary, to resume it after a crash.

A long fatigue test must survive the console: :meth:`engine.runloop.RunLoop.checkpoint` takes a
snapshot between two ticks (on every state change and every ``checkpoint_interval_s``), and a
fresh loop built from the same run description continues from it
(:meth:`~engine.runloop.RunLoop.restore`) tick for tick as if nothing had happened: counters,
program time and segment, controller and estimator state (integrators, filters, RLS covariance),
limit latches, the end-of-test monitor's stable cycle, the compensation's corrections, and — on
the simulated machine — the plant and the specimen (Masing memory, rainflow stack, Miner damage),
even the sensors' noise stream.

What is pickled is the loop's state attributes (the objects they reach, shared references kept);
the queues, thread, pacer, recorder and tick hook are left out and the fresh loop's kept: they
belong to the process, not the run. A numpy view stays a view of the same array: the state
arrays of the compiled kernels are rows of one buffer each (``self._theta = self._state[THETA]``),
which plain pickling would copy apart. Bulky objects that can be rebuilt pickle as their recipe:
:class:`~engine.dynamics.PlatformDynamics` as its inertia and geometry (Pinocchio's model and
work data were 400 kB of a snapshot), the load cells' pre-drawn noise as the RNG state it was
drawn from, the monitor's and compensation's records for the caller not at all. A snapshot of
an HCF run is ~40 kB and ~0.5 ms.

A machine that cannot be pickled (the CAN machine holds a bus and its threads) raises
:class:`CheckpointError`; its runs cannot be resumed (the loop says so in an event once).

A checkpoint is only as trustworthy as the database it comes from: unpickling runs code named in
the data, so checkpoints must come from this console's own storage, never from a user upload.
"""

from __future__ import annotations

import io
import math
import pickle
import queue
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import EngineError
from .events import Event
from .states import LIVE

if TYPE_CHECKING:
    from .runloop import RunLoop

FORMAT = 7  # bump when the snapshot's layout changes: an old checkpoint is refused, not misread
# Not part of a run's state: the process's plumbing around the loop.
_PLUMBING = frozenset(
    {"commands", "events", "checkpointer", "pacer", "recorder", "on_tick", "_thread", "_sampler"}
)


class CheckpointError(EngineError):
    """A snapshot could not be taken, or a checkpoint cannot be restored on this loop."""


@dataclass(frozen=True, slots=True)
class Checkpoint:
    """One snapshot of a loop, as it leaves the worker thread.

    Attributes:
        rows: rows the recorder had handed over when it was taken (the rows it covers).
        program_time_s: the program's time then.
        state: the run state then.
        blob: the pickled state (:func:`snapshot`); None if it could not be taken.
        error: why it could not (then ``blob`` is None).
    """

    rows: int
    program_time_s: float
    state: str
    blob: bytes | None
    error: str = ""


def _state(loop: RunLoop) -> dict[str, Any]:
    return {k: v for k, v in vars(loop).items() if k not in _PLUMBING}


def _view(root: np.ndarray, layout: tuple[Any, ...], writeable: bool) -> np.ndarray:
    """A view into ``root`` with layout (shape, dtype, byte offset, strides)."""
    shape, dtype, offset, strides = layout
    out: np.ndarray = np.ndarray(shape, dtype, buffer=root, offset=offset, strides=strides)
    out.flags.writeable = writeable
    return out


def _root(arr: np.ndarray) -> np.ndarray:
    while isinstance(arr.base, np.ndarray):
        arr = arr.base
    return arr


class _Pickler(pickle.Pickler):
    def reducer_override(self, obj: Any) -> Any:
        if type(obj) is not np.ndarray or not isinstance(obj.base, np.ndarray):
            return NotImplemented  # not a view: pickled as usual (once, by identity)
        root = _root(obj)
        if not root.flags.c_contiguous:
            return NotImplemented  # cannot be a buffer: a copy (none in the engine's state)
        offset = obj.__array_interface__["data"][0] - root.__array_interface__["data"][0]
        layout = (obj.shape, obj.dtype, offset, obj.strides)
        return _view, (root, layout, bool(obj.flags.writeable))


def snapshot(loop: RunLoop) -> bytes:
    """The loop's state as bytes (call between ticks, from the loop's thread).

    Raises:
        CheckpointError: something in the state cannot be pickled (e.g. a CAN bus).
    """
    buf = io.BytesIO()
    try:
        _Pickler(buf, protocol=5).dump((FORMAT, _state(loop)))
    except (pickle.PicklingError, TypeError, AttributeError) as err:
        raise CheckpointError(f"the run's state cannot be saved: {err}") from err
    return buf.getvalue()


def restore(loop: RunLoop, blob: bytes) -> None:
    """Put a snapshot's state into ``loop`` (freshly built from the same run description).

    Raises:
        CheckpointError: the bytes are not a checkpoint of this format, or do not fit the loop.
    """
    try:
        fmt, state = pickle.loads(blob)
    except Exception as err:  # a corrupt or foreign blob: refuse it, never half-restore
        msg = f"the checkpoint cannot be read: {type(err).__name__}: {err}"
        raise CheckpointError(msg) from err
    if fmt != FORMAT:
        raise CheckpointError(f"checkpoint format {fmt}; this version reads format {FORMAT}")
    missing = sorted(set(_state(loop)) - set(state))
    if missing:
        raise CheckpointError(f"the checkpoint lacks {', '.join(missing)}: another version's")
    vars(loop).update(state)


class Checkpointer:
    """When a loop takes its snapshots, and where they go (the loop's thread calls it).

    A snapshot is due after every state change and ``interval_s`` (wall clock) after the last;
    it is taken at the end of a tick, after the recorder has handed over its rows, so the rows
    up to :attr:`Checkpoint.rows` are exactly what the snapshot has seen. The first failure
    (a machine that cannot be saved) stops checkpointing for the run, with one event.

    Args:
        interval_s: the longest time between two snapshots.
        clock: the wall clock (seconds, monotonic).
    """

    def __init__(self, interval_s: float, clock: Callable[[], float] = time.monotonic) -> None:
        if not interval_s > 0:
            raise ValueError(f"checkpoint interval must be > 0 s, got {interval_s}")
        self.interval_s = interval_s
        self.clock = clock
        self.out: queue.SimpleQueue[Checkpoint] = queue.SimpleQueue()
        self.due = True
        self.taken = 0
        self._last = -math.inf
        self._broken = False

    def after_tick(self, loop: RunLoop) -> None:
        if self._broken or loop.state not in LIVE:
            return
        now = self.clock()
        if not self.due and now - self._last < self.interval_s:
            return
        loop.recorder.flush()
        rows, t, state = loop.recorder.rows_written, loop.program_time_s, str(loop.state)
        try:
            blob = snapshot(loop)
        except CheckpointError as err:
            self._broken = True
            self.out.put(Checkpoint(rows, t, state, None, str(err)))
            msg = f"checkpoints unavailable, this run cannot be resumed after a crash: {err}"
            loop.events.put(Event(loop.record_time_s, "checkpoint", msg, {"error": str(err)}))
            return
        self.out.put(Checkpoint(rows, t, state, blob))
        self.due, self._last = False, now
        self.taken += 1
