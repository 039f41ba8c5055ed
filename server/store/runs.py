"""Runs, their events and cycles: queries and the few updates the run manager makes."""

from __future__ import annotations

from collections.abc import Sequence
from datetime import UTC, datetime
from typing import Any

from sqlalchemy import func, select, update
from sqlalchemy.orm import Session

from ..db.models import HOLDING_STATES, Event, Profile, ProfileVersion, Run, RunCheckpoint
from . import cycles as cycle_store

# States in which a run holds its machine (the database is the arbiter between consoles).
HOLDING = HOLDING_STATES
# What a run ends as; "interrupted": the console died while it was live.
ENDED = ("finished", "aborted", "fault", "tripped", "interrupted", "failed")


def get(session: Session, run_id: int) -> Run | None:
    return session.get(Run, run_id)


def holder(session: Session, station: str, *, exclude: int | None = None) -> Run | None:
    q = select(Run).where(Run.station == station, Run.state.in_(HOLDING))
    if exclude is not None:
        q = q.where(Run.id != exclude)
    return session.scalar(q.order_by(Run.id).limit(1))


def listing(
    session: Session,
    *,
    state: Sequence[str] | None = None,
    profile: str | None = None,
    operator: str | None = None,
    station: str | None = None,
    since: datetime | None = None,
    until: datetime | None = None,
    search: str | None = None,
    limit: int = 50,
    offset: int = 0,
) -> tuple[list[Run], int]:
    q = select(Run)
    if state:
        q = q.where(Run.state.in_(state))
    if profile:
        q = (
            q.join(ProfileVersion, ProfileVersion.id == Run.profile_version_id)
            .join(Profile, Profile.id == ProfileVersion.profile_id)
            .where(Profile.name == profile)
        )
    if operator:
        q = q.where(Run.operator == operator)
    if station:
        q = q.where(Run.station == station)
    if since:
        q = q.where(Run.created_at >= since)
    if until:
        q = q.where(Run.created_at <= until)
    if search:
        q = q.where(Run.end_reason.ilike(f"%{search}%") | Run.operator.ilike(f"%{search}%"))
    total = session.scalar(select(func.count()).select_from(q.subquery())) or 0
    rows = session.scalars(q.order_by(Run.id.desc()).limit(limit).offset(offset)).all()
    return list(rows), int(total)


def events(
    session: Session, run_id: int, *, kind: str | None = None, limit: int = 1000, offset: int = 0
) -> list[Event]:
    q = select(Event).where(Event.run_id == run_id)
    if kind:
        q = q.where(Event.kind == kind)
    return list(session.scalars(q.order_by(Event.id).limit(limit).offset(offset)))


# Cycle summaries, packed in blocks (server.store.cycles): the queries are the block store's.
cycles = cycle_store.read
last_cycle = cycle_store.last_cycle


def log_spaced(first: int, last: int, points: int) -> list[int]:
    """About ``points`` cycle numbers from first to last, evenly spaced on a log axis (each once;
    every cycle when the range holds fewer)."""
    if last < first:
        return []
    if last - first + 1 <= points:
        return list(range(first, last + 1))
    ratio = (last / first) ** (1.0 / (points - 1)) if points > 1 else 1.0
    out: list[int] = []
    x = float(first)
    for _ in range(points):
        n = min(last, round(x))
        if not out or n > out[-1]:
            out.append(n)
        x *= ratio
    if out[-1] != last:
        out.append(last)
    return out


def mark_interrupted(session: Session, station: str) -> list[int]:
    """At start after a crash: live runs of this station did not end; say so, keep their data.

    A run with a checkpoint (a fatigue run) can be recovered from it; its end reason says so.
    """
    ids = list(
        session.scalars(select(Run.id).where(Run.station == station, Run.state.in_(HOLDING)))
    )
    reason = "interrupted: the console stopped while the run was live"
    for run_id in ids:
        ck = session.get(RunCheckpoint, run_id)
        resumable = (
            ""
            if ck is None
            else (
                f"; resumable from its checkpoint at cycle {ck.cycles_done} "
                f"(program time {ck.program_time_s:.1f} s)"
            )
        )
        session.execute(
            update(Run)
            .where(Run.id == run_id)
            .values(state="interrupted", ended_at=datetime.now(UTC), end_reason=reason + resumable)
        )
    return ids


def add_event(
    session: Session, run_id: int, t: float, kind: str, *, message: str, data: dict[str, Any]
) -> None:
    """An event the console itself records on a run (the engine's come through the writer)."""
    session.add(Event(run_id=run_id, t=t, kind=kind, message=message, data=data))


def set_fields(session: Session, run_id: int, **values: Any) -> None:
    session.execute(update(Run).where(Run.id == run_id).values(**values))
