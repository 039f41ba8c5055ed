"""The run manager: one machine, at most one live run, every result stored.

It owns the engine host of the live run, its sample writer and its live frame builder, and is
the only place where a run changes state in the database outside the writer. Exactly one run may
hold the machine: a second start is refused (409) naming the holder — checked in this process
and in the database, so two consoles on one database cannot both start a run on one station.

A fatigue run takes checkpoints (:mod:`engine.checkpoint`, committed with the data they cover);
a run the console lost while it was live is ``interrupted``, and :meth:`RunManager.recover`
continues it from its checkpoint on the same station: same run, one continuous cycle count, an
``interruption`` event with the lost time on the record.
"""

from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass, field
from datetime import UTC, datetime
from typing import TYPE_CHECKING, Any, Protocol

from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session, sessionmaker

from engine.machine_config import MachineConfig

from ..errors import Conflict, NotFound, Unavailable
from ..host import EngineHost, HostCallbacks
from ..host.protocol import Resume, live_stride
from ..live import FrameBuilder, Hub
from ..store import audit
from ..store import checkpoints as checkpoint_store
from ..store import profiles as profile_store
from ..store import runs as run_store
from .finish import finish_run
from .spec import program_of, run_spec
from .writer import CycleTally, SampleWriter, ShippedCycles, counter_for

if TYPE_CHECKING:
    from engine.can import CanConfig  # python-can is imported only when a CAN kind runs

log = logging.getLogger(__name__)

STOP_WAIT_S = 10.0


class RunObserver(Protocol):
    """Something that watches the live run from the reader thread (e.g. the 3-D view).

    Every method is called on the host's reader thread and must return at once (post to a queue
    or buffer); the observer must never block, raise into or slow down the run.
    """

    def samples(self, run_id: int, block: Any) -> None: ...
    def status(self, run_id: int, status: dict[str, Any]) -> None: ...
    def event(self, run_id: int, event: dict[str, Any]) -> None: ...
    def done(self, run_id: int, done: dict[str, Any]) -> None: ...


@dataclass
class ActiveRun:
    run_id: int
    host: EngineHost
    writer: SampleWriter
    frames: FrameBuilder
    counter: CycleTally
    program_duration_s: float
    pacing: str
    # a fatigue run (channel, runout_cycles, cycles_target): its stored rows are the logged
    # cycles only (engine.fatigue.recording), its progress is cycles
    fatigue: dict[str, Any] | None = None
    started_wall: float = field(default_factory=time.monotonic)
    status: dict[str, Any] = field(default_factory=dict)
    finished: threading.Event = field(default_factory=threading.Event)


