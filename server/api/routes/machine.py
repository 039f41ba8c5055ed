"""The machine and the console's health."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter
from sqlalchemy import text

from ..deps import READ, ConsoleDep
from ..schemas import MachinePublic

router = APIRouter(tags=["machine"])


@router.get("/api/machine", response_model=MachinePublic, dependencies=READ)
def machine(console: ConsoleDep) -> MachinePublic:
    a = console.runs.active
    live = a.run_id if a is not None and not a.finished.is_set() else None
    tripped = set(a.status.get("tripped", ())) if (a is not None and live) else set()
    limits = [{**lim, "tripped": lim["name"] in tripped} for lim in console.limits]
    return MachinePublic(
        limits=limits,
        tripped=sorted(tripped),
        station=console.settings.station,
        kind=console.settings.machine,
        name=console.machine.name,
        control_rate_hz=console.machine.rates.control_rate_hz,
        connected=True,
        live_run=live,
        stream_clients=console.hub.clients,
    )


@router.get("/api/health")
def health(console: ConsoleDep) -> dict[str, Any]:
    with console.db.connect() as conn:
        conn.execute(text("SELECT 1"))
    return {"status": "ok", "station": console.settings.station}
