"""The audit trail (engineer and admin): who did what, newest first, paged and filtered."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated

from fastapi import APIRouter, Query

from ...store import audit
from ..deps import EngineerDep, SessionDep
from ..schemas import AuditPage, AuditPublic

router = APIRouter(prefix="/api/audit", tags=["audit"])


@router.get("", response_model=AuditPage)
def audit_log(
    s: SessionDep,
    _: EngineerDep,
    actor: Annotated[str | None, Query(max_length=80)] = None,
    action: Annotated[
        str | None, Query(max_length=64, description="exact, or a prefix ending in '.' or '*'")
    ] = None,
    target: Annotated[str | None, Query(max_length=120, description="e.g. run:12")] = None,
    since: datetime | None = None,
    until: datetime | None = None,
    limit: Annotated[int, Query(ge=1, le=500)] = 100,
    offset: Annotated[int, Query(ge=0, le=2**31 - 1)] = 0,
) -> AuditPage:
    rows, total = audit.page(
        s,
        actor=actor,
        action=action,
        target=target,
        since=since,
        until=until,
        limit=limit,
        offset=offset,
    )
    return AuditPage(total=total, items=[AuditPublic.model_validate(r) for r in rows])
