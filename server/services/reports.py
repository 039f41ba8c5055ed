"""A run's report model, filled from the store (used by the API and ``hexatest report``)."""

from __future__ import annotations

import math

from sqlalchemy.orm import Session

from ..errors import NotFound
from ..reports import ProfileInfo, RunReport, SpecimenInfo, Station
from ..store import audit
from ..store import profiles as profile_store
from ..store import runs as run_store
from ..store import samples as sample_store
from ..store import specimens as specimen_store

PLOT_ROWS = 100_000  # reports plot a decimated copy of long runs


def build_report(s: Session, run_id: int) -> RunReport:
    run = run_store.get(s, run_id)
    if run is None:
        raise NotFound(f"run {run_id} not found")
    found = profile_store.by_id(s, run.profile_version_id)
    assert found is not None
    prow, pv = found
    model = run.specimen_model
    record = specimen_store.get(s, run.specimen_id) if run.specimen_id is not None else None
    stiffness = model.get("stiffness")
    specimen = SpecimenInfo(
        id=record.code if record is not None else f"model:{model.get('name', '?')}",
        material=(record.material if record is not None else "") or model.get("material", ""),
        geometry=(record.geometry if record is not None else None) or model.get("geometry", {}),
        notes=record.notes if record is not None else model.get("description", ""),
        stiffness=stiffness if isinstance(stiffness, list) and len(stiffness) == 6 else None,
    )
    stride = max(1, math.ceil(run.rows / PLOT_ROWS)) if run.rows else 1
    data = sample_store.load_all(s, run_id, len(run.channels), stride=stride) if run.rows else None
    cycles = [
        {
            "cycle": c.cycle,
            "channel": c.channel,
            "peak": c.peak,
            "valley": c.valley,
            "mean": 0.5 * (c.peak + c.valley),
            "range": c.peak - c.valley,
        }
        for c in run_store.cycles(s, run_id, limit=100_000)
    ]
    events = [{"t": e.t, "kind": e.kind, "message": e.message} for e in run_store.events(s, run_id)]
    trail = [
        {"at": a.at, "actor": a.actor, "action": a.action, "detail": a.reason or str(a.detail)}
        for a in reversed(audit.entries(s, target=f"run:{run_id}"))
    ]
    title = pv.document.get("title") or prow.name
    return RunReport(
        run_id=run.id,
        title=f"Run {run.id}: {title}",
        station=Station(run.station, run.machine_kind, run.control_rate_hz),
        specimen=specimen,
        profile=ProfileInfo(prow.name, pv.version, pv.document, run.variant),
        controller=run.controller,
        operator=run.operator,
        created_at=run.created_at,
        started_at=run.started_at,
        ended_at=run.ended_at,
        end_state=run.state,
        end_reason=run.end_reason,
        figures=(run.summary or {}).get("figures", {}),
        data=data,
        cycles=cycles,
        events=events,
        audit=trail,
    )