class RunManager:
    def __init__(
        self,
        *,
        station: str,
        machine: MachineConfig,
        sessions: sessionmaker[Session],
        hub: Hub,
        commit_interval_s: float = 0.1,
        checkpoint_interval_s: float = 5.0,
        frame_hz: float = 30.0,
        rt_priority: int = 50,
        observer: RunObserver | None = None,
        can: CanConfig | None = None,
    ) -> None:
        self.station = station
        self.machine = machine
        self._sessions = sessions
        self._hub = hub
        self._commit_interval = commit_interval_s
        self._checkpoint_interval = checkpoint_interval_s
        self._frame_hz = frame_hz
        self._rt_priority = rt_priority
        self._can = can
        self._observer = observer
        self._lock = threading.Lock()
        self.active: ActiveRun | None = None
        self._rows_done = 0  # committed by runs that have ended (since this console started)
        self._ticks_done = 0  # recorded by them (a fatigue run stores only its logged cycles)

    @property
    def samples_recorded(self) -> int:
        """Control ticks the engine recorded since this console started (stored or not)."""
        a = self.active
        live = int(a.status.get("rows", 0)) if a is not None and not a.finished.is_set() else 0
        return self._ticks_done + live

    @property
    def samples_stored(self) -> int:
        """Control ticks committed to the database since this console started."""
        a = self.active
        live = a.writer.rows if a is not None and not a.finished.is_set() else 0
        return self._rows_done + live

    # -- queries ---------------------------------------------------------------------------
    def live_status(self, run_id: int) -> dict[str, Any] | None:
        a = self.active
        if a is None or a.run_id != run_id or a.finished.is_set():
            return None  # ended: the database has the final word
        return progress(a)

    # -- start -----------------------------------------------------------------------------
    def start(self, run_id: int, actor: str) -> None:
        """Start a created run on this console's machine.

        Raises:
            NotFound: no such run.
            Conflict: the run is not startable, or another run holds the machine.
        """
        with self._lock:
            with self._sessions() as s:
                run = run_store.get(s, run_id)
                if run is None:
                    raise NotFound(f"run {run_id} not found")
                if run.state != "created":
                    raise Conflict(f"run {run_id} is {run.state}; only a created run can start")
                held = run_store.holder(s, run.station, exclude=run_id)
                if held is not None:  # whichever console holds it: the database knows
                    raise Conflict(
                        f"the machine of station {run.station!r} is held by run {held.id} "
                        f"({held.state})"
                    )
                self._check_machine(run, "start")
                document = _document(s, run)
                self._claim(s, run_id, actor, "run.start", started_at=datetime.now(UTC))
            self.active = self._launch(run, document)

    def _check_machine(self, run: Any, verb: str) -> None:
        """Conflict unless the run is this console's station's and its machine is free here."""
        if run.station != self.station:
            raise Conflict(
                f"run {run.id} belongs to station {run.station!r}; "
                f"this console drives {self.station!r}: {verb} it there"
            )
        a = self.active
        if a is not None and not a.finished.is_set():
            raise Conflict(f"the machine is held by run {a.run_id}; stop it first")

    def _claim(
        self, s: Session, run_id: int, actor: str, action: str, *, reason: str = "", **fields: Any
    ) -> None:
        """Mark the run starting (and ``fields``), audited, in one commit with what ``s`` holds.

        The machine is claimed in the database before anything is spawned: the partial unique
        index refuses a second holder even from another console racing this one (Conflict).
        """
        try:
            run_store.set_fields(s, run_id, state="starting", **fields)
            audit.record(s, actor, action, f"run:{run_id}", reason=reason)
            s.commit()
        except IntegrityError:
            s.rollback()
            held = run_store.holder(s, self.station, exclude=run_id)
            name = f"run {held.id} ({held.state})" if held is not None else "another run"
            raise Conflict(f"the machine of station {self.station!r} is held by {name}") from None

    def recover(self, run_id: int, actor: str, *, reason: str) -> None:
        """Continue an interrupted run from its checkpoint on this console's machine.

        Raises:
            NotFound: no such run.
            Conflict: the run is not interrupted, has no checkpoint, belongs to another
                station, another run holds the machine, or the checkpoint does not fit.
        """
        with self._lock:
            with self._sessions() as s:
                run = run_store.get(s, run_id)
                if run is None:
                    raise NotFound(f"run {run_id} not found")
                if run.state != "interrupted":
                    raise Conflict(
                        f"run {run_id} is {run.state}; only an interrupted run can be recovered"
                    )
                ck = checkpoint_store.get(s, run_id)
                if ck is None:
                    raise Conflict(
                        f"run {run_id} has no checkpoint to resume from (only fatigue runs "
                        "take checkpoints)"
                    )
                self._check_machine(run, "recover")
                document = _document(s, run)
                resume = Resume(ck.loop_state, ck.log_state)
                first = (ck.next_seq, ck.rows, ck.cycles_done)
                interruption = {
                    "checkpoint_cycles": ck.cycles_done,
                    "checkpoint_program_time_s": ck.program_time_s,
                    "checkpoint_state": ck.state,
                    "checkpoint_at": ck.taken_at.isoformat(),
                    "interrupted_at": run.ended_at.isoformat() if run.ended_at else None,
                    "resumed_at": datetime.now(UTC).isoformat(),
                    "resumed_by": actor,
                    "reason": reason,
                    "lost_s": _seconds_between(ck.taken_at, datetime.now(UTC)),
                }
                message = (
                    f"interrupted; resumed from the checkpoint at cycle {ck.cycles_done} "
                    f"(program time {ck.program_time_s:.1f} s) by {actor}"
                )
                t = ck.program_time_s
                run_store.add_event(
                    s, run_id, t, "interruption", message=message, data=interruption
                )
                self._claim(
                    s, run_id, actor, "run.recover", reason=reason, ended_at=None, end_reason=""
                )
            try:
                self.active = self._launch(run, document, resume=resume, first=first)
            except Unavailable as err:
                raise Conflict(str(err)) from err

    def _launch(
        self,
        run: Any,
        document: dict[str, Any],
        *,
        resume: Resume | None = None,
        first: tuple[int, int, int] = (0, 0, 0),
    ) -> ActiveRun:
        """Spawn the engine for ``run``; ``resume``: from a checkpoint, whose (next block seq,
        stored rows, cycles) are ``first``."""
        profile, program = program_of(document, run.variant)
        counter = counter_for(profile, program)
        if isinstance(counter, ShippedCycles):
            counter.done = first[2]
        f = profile.fatigue
        fatigue = (
            None
            if f is None
            else {
                "channel": f.channel,
                "runout_cycles": f.runout_cycles,
                "cycles_target": f.cycles_target,
            }
        )
        run_id = run.id
        holder: dict[str, ActiveRun] = {}
        obs = self._observer

        def emit(frame: dict[str, Any]) -> None:
            self._hub.publish(run_id, frame)

        rate_hz = self.machine.rates.control_rate_hz
        # a fatigue run's live rows come decimated from the engine process (its stored ones are
        # sparse): the frame builder sees their rate
        live_hz = rate_hz / live_stride(rate_hz) if fatigue is not None else rate_hz
        frames = FrameBuilder(emit, rate_hz=live_hz, frame_hz=self._frame_hz)
        writer = SampleWriter(
            run_id,
            self._sessions,
            counter,
            commit_interval_s=self._commit_interval,
            on_finished=lambda done: self._finished(holder["a"], done),
            gated=fatigue is not None,
            first_seq=first[0],
            first_row=first[1],
        )

        def on_live(block: Any) -> None:
            frames.add(block)
            if obs is not None:
                obs.samples(run_id, block)

        def on_samples(block: Any) -> None:
            writer.put("samples", block)
            if fatigue is None:
                on_live(block)

        def on_event(ev: dict[str, Any]) -> None:
            writer.put("event", ev)
            self._hub.publish(run_id, {"type": "event", **ev})
            if obs is not None:
                obs.event(run_id, ev)

        def on_status(st: dict[str, Any]) -> None:
            a = holder["a"]
            a.status = st
            writer.put("status", st)
            frames.status = progress(a)
            if obs is not None:
                obs.status(run_id, frames.status)

        callbacks = HostCallbacks(
            on_samples,
            on_event,
            on_status,
            lambda d: writer.put("done", d),
            on_live=on_live,
            on_cycles=lambda cycles: writer.put("cycles", cycles),
            on_waveforms=lambda numbers: writer.put("waveforms", numbers),
            on_checkpoint=lambda payload: writer.put("checkpoint", payload),
        )
        spec = run_spec(
            run,
            document,
            self.machine,
            rt_priority=self._rt_priority,
            can=self._can,
            checkpoint_interval_s=self._checkpoint_interval if fatigue is not None else None,
            resume=resume,
        )
        host = EngineHost(spec, callbacks)
        a = ActiveRun(
            run_id, host, writer, frames, counter, program.duration_s, run.pacing, fatigue=fatigue
        )
        holder["a"] = a
        writer.start()
        try:
            host.start()
        except RuntimeError as err:
            writer.put("done", {"end_state": "failed", "end_reason": f"failed to start: {err}"})
            writer.join(10)
            raise Unavailable(f"run {run_id} could not start: {err}") from err
        a.started_wall = time.monotonic()
        return a

    def _finished(self, a: ActiveRun, done: dict[str, Any]) -> None:
        self._rows_done += a.writer.rows
        self._ticks_done += int(done.get("rows", a.status.get("rows", 0)) or 0)
        try:
            finish_run(self._sessions, a, done)
        except Exception:
            log.exception("run %s: finishing failed", a.run_id)
        finally:
            a.finished.set()
            message = {"state": done.get("end_state"), "end_reason": done.get("end_reason", "")}
            self._hub.publish(a.run_id, {"type": "done", **message})
            if self._observer is not None:
                self._observer.done(a.run_id, message)

    # -- operator commands -----------------------------------------------------------------
    def command(self, run_id: int, command: str, actor: str, *, reason: str = "") -> None:
        """Pause, resume, stop or abort the live run, or reset its latched trip (audited with
        the latched limits and the reason). Stop and abort are never refused for it.

        Raises:
            Conflict: the run is not the live one.
        """
        a = self.active
        if a is None or a.run_id != run_id or a.finished.is_set():
            with self._sessions() as s:
                run = run_store.get(s, run_id)
                if run is None:
                    raise NotFound(f"run {run_id} not found")
                raise Conflict(f"run {run_id} is not live on this console (state {run.state})")
        detail = {"tripped": sorted(a.status.get("tripped", ()))} if command == "reset" else None
        a.host.send(command)
        with self._sessions() as s:
            audit.record(s, actor, f"run.{command}", f"run:{run_id}", reason=reason, detail=detail)
            s.commit()

    def stop_all(self, actor: str = "console") -> None:
        """Shutdown: a controlled stop of the live run, abort if it does not unload in time."""
        a = self.active
        if a is None or a.finished.is_set():
            return
        a.host.send("stop")
        if not a.finished.wait(STOP_WAIT_S):
            a.host.send("abort")
            if not a.finished.wait(STOP_WAIT_S):
                a.host.kill()
                a.finished.wait(STOP_WAIT_S)
        log.info("run %s stopped at shutdown by %s", a.run_id, actor)


