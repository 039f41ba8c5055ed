"""Load test: API clients and live streams against the real console while a paced run is live.

Starts the console (``hexatest serve`` under uvicorn, through tests/support/console.py) on
loopback, logs in as its admin, starts a paced 1 kHz run of the six-component profile and, for
``--duration`` seconds, runs ``--clients`` concurrent HTTP clients (run status, run list,
profiles, events, machine; every ``--export-every`` seconds one of them downloads a CSV window)
and ``--streams`` live streams (half Server-Sent Events, half WebSocket). Reports requests,
errors (any non-2xx answer or exception, streams included), latency p50/p95/p99, live frames,
and the engine's missed deadlines and loop lateness before and after the load.

Exits non-zero on any error or if the run missed a deadline during the load.

    .venv/bin/python benchmarks/bench_load.py [--duration 60] [--clients 50] [--streams 20]
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import os
import sys
import tempfile
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import httpx
import numpy as np
import websockets

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:  # run as a script: the console helper lives in tests/support
    sys.path.insert(0, str(REPO))

from tests.support import console as hosted  # noqa: E402

PASSWORD = "bench-load password"
PROFILE = "six-component"
WARM_UP_S = 3.0  # after the run reaches "running": the first paced ticks settle
ENDED = ("finished", "aborted", "fault", "tripped", "interrupted", "failed")


@dataclass(frozen=True)
class Load:
    """What to run: ``clients`` HTTP clients and ``streams`` live streams for ``duration_s``."""

    clients: int = 50
    streams: int = 20
    duration_s: float = 60.0
    think_s: float = 0.1  # each client's pause between requests
    export_every_s: float = 3.0  # one CSV download this often (30 a minute is the quota)
    quiet_s: float = 10.0  # the same run without load first: the machine's own deadline noise


@dataclass
class Tally:
    """What the clients saw; one per load, shared by its tasks (one event loop, no locks)."""

    latencies_s: list[float] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)
    exports: int = 0
    frames: int = 0
    dropped: int = 0
    streams_open: int = 0

    def error(self, what: str) -> None:
        if len(self.errors) < 1000:
            self.errors.append(what)


@dataclass(frozen=True)
class Engine:
    """The live run's deadline figures at one moment (GET /api/runs/{id} and /metrics)."""

    state: str
    missed: int
    missed_metric: int
    lateness: dict[str, float]


@dataclass(frozen=True)
class Result:
    load: Load
    wall_s: float
    requests: int
    errors: list[str]
    exports: int
    latency_ms: dict[str, float]
    frames: int
    dropped: int
    quiet: Engine  # at the start of the quiet window
    before: Engine  # at its end, when the load starts
    after: Engine  # when the load ends

    @property
    def missed_during_load(self) -> int:
        return self.after.missed - self.before.missed

    @property
    def missed_while_quiet(self) -> int:
        return self.before.missed - self.quiet.missed

    @property
    def ok(self) -> bool:
        return not self.errors and self.missed_during_load == 0


# -- the console ------------------------------------------------------------------------------
@dataclass(frozen=True)
class Hosted:
    url: str
    headers: dict[str, str]
    token: str


@contextlib.contextmanager
def console(data: Path) -> Iterator[Hosted]:
    """A console on a free loopback port, its admin logged in; stopped (SIGINT) on exit."""
    port = hosted.free_port()
    env = hosted.environment()
    hosted.create_admin(data, PASSWORD, env)
    proc = hosted.start(data, port, data.parent / "console.log", env)
    try:
        url = f"http://127.0.0.1:{port}"
        headers = hosted.login(url, PASSWORD)
        yield Hosted(url, headers, headers["Authorization"].removeprefix("Bearer "))
    finally:
        hosted.stop(proc)


def start_run(c: Hosted, seconds: float) -> int:
    """A paced run of the six-component sine, ``seconds`` long, started; its id once running."""
    doc = httpx.get(f"{c.url}/api/profiles/{PROFILE}", headers=c.headers).json()["document"]
    name = f"bench-load-{int(seconds)}"
    doc.update(name=name, duration_s=float(int(seconds)))
    r = httpx.post(
        f"{c.url}/api/profiles",
        json={"document": doc, "reason": "load benchmark"},
        headers=c.headers,
    )
    if r.status_code not in (201, 409):
        raise RuntimeError(r.text)
    body = {"profile": name, "variant": "sine", "pacing": "realtime", "start": True}
    r = httpx.post(f"{c.url}/api/runs", json=body, headers=c.headers, timeout=120)
    r.raise_for_status()
    rid = int(r.json()["id"])
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        state = engine(c, rid).state
        if state == "running":
            return rid
        if state in ENDED:
            raise RuntimeError(f"run {rid} ended before the load: {state}")
        time.sleep(0.2)
    raise RuntimeError(f"run {rid} did not reach running")


