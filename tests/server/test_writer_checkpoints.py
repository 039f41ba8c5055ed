"""The gated sample writer (server/runs/writer.py): a fatigue run's data commit with their
checkpoint, so the stored data always end where the stored checkpoint does.

Fed by hand on the real database (SQLite file and PostgreSQL): rows and cycles wait for their
checkpoint and go into one transaction with it; events never wait; without a checkpoint for
``max_hold_s`` the data are committed anyway and the checkpoint discarded (data before
resumability); a dead engine process leaves the run interrupted, resumable, with what came after
its checkpoint dropped (never committed).
"""

from __future__ import annotations

import threading
import time
from dataclasses import asdict
from typing import Any

import numpy as np
from fastapi.testclient import TestClient
from sqlalchemy import func, select

from engine.channels import N_CHANNELS
from engine.cycles import CycleRecord
from server.db.models import Event, RunCheckpoint, SampleBlock
from server.runs.writer import SampleWriter, ShippedCycles
from server.store import cycles as cycle_store

SETTLE_S = 0.4  # several commit intervals


def _run(client: TestClient) -> int:
    r = client.post("/api/runs", json={"profile": "lcf", "pacing": "fast", "start": False})
    assert r.status_code == 201, r.text
    return int(r.json()["id"])


def _block(first: int, rows: int = 10) -> np.ndarray:
    block = np.zeros((rows, N_CHANNELS))
    block[:, 0] = (first + np.arange(rows)) * 1e-3
    return block


def _cycle(n: int) -> dict[str, Any]:
    record = CycleRecord("Fz", n, n - 1.0, float(n), 1e4, -1e4, 0.02, -0.02, 1e-3, -1e-3, 1e7, 5.0)
    return {**asdict(record), "waveform": False}


def _checkpoint(cycles: int) -> dict[str, Any]:
    return {"program_time_s": float(cycles), "state": "running", "cycles_done": cycles,
            "loop": b"loop state", "log": b"log state"}  # fmt: skip


class _Stored:
    def __init__(self, client: TestClient, run_id: int) -> None:
        self._sessions = client.app.state.console.sessions  # type: ignore[attr-defined]
        self._id = run_id

    def counts(self) -> tuple[int, int, int]:
        """(sample rows, cycle rows, checkpoints) committed for the run."""
        with self._sessions() as s:
            rows = s.scalar(
                select(func.coalesce(func.sum(SampleBlock.n_rows), 0)).where(
                    SampleBlock.run_id == self._id
                )
            )
            cycles = cycle_store.count(s, self._id)
            ck = s.get(RunCheckpoint, self._id)
            return int(rows or 0), int(cycles or 0), 0 if ck is None else ck.cycles_done

    def events(self) -> list[str]:
        with self._sessions() as s:
            found = s.scalars(select(Event.message).where(Event.run_id == self._id))
            return list(found)


def _writer(client: TestClient, run_id: int, done: list[dict[str, Any]]) -> SampleWriter:
    sessions = client.app.state.console.sessions  # type: ignore[attr-defined]
    finished = threading.Event()

    def on_finished(payload: dict[str, Any]) -> None:
        done.append(payload)
        finished.set()

    writer = SampleWriter(run_id, sessions, ShippedCycles("Fz", 500), commit_interval_s=0.05,
                          on_finished=on_finished, gated=True, max_hold_s=1.0)  # fmt: skip
    writer.start()
    return writer


def test_data_wait_for_their_checkpoint_and_commit_with_it(client: TestClient) -> None:
    rid = _run(client)
    stored, done = _Stored(client, rid), []
    w = _writer(client, rid, done)
    w.put("samples", _block(0))
    w.put("cycles", [_cycle(1)])
    w.put("event", {"t": 0.5, "kind": "state", "message": "armed → running", "data": {}})
    time.sleep(SETTLE_S)
    assert stored.counts() == (0, 0, 0)  # held: no checkpoint covers them yet
    assert "armed → running" in stored.events()  # events never wait
    w.put("checkpoint", _checkpoint(1))
    w.put("samples", _block(10))  # after the checkpoint: waits for the next one
    time.sleep(SETTLE_S)
    assert stored.counts() == (10, 1, 1)
    with client.app.state.console.sessions() as s:  # type: ignore[attr-defined]
        ck = s.get(RunCheckpoint, rid)
        assert ck is not None and (ck.rows, ck.next_seq, ck.loop_state) == (10, 1, b"loop state")
    w.put("cycles", [_cycle(2)])
    w.put("checkpoint", _checkpoint(2))
    time.sleep(SETTLE_S)
    assert stored.counts() == (20, 2, 2)
    w.put("done", {"end_state": "finished", "end_reason": "load drop"})
    w.join(5)
    assert done[-1]["end_state"] == "finished"


def test_without_checkpoints_the_data_are_committed_and_the_checkpoint_discarded(
    client: TestClient,
) -> None:
    rid = _run(client)
    stored, done = _Stored(client, rid), []
    w = _writer(client, rid, done)
    w.put("samples", _block(0))
    w.put("checkpoint", _checkpoint(0))
    w.put("samples", _block(10))
    w.put("cycles", [_cycle(1)])
    time.sleep(SETTLE_S)
    assert stored.counts() == (10, 0, 0)
    with client.app.state.console.sessions() as s:  # type: ignore[attr-defined]
        assert s.get(RunCheckpoint, rid) is not None
    time.sleep(1.2)  # > max_hold_s
    assert stored.counts() == (20, 1, 0)
    with client.app.state.console.sessions() as s:  # type: ignore[attr-defined]
        assert s.get(RunCheckpoint, rid) is None  # would resume before committed data
    assert any("no checkpoint for 1 s" in m for m in stored.events())
    w.put("done", {"end_state": "finished", "end_reason": "done"})
    w.join(5)


def test_a_dead_engine_leaves_the_run_interrupted_at_its_checkpoint(client: TestClient) -> None:
    rid = _run(client)
    stored, done = _Stored(client, rid), []
    w = _writer(client, rid, done)
    w.put("samples", _block(0))
    w.put("cycles", [_cycle(1)])
    w.put("checkpoint", _checkpoint(1))
    w.put("samples", _block(10))
    w.put("cycles", [_cycle(2)])
    lost = {"end_state": "fault", "end_reason": "fault: engine process exited with code -9",
            "engine_lost": True}  # fmt: skip
    w.put("done", lost)
    w.join(5)
    assert done[-1]["end_state"] == "interrupted"
    assert "code -9" in done[-1]["end_reason"] and "resumable" in done[-1]["end_reason"]
    assert stored.counts() == (10, 1, 1)  # what followed the checkpoint was never committed


def test_an_engine_death_before_any_checkpoint_commits_everything(client: TestClient) -> None:
    rid = _run(client)
    stored, done = _Stored(client, rid), []
    w = _writer(client, rid, done)
    w.put("samples", _block(0))
    w.put("cycles", [_cycle(1)])
    w.put("done", {"end_state": "fault", "end_reason": "fault: died", "engine_lost": True})
    w.join(5)
    assert done[-1]["end_state"] == "fault"  # nothing to resume from: a fault, data kept
    assert stored.counts() == (10, 1, 0)