def _document(s: Session, run: Any) -> dict[str, Any]:
    """The profile document of the run's exact profile version."""
    found = profile_store.by_id(s, run.profile_version_id)
    assert found is not None
    return found[1].document


def _seconds_between(earlier: datetime, later: datetime) -> float:
    if earlier.tzinfo is None:  # SQLite hands back naive UTC
        earlier = earlier.replace(tzinfo=UTC)
    return max(0.0, (later - earlier).total_seconds())


def progress(a: ActiveRun) -> dict[str, Any]:
    """Elapsed, program time, %, cycles and ETA of a live run.

    A fatigue run's progress is its cycles against the cycles target or runout (its program is
    only a backstop, long enough for the runout): the count comes with the engine's status.
    """
    st = a.status
    elapsed = time.monotonic() - a.started_wall
    t = float(st.get("program_time_s", 0.0))
    dur = a.program_duration_s
    frac = min(1.0, t / dur) if dur > 0 else 0.0
    done = a.counter.done
    if a.fatigue is not None:
        done = max(done, int(st.get("cycles_done", 0)))
        frac = min(1.0, done / a.counter.target) if a.counter.target else 0.0
    eta: float | None
    if a.pacing == "realtime" and a.fatigue is None:
        eta = max(0.0, dur - t)
    else:
        eta = (1.0 - frac) / frac * elapsed if frac > 0 else None
    return {
        "state": st.get("state", "starting"),
        "elapsed_s": elapsed,
        "program_time_s": t,
        "program_duration_s": dur,
        "percent": 100.0 * frac,
        "eta_s": eta,
        "cycles_done": done,
        "cycles_target": a.counter.target,
        "missed_deadlines": st.get("missed", 0),
        "lateness": st.get("lateness", {}),
        "fatigue": a.fatigue,
    }