def engine(c: Hosted, rid: int) -> Engine:
    run = httpx.get(f"{c.url}/api/runs/{rid}", headers=c.headers, timeout=30).json()
    progress = run.get("progress") or {}
    metrics = httpx.get(f"{c.url}/metrics", headers=c.headers, timeout=30).text
    metric = next(
        (ln.rsplit(" ", 1)[1] for ln in metrics.splitlines() if ln.startswith("hexatest_missed_")),
        "0",
    )
    return Engine(
        state=run["state"],
        missed=int(progress.get("missed_deadlines", run["missed_deadlines"])),
        missed_metric=int(float(metric)),
        lateness={k: float(v) for k, v in (progress.get("lateness") or {}).items()},
    )


def stop_run(c: Hosted, rid: int) -> str:
    """Stop the run (controlled unload) and wait for its end state."""
    httpx.post(f"{c.url}/api/runs/{rid}/stop", headers=c.headers, timeout=30)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        state = engine(c, rid).state
        if state in ENDED:
            return state
        time.sleep(0.3)
    return "still live"


# -- the load ---------------------------------------------------------------------------------
def _paths(rid: int) -> tuple[str, ...]:
    return (
        f"/api/runs/{rid}",
        "/api/runs?limit=20",
        "/api/profiles",
        f"/api/runs/{rid}/events?limit=100",
        "/api/machine",
    )


async def _client(
    c: Hosted, rid: int, load: Load, t_end: float, tally: Tally, *, exports: asyncio.Queue[None]
) -> None:
    """One API client: the dashboard's reads in turn; a CSV window when an export is due."""
    paths = _paths(rid)
    i = 0
    async with httpx.AsyncClient(base_url=c.url, headers=c.headers, timeout=30) as http:
        while time.monotonic() < t_end:
            path = paths[i % len(paths)]
            with contextlib.suppress(asyncio.QueueEmpty):
                exports.get_nowait()
                path = f"/api/runs/{rid}/data?format=csv&t0=0&t1=1"
                tally.exports += 1
            i += 1
            t0 = time.perf_counter()
            try:
                r = await http.get(path)
                await r.aread()
            except httpx.HTTPError as err:
                tally.error(f"GET {path}: {type(err).__name__}: {err}")
                continue
            tally.latencies_s.append(time.perf_counter() - t0)
            if not r.is_success:
                tally.error(f"GET {path}: {r.status_code} {r.text[:200]}")
            await asyncio.sleep(load.think_s)


async def _export_clock(load: Load, t_end: float, exports: asyncio.Queue[None]) -> None:
    while time.monotonic() + load.export_every_s < t_end:
        await asyncio.sleep(load.export_every_s)
        exports.put_nowait(None)
    await asyncio.sleep(max(0.0, t_end - time.monotonic()))


def _frame(text: str | bytes, tally: Tally) -> str:
    msg = json.loads(text)
    kind = str(msg.get("type"))
    if kind == "frame":
        tally.frames += 1
        tally.dropped = max(tally.dropped, int(msg.get("dropped", 0)))
    return kind


async def _sse(c: Hosted, rid: int, t_end: float, tally: Tally) -> None:
    """One Server-Sent Events stream of the run, every channel, until the load ends."""
    try:
        async with (
            httpx.AsyncClient(base_url=c.url, headers=c.headers, timeout=30) as http,
            http.stream("GET", "/api/live", params={"run_id": rid}) as r,
        ):
            if not r.is_success:
                tally.error(f"SSE: {r.status_code}")
                return
            tally.streams_open += 1
            async for line in r.aiter_lines():
                if line.startswith("data: ") and _frame(line[6:], tally) == "done":
                    tally.error("SSE: the run ended during the load")
                    return
                if time.monotonic() >= t_end:
                    return
    except httpx.HTTPError as err:
        tally.error(f"SSE: {type(err).__name__}: {err}")


async def _ws(c: Hosted, rid: int, t_end: float, tally: Tally) -> None:
    """One WebSocket stream of the run (token as the ``bearer.`` subprotocol, as the UI sends)."""
    url = c.url.replace("http://", "ws://") + f"/ws/live?run_id={rid}"
    try:
        async with websockets.connect(
            url, subprotocols=["hexatest", f"bearer.{c.token}"], open_timeout=30
        ) as ws:
            tally.streams_open += 1
            while (left := t_end - time.monotonic()) > 0:
                try:
                    text = await asyncio.wait_for(ws.recv(), left)
                except TimeoutError:
                    return
                if _frame(text, tally) == "done":
                    tally.error("WebSocket: the run ended during the load")
                    return
    except (OSError, websockets.WebSocketException) as err:
        tally.error(f"WebSocket: {type(err).__name__}: {err}")


