"""Run checkpoints: the latest one per run (the writer saves it, a recovery reads it)."""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Any

from sqlalchemy import delete
from sqlalchemy.orm import Session

from ..db.models import RunCheckpoint


def save(
    session: Session, run_id: int, payload: dict[str, Any], *, rows: int, next_seq: int
) -> None:
    """Replace the run's checkpoint (the caller commits, with the data it covers)."""
    found = session.get(RunCheckpoint, run_id)
    if found is None:
        found = RunCheckpoint(run_id=run_id)
        session.add(found)
    found.taken_at = datetime.now(UTC)
    found.program_time_s = float(payload["program_time_s"])
    found.state = str(payload["state"])
    found.cycles_done = int(payload.get("cycles_done", 0))
    found.rows = rows
    found.next_seq = next_seq
    found.loop_state = payload["loop"]
    found.log_state = payload.get("log")


def get(session: Session, run_id: int) -> RunCheckpoint | None:
    return session.get(RunCheckpoint, run_id)


def discard(session: Session, run_id: int) -> None:
    session.execute(delete(RunCheckpoint).where(RunCheckpoint.run_id == run_id))
