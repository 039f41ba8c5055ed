"""Operations: readiness and Prometheus metrics (health is in machine.py)."""

from __future__ import annotations

from typing import Any

from alembic.runtime.migration import MigrationContext
from alembic.script import ScriptDirectory
from fastapi import APIRouter
from fastapi.responses import JSONResponse, Response
from prometheus_client import CONTENT_TYPE_LATEST, generate_latest

from ...db.migrate import alembic_config
from ..deps import ConsoleDep

router = APIRouter(tags=["operations"])


@router.get("/api/ready", responses={503: {"description": "not ready; the reasons are listed"}})
def ready(console: ConsoleDep) -> JSONResponse:
    """Ready to take runs: database reachable and at the latest migration, machine configured."""
    problems: list[str] = []
    checks: dict[str, Any] = {}
    try:
        with console.db.connect() as conn:
            current = MigrationContext.configure(conn).get_current_revision()
        head = ScriptDirectory.from_config(alembic_config(str(console.db.url))).get_current_head()
        checks["database"] = {"revision": current, "head": head}
        if current != head:
            problems.append(f"database at revision {current}, code expects {head}")
    except Exception as err:  # readiness reports, it never raises
        problems.append(f"database unreachable: {type(err).__name__}")
    checks["machine"] = {"kind": console.settings.machine, "name": console.machine.name}
    body = {"ready": not problems, "problems": problems, "checks": checks}
    return JSONResponse(body, status_code=200 if not problems else 503)


@router.get("/metrics", response_class=Response, responses={200: {"content": {"text/plain": {}}}})
def metrics(console: ConsoleDep) -> Response:
    """Prometheus exposition format."""
    return Response(generate_latest(console.metrics), media_type=CONTENT_TYPE_LATEST)
