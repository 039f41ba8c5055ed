"""The live 3-D view: a viser server and one thread that redraws it from the run's samples.

Threads: the host's reader thread only posts to a :class:`SceneFeed` (never blocks); viser runs
its own server thread and asyncio loop on its own port; the *scene thread* started here wakes
``frame_hz`` times a second on an absolute schedule (40 Hz: ≥ 30 Hz with margin on a loaded
machine; a frame with no new samples draws nothing), takes what arrived, moves the hexapod to the
newest sample and, every ``plot_every``-th frame, replaces the chart arrays. Nothing here runs in
the engine process or its control loop.
"""

from __future__ import annotations

import logging
import threading
import time
from typing import Any

import viser

from engine.kinematics import Hexapod

from .feed import Batch, SceneFeed
from .plots import LivePlots
from .scene3d import Platform3D
from .traces import Traces

log = logging.getLogger(__name__)
FAULT_KINDS = ("fault", "trip", "limit", "abort")


class LiveScene:
    """The console's viser scene (one per console); also the run manager's live observer."""

    def __init__(
        self,
        hexapod: Hexapod,
        *,
        force_limit_n: float,
        control_rate_hz: float,
        host: str = "127.0.0.1",
        port: int = 8080,
        frame_hz: float = 40.0,
        plot_every: int = 8,
    ) -> None:
        self.feed = SceneFeed()
        self._hexapod = hexapod
        self._limit = force_limit_n
        self._host, self._port = host, port
        self._period = 1.0 / frame_hz
        self._plot_every = max(1, plot_every)
        self._traces = Traces(capacity=800, stride=max(1, round(control_rate_hz / 200.0)))
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._server: viser.ViserServer | None = None
        self._run_id: int | None = None
        self._alerts: list[str] = []
        self._ended = ""
        self.pose_updates = 0
        self.dropped_blocks = 0
        self._first_update: float | None = None
        self._last_update: float | None = None

    # -- run manager observer (reader thread; non-blocking) ---------------------------------
    def samples(self, run_id: int, block: Any) -> None:
        self.feed.post_samples(run_id, block)

    def status(self, run_id: int, status: dict[str, Any]) -> None:
        self.feed.post_status(run_id, status)

    def event(self, run_id: int, event: dict[str, Any]) -> None:
        self.feed.post_event(run_id, event)

    def done(self, run_id: int, done: dict[str, Any]) -> None:
        self.feed.post_done(run_id, done)

    # -- lifecycle -----------------------------------------------------------------------------
    def start(self) -> LiveScene:
        server = viser.ViserServer(host=self._host, port=self._port, verbose=False)
        server.gui.configure_theme(
            control_width="large", show_logo=False, show_share_button=False, dark_mode=False
        )
        self._server = server
        self._status_md = server.gui.add_markdown("**No run live**")
        self._progress = server.gui.add_progress_bar(0.0, animated=False)
        self._scale = server.gui.add_slider(
            "Deformation ×", min=1, max=2000, step=1, initial_value=200
        )
        server.gui.add_markdown(
            "Legs: <span style='color:#1e5ae6'>■ compression</span> · "
            "<span style='color:#e11e1e'>■ tension</span> (full colour at the force limit). "
            "Arrows: <span style='color:#dc1e1e'>force</span>, "
            "<span style='color:#8c3cdc'>moment</span>, grey: commanded force."
        )
        self._machine = Platform3D(server, self._hexapod, self._limit)
        self._plots = LivePlots(server)
        self._thread = threading.Thread(target=self._loop, name="viser-scene", daemon=True)
        self._thread.start()
        log.info("viser scene on http://%s:%d", self._host, self.port)
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(5.0)
        if self._server is not None:
            self._server.stop()

    @property
    def port(self) -> int:
        return self._server.get_port() if self._server is not None else self._port

    def stats(self) -> dict[str, Any]:
        """Counters for the UI and tests: pose updates, their rate, clients, drops."""
        rate = None
        if self._first_update is not None and self._last_update is not None:
            span = self._last_update - self._first_update
            rate = (self.pose_updates - 1) / span if span > 0 and self.pose_updates > 1 else None
        return {
            "port": self.port,
            "clients": len(self._server.get_clients()) if self._server is not None else 0,
            "run_id": self._run_id,
            "pose_updates": self.pose_updates,
            "plot_updates": self._plots.updates if self._server is not None else 0,
            "pose_rate_hz": rate,
            "dropped_blocks": self.dropped_blocks,
            "frame_hz": 1.0 / self._period,
        }

    # -- the scene thread ----------------------------------------------------------------------
    def _loop(self) -> None:
        next_t = time.monotonic()
        frame = 0
        while not self._stop.is_set():
            next_t += self._period
            delay = next_t - time.monotonic()
            if delay > 0:
                self._stop.wait(delay)
            elif delay < -self._period:
                next_t = time.monotonic()  # far behind: skip, never catch up in a burst
            try:
                frame += 1
                self._frame(self.feed.take(), plots=frame % self._plot_every == 0)
            except Exception:
                log.exception("viser scene frame failed")

    def _frame(self, batch: Batch, *, plots: bool) -> None:
        if batch.run_id is not None and batch.run_id != self._run_id:
            self._run_id = batch.run_id
            self._traces.clear()
            self._plots.reset()
            self._alerts, self._ended = [], ""
        self.dropped_blocks += batch.dropped
        for ev in batch.events:
            kind = str(ev.get("kind", ""))
            if any(k in kind for k in FAULT_KINDS):
                self._alerts.append(
                    f"**{kind.upper()}** at t={ev.get('t', 0):.3f} s: {ev.get('message', '')}"
                )
        if batch.done is not None:
            self._ended = f"ended **{batch.done.get('state')}**: {batch.done.get('end_reason', '')}"
        if batch.status is not None or batch.events or batch.done is not None:
            self._show_status(batch.status)
        for block in batch.blocks:
            self._traces.add(block)
        if self._server is None or not self._server.get_clients():
            return  # nobody watching: keep the traces, draw nothing (a new client gets the next)
        if batch.blocks and self._traces.latest is not None:
            self._machine.scale = float(self._scale.value)
            self._machine.show(self._traces.latest)
            now = time.monotonic()
            self._first_update = self._first_update or now
            self._last_update = now
            self.pose_updates += 1
        if plots and batch.blocks:
            self._plots.update(self._traces)

    def _show_status(self, st: dict[str, Any] | None) -> None:
        lines = [f"**Run {self._run_id}**"]
        if st is not None:
            lines[0] += f" · {st.get('state', '')} · {st.get('percent', 0.0):.0f} %"
            lines.append(f"cycles {st.get('cycles_done', 0)} / {st.get('cycles_target', 0)}")
            self._progress.value = float(st.get("percent", 0.0))
        if self._ended:
            lines.append(self._ended)
        lines.extend(self._alerts[-3:])
        self._status_md.content = "  \n".join(lines)
