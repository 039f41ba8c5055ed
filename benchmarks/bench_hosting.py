"""Engine-hosting benchmark: tick lateness of a paced 1 kHz run while the API is under load.

Starts the real console (``hexatest serve`` under uvicorn) on loopback, runs a paced test twice —
once quiet, once while ``--pollers`` clients poll the REST API and ``--streams`` clients follow
the live SSE stream with every channel — and prints the engine process's tick lateness
(p50 / p99 / max, missed deadlines) for both, with the ratio to the 25 %-of-period target.

    .venv/bin/python benchmarks/bench_hosting.py [--duration 20] [--pollers 20] [--streams 10]
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import httpx

REPO = Path(__file__).resolve().parents[1]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _serve(data: Path, port: int) -> subprocess.Popen[bytes]:
    env = {**os.environ, "HEXATEST_VISER_ENABLED": "false"}
    cmd = [
        sys.executable,
        "-m",
        "server.cli",
        "serve",
        "--port",
        str(port),
        "--data-dir",
        str(data),
    ]
    proc = subprocess.Popen(
        cmd, cwd=REPO, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    for _ in range(300):
        try:
            if httpx.get(f"http://127.0.0.1:{port}/api/health", timeout=1).status_code == 200:
                return proc
        except httpx.TransportError:
            time.sleep(0.2)
    proc.kill()
    raise SystemExit("console did not start")


PASSWORD = "bench-hosting password"
HEADERS: dict[str, str] = {}


def _log_in(url: str, data: Path) -> None:
    """The admin ``hexatest create-admin`` makes, logged in; every client uses its token."""
    subprocess.run(
        [sys.executable, "-m", "server.cli", "create-admin", "admin", "--password-stdin",
         "--data-dir", str(data)],
        input=PASSWORD + "\n", text=True, cwd=REPO, check=True, capture_output=True,
    )  # fmt: skip
    r = httpx.post(f"{url}/api/auth/login", json={"username": "admin", "password": PASSWORD})
    r.raise_for_status()
    HEADERS["Authorization"] = f"Bearer {r.json()['access_token']}"


def _profile(url: str, duration_s: float) -> str:
    doc = httpx.get(f"{url}/api/profiles/tension-bending-torsion", headers=HEADERS).json()
    doc = doc["document"]
    name = f"bench-hosting-{int(duration_s)}"
    doc.update(name=name, duration_s=duration_s)
    r = httpx.post(
        f"{url}/api/profiles", json={"document": doc, "reason": "benchmark"}, headers=HEADERS
    )
    if r.status_code not in (201, 409):
        raise SystemExit(r.text)
    return name


def _poller(url: str, rid: int, stop: threading.Event, counts: list[int], hz: float) -> None:
    """One client polling like a dashboard: status, machine, run list, profiles in turn."""
    with httpx.Client(base_url=url, timeout=10, headers=HEADERS) as c:
        paths = (f"/api/runs/{rid}", "/api/machine", "/api/runs?limit=20", "/api/profiles")
        i = 0
        t_next = time.monotonic()
        while not stop.is_set():
            c.get(paths[i % len(paths)]).raise_for_status()
            counts[0] += 1
            i += 1
            t_next += 1.0 / hz
            stop.wait(max(0.0, t_next - time.monotonic()))


def _stream(url: str, rid: int, stop: threading.Event, counts: list[int]) -> None:
    with (
        httpx.Client(base_url=url, timeout=None, headers=HEADERS) as c,
        c.stream("GET", "/api/live", params={"run_id": rid}) as r,
    ):
        for line in r.iter_lines():
            if line.startswith("data: "):
                counts[1] += 1
                if stop.is_set() or json.loads(line[6:])["type"] == "done":
                    return


def _run(url: str, profile: str, pollers: int, streams: int, hz: float) -> dict[str, object]:
    body = {"profile": profile, "variant": "triangle", "pacing": "realtime", "start": True}
    rid = httpx.post(f"{url}/api/runs", json=body, timeout=60, headers=HEADERS).json()["id"]
    stop, counts = threading.Event(), [0, 0]
    threads = [
        threading.Thread(target=_poller, args=(url, rid, stop, counts, hz), daemon=True)
        for _ in range(pollers)
    ] + [
        threading.Thread(target=_stream, args=(url, rid, stop, counts), daemon=True)
        for _ in range(streams)
    ]
    t0 = time.monotonic()
    for t in threads:
        t.start()
    ended = ("finished", "aborted", "fault", "tripped")
    while (
        httpx.get(f"{url}/api/runs/{rid}", timeout=30, headers=HEADERS).json()["state"] not in ended
    ):
        time.sleep(0.5)
    wall = time.monotonic() - t0
    stop.set()
    for t in threads:
        t.join(10)
    run = httpx.get(f"{url}/api/runs/{rid}", headers=HEADERS).json()
    return {
        "run": rid,
        "lateness": run["summary"]["lateness"],
        "missed": run["missed_deadlines"],
        "rows": run["rows"],
        "requests_per_s": counts[0] / wall,
        # frames over the run's own duration (the streams subscribe while the engine spawns)
        "frames_per_s_per_stream": counts[1] / max(run["duration_s"], 1e-9) / max(1, streams),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=20.0, help="run length [s]")
    ap.add_argument("--pollers", type=int, default=20)
    ap.add_argument("--streams", type=int, default=10)
    ap.add_argument("--poll-hz", type=float, default=5.0, help="requests per second per poller")
    args = ap.parse_args()
    period_us = 1000.0
    with tempfile.TemporaryDirectory() as tmp:
        port = _free_port()
        url = f"http://127.0.0.1:{port}"
        proc = _serve(Path(tmp) / "data", port)
        try:
            _log_in(url, Path(tmp) / "data")
            profile = _profile(url, args.duration)
            print(
                f"hexatest hosting benchmark: {args.duration:g} s paced at 1 kHz, "
                f"{os.cpu_count()} CPUs, python {sys.version.split()[0]}"
            )
            results = {
                "quiet": _run(url, profile, 0, 0, args.poll_hz),
                "loaded": _run(url, profile, args.pollers, args.streams, args.poll_hz),
            }
        finally:
            proc.send_signal(signal.SIGINT)
            proc.wait(60)
    print(
        f"\n  {'':8} {'p50 µs':>8} {'p99 µs':>8} {'max µs':>9} {'missed':>7} "
        f"{'p99/period':>11} {'req/s':>7} {'frames/s':>9}"
    )
    for name, r in results.items():
        lat = r["lateness"]
        p50, p99, mx = (1e6 * float(lat[k]) for k in ("p50_s", "p99_s", "max_s"))  # type: ignore[index]
        print(
            f"  {name:8} {p50:8.0f} {p99:8.0f} {mx:9.0f} {r['missed']:>7} "
            f"{p99 / period_us:10.1%} {r['requests_per_s']:7.0f} "
            f"{r['frames_per_s_per_stream']:9.1f}"
        )
    print(
        f"\n  target: p99 ≤ 25 % of the period ({0.25 * period_us:.0f} µs) under load "
        f"({args.pollers} polling clients, {args.streams} SSE streams of every live channel)"
    )
    ok = all(r["rows"] > 0 for r in results.values())
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
