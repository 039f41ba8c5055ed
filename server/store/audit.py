"""The append-only audit trail (the database refuses UPDATE and DELETE on it)."""

from __future__ import annotations

from typing import Any

from sqlalchemy import select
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
