"""Crash safety: SIGKILL the console during a run, start it again.

The run is marked interrupted, every sample committed before the kill is there (contiguous
blocks, rows = their sum), the SQLite file passes ``PRAGMA integrity_check``, the orphaned engine
process stopped its run (drives off) by itself, and a new run starts and finishes.
"""

from __future__ import annotations

import signal
import sqlite3
import time
from pathlib import Path

import httpx
import pytest

from tests.support import console

pytestmark = pytest.mark.slow
PASSWORD = "crash test password"


def _client(url: str) -> httpx.Client:
    return console.client(url, PASSWORD)


def _run_until_3_s_are_committed(url: str) -> tuple[int, int, int]:
    """A 60 s paced run, live with more than 3 s of committed samples: its id, its engine
    process and the rows committed."""
    with _client(url) as api:
        doc = api.get("/api/profiles/tension-bending-torsion").json()["document"]
        doc.update(name="tbt-60s", duration_s=60.0)
        assert api.post("/api/profiles", json={"document": doc}).status_code == 201
        body = {"profile": "tbt-60s", "variant": "triangle", "pacing": "realtime", "start": True}
        rid = api.post("/api/runs", json=body).json()["id"]
        deadline = time.monotonic() + 60
        while (run := api.get(f"/api/runs/{rid}").json())["rows"] < 3000:  # > 3 s committed
            assert run["state"] in ("starting", "armed", "running"), run  # armed: the tare
            assert time.monotonic() < deadline, run
            time.sleep(0.2)
        engine_pid = next(e["data"]["pid"] for e in api.get(f"/api/runs/{rid}/events").json()
                          if e["kind"] == "engine")  # fmt: skip
        committed = api.get(f"/api/runs/{rid}").json()["rows"]
    return rid, engine_pid, committed


def test_sigkill_during_a_run_loses_nothing_committed(tmp_path: Path) -> None:
    data, log, port = tmp_path / "data", tmp_path / "console.log", console.free_port()
    url, env = f"http://127.0.0.1:{port}", console.environment()
    env.pop("OPENBLAS_NUM_THREADS", None)  # the console's own choice for its engine process
    console.create_admin(data, PASSWORD, env)
    proc = console.start(data, port, log, env)
    try:
        rid, engine_pid, committed = _run_until_3_s_are_committed(url)
        environ = Path(f"/proc/{engine_pid}/environ").read_bytes().split(b"\0")
        assert b"OPENBLAS_NUM_THREADS=1" in environ  # server.host.host.CHILD_ENVIRONMENT
    except BaseException:
        proc.kill()
        proc.wait(10)  # reaped: a live Popen left to the collector fails the next test
        raise

    proc.send_signal(signal.SIGKILL)
    proc.wait(10)
    deadline = time.monotonic() + 5
    while console.alive(engine_pid) and time.monotonic() < deadline:  # the orphan stops itself
        time.sleep(0.05)
    assert not console.alive(engine_pid), "the engine process kept running after the console died"

    db = data / "hexatest.db"
    with sqlite3.connect(db) as conn:
        assert conn.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        blocks = conn.execute(
            "SELECT seq, first_row, n_rows FROM sample_blocks WHERE run_id = ? ORDER BY seq", (rid,)
        ).fetchall()
    assert [b[0] for b in blocks] == list(range(len(blocks)))  # no gap in the blocks
    assert all(b[1] == sum(x[2] for x in blocks[:i]) for i, b in enumerate(blocks))
    stored = sum(b[2] for b in blocks)
    assert stored >= committed  # everything committed before the kill (and what followed)

    proc = console.start(data, port, log, env)
    try:
        with _client(url) as api:
            run = api.get(f"/api/runs/{rid}").json()
            assert run["state"] == "interrupted"
            assert "interrupted" in run["end_reason"]
            assert run["rows"] <= stored  # the row count never claims more than is stored
            csv = api.get(f"/api/runs/{rid}/data", params={"channels": "t"}).text.splitlines()
            assert len(csv) - 1 == stored
            new = {"profile": "tension-bending-torsion", "pacing": "fast", "start": True}
            again = api.post("/api/runs", json=new).json()
            deadline = time.monotonic() + 120
            while (state := api.get(f"/api/runs/{again['id']}").json()["state"]) != "finished":
                assert state not in ("fault", "failed", "aborted", "tripped"), state
                assert time.monotonic() < deadline
                time.sleep(0.3)
    finally:
        console.stop(proc)
