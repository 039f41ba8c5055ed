"""A run's report model, filled from the store (used by the API and ``hexatest report``)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray
from sqlalchemy.orm import Session

from engine import channels as ch
from engine.fatigue import FatigueConfig, LifeModel
from engine.units import WRENCH_NAMES

from ..db.models import Run
from ..errors import NotFound
from ..reports import ProfileInfo, RunReport, SpecimenInfo, Station
from ..reports.model import FatigueResult
from ..store import audit
from ..store import cycles as cycle_store
from ..store import profiles as profile_store
from ..store import runs as run_store
from ..store import samples as sample_store
from ..store import specimens as specimen_store
from ..store.cycles import Cycle

PLOT_ROWS = 100_000  # reports plot a decimated copy of long runs
TABLE_ROWS = 10  # a fatigue run's cycle table: the first and last this many rows
TREND_POINTS = 400  # log-spaced cycle summaries for the trend plots
LOOPS = 6  # hysteresis loops drawn


def _cycle_dict(c: Cycle) -> dict[str, Any]:
    return {
        "cycle": c.cycle,
        "channel": c.channel,
        "peak": c.peak,
        "valley": c.valley,
        "mean": 0.5 * (c.peak + c.valley),
        "range": c.peak - c.valley,
        "disp_peak": c.disp_peak,
        "disp_valley": c.disp_valley,
        "stiffness": c.stiffness,
        "energy": c.energy,
        "t_start": c.t_start,
        "t_end": c.t_end,
    }


def _life_model(specimen_model: Mapping[str, Any]) -> LifeModel | None:
    raw = specimen_model.get("fatigue")
    if not isinstance(raw, Mapping):
        return None
    try:
        cfg = FatigueConfig.model_validate(raw)
    except ValueError:
        return None
    return LifeModel(cfg.material.build(), cfg.life_model, cfg.mean_stress)


def _loops(
    data: NDArray[np.float64] | None, logged: list[dict[str, Any]], channel: str
) -> list[tuple[int, NDArray[np.float64], NDArray[np.float64]]]:
    """Load and displacement of up to LOOPS logged cycles, spread over the test (the last one
    always)."""
    if data is None or not logged:
        return []
    pick = sorted({round(i) for i in np.linspace(0, len(logged) - 1, min(LOOPS, len(logged)))})
    i = WRENCH_NAMES.index(channel)
    t = data[:, 0]
    out = []
    for c in (logged[k] for k in pick):
        rows = data[(t >= c["t_start"]) & (t <= c["t_end"])]
        if rows.shape[0] >= 4:
            x = rows[:, ch.span("disp")][:, i]
            f = rows[:, ch.span("meas")][:, i]
            out.append((int(c["cycle"]), x.copy(), f.copy()))
    return out


def _fatigue(
    s: Session, run: Run, document: Mapping[str, Any], data: NDArray[np.float64] | None
) -> tuple[FatigueResult | None, list[dict[str, Any]], int | None]:
    """The fatigue results, the cycle table's rows (first and last) and the number of rows."""
    section = document.get("fatigue")
    if not isinstance(section, Mapping):
        return None, [], None
    channel = str(section.get("channel", "Fz"))
    total = cycle_store.count(s, run.id)
    first = run_store.cycles(s, run.id, limit=TABLE_ROWS)
    last = run_store.cycles(s, run.id, limit=TABLE_ROWS, offset=max(TABLE_ROWS, total - TABLE_ROWS))
    top = run_store.last_cycle(s, run.id, channel)
    trend = (
        run_store.cycles(
            s, run.id, channel=channel, numbers=run_store.log_spaced(1, top, TREND_POINTS)
        )
        if top
        else []
    )
    logged = run_store.cycles(s, run.id, channel=channel, waveform=True, limit=10_000)
    end = next((e.data for e in run_store.events(s, run.id, kind="end_of_test") if e.data), {})
    geometry = (run.specimen_model or {}).get("geometry", {}) or {}
    area = geometry.get("area_m2")
    if area is None and geometry.get("diameter_m"):
        area = math.pi * float(geometry["diameter_m"]) ** 2 / 4
    result = FatigueResult(
        channel=channel,
        control=str(section.get("control", "force")),
        cycles=int(end.get("cycle") or top),
        end_kind=end.get("kind"),
        trend=[_cycle_dict(c) for c in trend],
        loops=_loops(data, [_cycle_dict(c) for c in logged], channel),
        life=_life_model(run.specimen_model or {}),
        area_m2=float(area) if area else None,
        gauge_length_m=geometry.get("gauge_length_m"),
    )
    rows = [_cycle_dict(c) for c in first] + [_cycle_dict(c) for c in last]
    return result, rows, total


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
    fatigue, cycles, cycles_total = _fatigue(s, run, pv.document, data)
    if fatigue is None:
        cycles = [_cycle_dict(c) for c in run_store.cycles(s, run_id, limit=100_000)]
    events = [
        {"t": e.t, "kind": e.kind, "message": e.message, "data": e.data}
        for e in run_store.events(s, run_id)
    ]
    trail = [
        {"at": a.at, "actor": a.actor, "action": a.action, "reason": a.reason, "detail": a.detail}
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
        control_mode=fatigue.control if fatigue is not None else "force",
        fatigue=fatigue,
        cycles_total=cycles_total,
    )
