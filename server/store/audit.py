"""The append-only audit trail (the database refuses UPDATE and DELETE on it)."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from ..db.models import AuditEntry


def record(
    session: Session,
    actor: str,
    action: str,
    target: str = "",
    *,
    reason: str = "",
    detail: dict[str, Any] | None = None,
) -> None:
    session.add(
        AuditEntry(
            actor=actor or "anonymous",
            action=action,
            target=target,
            reason=reason,
            detail=detail or {},
        )
    )


def entries(
    session: Session, *, target: str | None = None, limit: int = 200, offset: int = 0
) -> list[AuditEntry]:
    q = select(AuditEntry)
    if target is not None:
        q = q.where(AuditEntry.target == target)
    return list(session.scalars(q.order_by(AuditEntry.id.desc()).limit(limit).offset(offset)))


def page(
    session: Session,
    *,
    actor: str | None = None,
    action: str | None = None,
    target: str | None = None,
    since: datetime | None = None,
    until: datetime | None = None,
    limit: int = 100,
    offset: int = 0,
) -> tuple[list[AuditEntry], int]:
    """Entries newest first, filtered (``action`` ending in ``.`` or ``*`` matches a prefix)."""
    conds = []
    if actor is not None:
        conds.append(AuditEntry.actor == actor)
    if action is not None:
        if action.endswith((".", "*")):
            conds.append(AuditEntry.action.startswith(action.rstrip("*"), autoescape=True))
        else:
            conds.append(AuditEntry.action == action)
    if target is not None:
        conds.append(AuditEntry.target == target)
    if since is not None:
        conds.append(AuditEntry.at >= since)
    if until is not None:
        conds.append(AuditEntry.at <= until)
    total = session.scalar(select(func.count()).select_from(AuditEntry).where(*conds)) or 0
    q = select(AuditEntry).where(*conds).order_by(AuditEntry.id.desc()).limit(limit).offset(offset)
    return list(session.scalars(q)), int(total)