async def _load(c: Hosted, rid: int, load: Load) -> Tally:
    tally = Tally()
    exports: asyncio.Queue[None] = asyncio.Queue()
    t_end = time.monotonic() + load.duration_s
    tasks = [_client(c, rid, load, t_end, tally, exports=exports) for _ in range(load.clients)]
    tasks += [(_sse if k % 2 == 0 else _ws)(c, rid, t_end, tally) for k in range(load.streams)]
    await asyncio.gather(_export_clock(load, t_end, exports), *tasks)
    if tally.streams_open != load.streams:
        tally.error(f"{tally.streams_open} of {load.streams} streams opened")
    return tally


def run_load(c: Hosted, load: Load) -> Result:
    """Start a run long enough for the load, apply the load, stop the run; the figures."""
    rid = start_run(c, WARM_UP_S + load.quiet_s + load.duration_s + 30)
    time.sleep(WARM_UP_S)
    quiet = engine(c, rid)
    time.sleep(load.quiet_s)
    before = engine(c, rid)
    t0 = time.monotonic()
    tally = asyncio.run(_load(c, rid, load))
    wall = time.monotonic() - t0
    after = engine(c, rid)
    stop_run(c, rid)
    if after.state != "running":
        tally.error(f"the run was {after.state} at the end of the load")
    lat = np.asarray(tally.latencies_s) * 1e3
    q = {f"p{p}": float(np.percentile(lat, p)) if lat.size else 0.0 for p in (50, 95, 99)}
    q["max"] = float(lat.max()) if lat.size else 0.0
    return Result(
        load=load,
        wall_s=wall,
        requests=len(tally.latencies_s),
        errors=tally.errors,
        exports=tally.exports,
        latency_ms=q,
        frames=tally.frames,
        dropped=tally.dropped,
        quiet=quiet,
        before=before,
        after=after,
    )


def report(r: Result) -> str:
    lat = r.latency_ms
    frames_s = r.frames / r.wall_s / max(1, r.load.streams)

    def late(e: Engine) -> str:
        us = {k: 1e6 * e.lateness.get(k, 0.0) for k in ("p50_s", "p99_s", "max_s")}
        return f"p50 {us['p50_s']:.0f} µs, p99 {us['p99_s']:.0f} µs, max {us['max_s']:.0f} µs"

    lines = [
        f"hexatest load test: {r.load.clients} API clients, {r.load.streams} live streams "
        f"({(r.load.streams + 1) // 2} SSE, {r.load.streams // 2} WebSocket), "
        f"{r.wall_s:.1f} s, {os.cpu_count()} CPUs, python {sys.version.split()[0]}",
        f"  requests   {r.requests} ({r.requests / r.wall_s:.0f}/s), {r.exports} CSV exports",
        f"  errors     {len(r.errors)}",
        f"  latency    p50 {lat['p50']:.1f} ms, p95 {lat['p95']:.1f} ms, "
        f"p99 {lat['p99']:.1f} ms, max {lat['max']:.1f} ms",
        f"  frames     {r.frames} ({frames_s:.1f}/s per stream), most dropped by one {r.dropped}",
        f"  missed     {r.missed_during_load} during the load ({r.before.missed} before, "
        f"{r.after.missed} after; /metrics {r.before.missed_metric} → {r.after.missed_metric}); "
        f"{r.missed_while_quiet} in the {r.load.quiet_s:g} s without load before it",
        f"  lateness   before: {late(r.before)}",
        f"             after:  {late(r.after)}  (since the run's start)",
    ]
    lines += [f"  ! {e}" for e in r.errors[:20]]
    lines.append("  OK" if r.ok else "  FAILED")
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=60.0, help="load duration [s]")
    ap.add_argument("--clients", type=int, default=50)
    ap.add_argument("--streams", type=int, default=20)
    ap.add_argument("--think", type=float, default=0.1, help="pause between requests [s]")
    ap.add_argument("--quiet", type=float, default=10.0, help="window without load first [s]")
    ap.add_argument("--json", type=Path, help="also write the figures here")
    args = ap.parse_args()
    load = Load(args.clients, args.streams, args.duration, args.think, quiet_s=args.quiet)
    with tempfile.TemporaryDirectory() as tmp, console(Path(tmp) / "data") as c:
        result = run_load(c, load)
    print(report(result))
    if args.json:
        figures = {
            "requests": result.requests,
            "errors": len(result.errors),
            "latency_ms": result.latency_ms,
            "frames": result.frames,
            "missed_during_load": result.missed_during_load,
            "missed_while_quiet": result.missed_while_quiet,
            "quiet_s": load.quiet_s,
            "lateness_before": result.before.lateness,
            "lateness_after": result.after.lateness,
        }
        args.json.write_text(json.dumps(figures, indent=2))
    return 0 if result.ok else 1


if __name__ == "__main__":
    sys.exit(main())
