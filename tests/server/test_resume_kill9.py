"""Resume after a crash: SIGKILL the console during an LCF test, start it again, recover the run.

The run's checkpoints (engine.checkpoint) are committed with the data they cover, so after the
kill the stored cycles end exactly where the stored checkpoint does. Recovered, the test ends by
its load-drop criterion with one continuous cycle count (every cycle once, no gap), the stored
blocks contiguous, and — the simulated machine being restored tick for tick — the same cycles to
failure and the same recorded samples as the same test run without an interruption. The
interruption is on the record: an event, the run's summary and the report.
"""

from __future__ import annotations

import signal
import sqlite3
import time
from pathlib import Path
from typing import Any

import httpx
import pytest
import yaml

from tests.support import console

from .conftest import TERMINAL

pytestmark = pytest.mark.slow
PASSWORD = "resume test password"
PROFILES = Path(__file__).resolve().parents[2] / "profiles"


def _client(url: str) -> httpx.Client:
    return console.client(url, PASSWORD)


def _wait_end(api: httpx.Client, rid: int, timeout_s: float = 300) -> dict[str, Any]:
    deadline = time.monotonic() + timeout_s
    while (run := api.get(f"/api/runs/{rid}").json())["state"] not in TERMINAL:
        assert time.monotonic() < deadline, run
        time.sleep(0.5)
    return api.get(f"/api/runs/{rid}").json()


def _cycles(api: httpx.Client, rid: int) -> list[int]:
    rows = api.get(f"/api/runs/{rid}/cycles", params={"channel": "Fz", "limit": 10_000}).json()
    return [c["cycle"] for c in rows]


def test_kill9_during_lcf_then_recover_continues_the_count(tmp_path: Path) -> None:
    data, log, port = tmp_path / "data", tmp_path / "console.log", console.free_port()
    url = f"http://127.0.0.1:{port}"
    env = console.environment(checkpoint_interval_s="2")
    console.create_admin(data, PASSWORD, env)
    proc = console.start(data, port, log, env)
    api = _client(url)
    doc = yaml.safe_load((PROFILES / "lcf.yaml").read_text())
    doc.update(name="lcf-resume", duration_s=1200.0)
    doc["fatigue"]["runout_cycles"] = 500
    assert api.post("/api/profiles", json={"document": doc, "reason": "test"}).status_code == 201
    body = {"profile": "lcf-resume", "variant": "triangle", "pacing": "fast", "start": True}
    rid = api.post("/api/runs", json=body).json()["id"]
    deadline = time.monotonic() + 120
    while ((api.get(f"/api/runs/{rid}").json()["checkpoint"] or {}).get("cycles_done", 0)) < 40:
        assert time.monotonic() < deadline
        time.sleep(0.2)
    engine_pid = next(e["data"]["pid"] for e in api.get(f"/api/runs/{rid}/events").json()
                      if e["kind"] == "engine")  # fmt: skip
    api.close()

    proc.send_signal(signal.SIGKILL)
    proc.wait(10)
    deadline = time.monotonic() + 5
    while console.alive(engine_pid) and time.monotonic() < deadline:  # the orphan stops itself
        time.sleep(0.05)
    assert not console.alive(engine_pid), "the engine process kept running after the console died"

    with sqlite3.connect(data / "hexatest.db") as conn:
        assert conn.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        blocks = conn.execute(
            "SELECT first_cycle, n FROM cycle_blocks WHERE run_id = ? AND channel = 'Fz' "
            "ORDER BY first_cycle", (rid,)
        ).fetchall()  # fmt: skip
        stored = [first + i for first, n in blocks for i in range(n)]
        ck_cycles, ck_rows = conn.execute(
            "SELECT cycles_done, rows FROM run_checkpoints WHERE run_id = ?", (rid,)
        ).fetchone()
        rows = conn.execute(
            "SELECT COALESCE(SUM(n_rows), 0) FROM sample_blocks WHERE run_id = ?", (rid,)
        ).fetchone()[0]
    assert stored == list(range(1, len(stored) + 1)) and len(stored) >= 40
    # the stored data end where the checkpoint does: nothing after it, nothing missing before
    assert ck_cycles == stored[-1], (ck_cycles, stored[-1])
    assert ck_rows == rows

    proc = console.start(data, port, log, env)
    try:
        with _client(url) as api:
            run = api.get(f"/api/runs/{rid}").json()
            assert run["state"] == "interrupted"
            assert f"checkpoint at cycle {ck_cycles}" in run["end_reason"], run["end_reason"]
            assert run["checkpoint"]["cycles_done"] == ck_cycles
            r = api.post(f"/api/runs/{rid}/recover", json={"reason": ""})
            assert r.status_code == 422 and "reason" in r.text
            r = api.post(f"/api/runs/{rid}/recover", json={"reason": "console crashed (test)"})
            assert r.status_code == 200, r.text
            r = api.post(f"/api/runs/{rid}/recover", json={"reason": "twice"})
            assert r.status_code == 409, r.text
            run = _wait_end(api, rid)
            assert run["state"] == "finished", run["end_reason"]
            assert "load" in run["end_reason"], run["end_reason"]
            n = run["cycles_done"]
            numbers = _cycles(api, rid)
            assert numbers == list(range(1, len(numbers) + 1)), "cycle count not continuous"
            assert len(numbers) >= n - 1
            events = api.get(f"/api/runs/{rid}/events", params={"kind": "interruption"}).json()
            assert len(events) == 1 and events[0]["data"]["checkpoint_cycles"] == ck_cycles
            assert run["summary"]["interruptions"][0]["resumed_by"] == "admin"
            assert run["checkpoint"] is None  # ended: nothing left to resume
            html = api.get(f"/api/runs/{rid}/report", params={"format": "html"}).text
            assert "Interruptions" in html and f"cycle {ck_cycles}" in html

            # the same test without a crash: same cycles to failure, the same samples
            again = api.post("/api/runs", json=body).json()["id"]
            ref = _wait_end(api, again)
            assert ref["state"] == "finished", ref["end_reason"]
            assert ref["cycles_done"] == n
            assert _cycles(api, again) == numbers
            mine = api.get(f"/api/runs/{rid}/data", params={"channels": "t,cmd_Fz,meas_Fz"})
            theirs = api.get(f"/api/runs/{again}/data", params={"channels": "t,cmd_Fz,meas_Fz"})
            assert mine.text == theirs.text
    finally:
        console.stop(proc)
