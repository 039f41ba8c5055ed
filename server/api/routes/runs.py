"""Runs: create, start, pause/resume/stop/abort, status and progress, list, events, cycles."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Literal

from fastapi import APIRouter, Path, Query, status

from ...db.models import Run
from ...errors import Invalid, NotFound
from ...services import limits as limit_service
from ...services.runs import create_run
from ...store import audit
from ...store import checkpoints as checkpoint_store
from ...store import profiles as profile_store
from ...store import runs as store
from ..deps import READ, ConsoleDep, EngineerDep, OperatorDep, SessionDep
from ..schemas import (
    AuditPublic,
    CheckpointPublic,
    CyclePublic,
    EventPublic,
    LimitsChange,
    Override,
    Progress,
    RunCreate,
    RunDetail,
    RunPage,
    RunPublic,
)

router = APIRouter(prefix="/api/runs", tags=["runs"], dependencies=READ)
RunId = Annotated[int, Path(ge=1, le=2**31 - 1, description="run id")]  # an INTEGER key
Command = Literal["pause", "resume", "stop", "abort"]
MAX_CYCLE_ROWS = 10_000  # per page of cycle summaries
MAX_LOG_POINTS = 2_000  # a log-spaced pick is one IN list
DEFAULT_LOG_POINTS = 500


def public(s: SessionDep, console: ConsoleDep, run: Run, *, detail: bool = False) -> RunPublic:
    found = profile_store.by_id(s, run.profile_version_id)
    assert found is not None
    live = console.runs.live_status(run.id)
    data = {
        **{c: getattr(run, c) for c in RunPublic.model_fields if hasattr(run, c)},
        "profile": found[0].name,
        "profile_version": found[1].version,
        "progress": Progress(**live) if live is not None else None,
    }
    if live is not None:
        # the cycles from the engine while it is live: the row gets them only with the results,
        # so a run that ended but is not yet written read a target of 0 from it
        data["cycles_target"] = live["cycles_target"]
        data["cycles_done"] = live["cycles_done"]
        if live["state"] in store.HOLDING:
            # a live run's state comes from the engine; its end state only from the database,
            # which writes it together with the results (never "finished" without figures)
            data["state"] = live["state"]
    if detail:
        ck = checkpoint_store.get(s, run.id)
        checkpoint = None
        if ck is not None:
            size = len(ck.loop_state) + len(ck.log_state or b"")
            checkpoint = CheckpointPublic(
                taken_at=ck.taken_at,
                program_time_s=ck.program_time_s,
                state=ck.state,
                cycles_done=ck.cycles_done,
                rows=ck.rows,
                bytes=size,
            )
        return RunDetail(
            **data,
            specimen_model=run.specimen_model,
            summary=run.summary,
            channels=run.channels,
            checkpoint=checkpoint,
        )
    return RunPublic(**data)


def get_run(s: SessionDep, run_id: int) -> Run:
    run = store.get(s, run_id)
    if run is None:
        raise NotFound(f"run {run_id} not found")
    return run


@router.post("", response_model=RunDetail, status_code=status.HTTP_201_CREATED)
def create(body: RunCreate, s: SessionDep, console: ConsoleDep, who: OperatorDep) -> RunPublic:
    """Create a run of an exact profile version on a specimen; ``start: true`` starts it too."""
    run = create_run(
        s,
        profile_name=body.profile,
        version=body.version,
        variant=body.variant,
        specimen_id=body.specimen_id,
        specimen_model=body.specimen_model,
        controller=body.controller,
        limits=body.limits,
        reason=body.reason,
        actor=who.actor,
        operator=body.operator or who.username,
        pacing=body.pacing or console.settings.default_pacing,
        seed=body.seed,
        station=body.station or console.settings.station,
        machine_kind=console.settings.machine,
        machine=console.machine,
        hexapod=console.hexapod,
        specimen_dirs=console.specimen_dirs(),
    )
    s.commit()
    if body.start:
        console.runs.start(run.id, who.actor)
    s.expire_all()
    return public(s, console, get_run(s, run.id), detail=True)


@router.get("", response_model=RunPage)
def list_runs(
    s: SessionDep,
    console: ConsoleDep,
    state: Annotated[list[str] | None, Query(max_length=16)] = None,
    profile: Annotated[str | None, Query(max_length=80)] = None,
    operator: Annotated[str | None, Query(max_length=80)] = None,
    station: Annotated[str | None, Query(max_length=64)] = None,
    since: datetime | None = None,
    until: datetime | None = None,
    search: Annotated[str | None, Query(max_length=80)] = None,
    limit: Annotated[int, Query(ge=1, le=500)] = 50,
    offset: Annotated[int, Query(ge=0, le=2**31 - 1)] = 0,
) -> RunPage:
    rows, total = store.listing(
        s,
        state=state,
        profile=profile,
        operator=operator,
        station=station,
        since=since,
        until=until,
        search=search,
        limit=limit,
        offset=offset,
    )
    return RunPage(total=total, items=[public(s, console, r) for r in rows])


@router.get("/{run_id}", response_model=RunDetail)
def read(run_id: RunId, s: SessionDep, console: ConsoleDep) -> RunPublic:
    return public(s, console, get_run(s, run_id), detail=True)


@router.post("/{run_id}/start", response_model=RunDetail)
def start(run_id: RunId, s: SessionDep, console: ConsoleDep, who: OperatorDep) -> RunPublic:
    get_run(s, run_id)
    console.runs.start(run_id, who.actor)
    s.expire_all()
    return public(s, console, get_run(s, run_id), detail=True)


@router.put("/{run_id}/limits", response_model=RunDetail, responses={409: {}})
def change_limits(
    run_id: RunId, body: LimitsChange, s: SessionDep, console: ConsoleDep, who: EngineerDep
) -> RunPublic:
    """Replace the limits of a run that has not started; the reason and the old and new
    values go to the audit trail (409 once the run has started)."""
    limit_service.change(s, get_run(s, run_id), body.limits, reason=body.reason, actor=who.actor)
    s.commit()
    return public(s, console, get_run(s, run_id), detail=True)


@router.post("/{run_id}/reset", response_model=RunPublic)
def reset(
    run_id: RunId, body: Override, s: SessionDep, console: ConsoleDep, who: OperatorDep
) -> RunPublic:
    """Clear a latched limit trip (held → cleared; then resume or stop): an override of the
    limits, so it needs a reason; audited with the limits that were latched."""
    why = limit_service.require_reason(body.reason, "a reset of a limit trip")
    get_run(s, run_id)
    console.runs.command(run_id, "reset", who.actor, reason=why)
    return public(s, console, get_run(s, run_id))


@router.post("/{run_id}/recover", response_model=RunDetail, responses={409: {}})
def recover(
    run_id: RunId, body: Override, s: SessionDep, console: ConsoleDep, who: OperatorDep
) -> RunPublic:
    """Continue an interrupted fatigue run from its last checkpoint (the console or its
    engine died while it was live): same run, one continuous cycle count, the interruption on
    the record. Needs a reason (audited); 409 if there is nothing to resume from."""
    why = limit_service.require_reason(body.reason, "recovering an interrupted run")
    get_run(s, run_id)
    console.runs.recover(run_id, who.actor, reason=why)
    s.expire_all()
    return public(s, console, get_run(s, run_id), detail=True)


@router.post("/{run_id}/{command}", response_model=RunPublic)
def command(
    run_id: RunId, command: Command, s: SessionDep, console: ConsoleDep, who: OperatorDep
) -> RunPublic:
    """Pause, resume, stop (controlled unload) or abort (drives off at once) the live run.

    Operator and above; never rate-limited. A latched limit trip is cleared by ``reset``.
    """
    get_run(s, run_id)
    console.runs.command(run_id, command, who.actor)
    return public(s, console, get_run(s, run_id))


@router.get("/{run_id}/events", response_model=list[EventPublic])
def events(
    run_id: RunId,
    s: SessionDep,
    kind: Annotated[str | None, Query(max_length=32)] = None,
    limit: Annotated[int, Query(ge=1, le=10_000)] = 1000,
    offset: Annotated[int, Query(ge=0, le=2**31 - 1)] = 0,
) -> list[object]:
    get_run(s, run_id)
    return list(store.events(s, run_id, kind=kind, limit=limit, offset=offset))


@router.get("/{run_id}/cycles", response_model=list[CyclePublic])
def cycles(
    run_id: RunId,
    s: SessionDep,
    channel: Annotated[str | None, Query(pattern=r"^(Fx|Fy|Fz|Mx|My|Mz)$")] = None,
    first: Annotated[int | None, Query(ge=1, le=2**63 - 1)] = None,
    last: Annotated[int | None, Query(ge=1, le=2**63 - 1)] = None,
    limit: Annotated[int, Query(ge=1, le=MAX_CYCLE_ROWS)] = 1000,
    offset: Annotated[int, Query(ge=0, le=2**31 - 1)] = 0,
    every: Annotated[
        int, Query(ge=1, le=10**9, description="only cycles that are multiples of this")
    ] = 1,
    spacing: Annotated[
        Literal["linear", "log"],
        Query(description="log: about ``points`` cycles evenly spaced on a log cycle axis"),
    ] = "linear",
    points: Annotated[
        int | None, Query(ge=2, le=MAX_LOG_POINTS, description="with spacing=log")
    ] = None,
    waveform: Annotated[
        bool | None, Query(description="only cycles whose full samples are (not) stored")
    ] = None,
) -> list[object]:
    """Per-cycle summaries (peak, valley, mean, range, stiffness, energy per channel).

    A fatigue run has one per cycle, up to 10^7: page with ``first``/``last``, ``limit`` and
    ``offset``, thin with ``every``, or take a log-spaced pick for a log cycle axis.
    """
    get_run(s, run_id)
    if first is not None and last is not None and last < first:
        raise Invalid(f"last: {last} is before first ({first})", field="last", limit=first)
    numbers = None
    if spacing == "log":
        for name, value, default in (("every", every, 1), ("offset", offset, 0)):
            if value != default:
                raise Invalid(f"{name}: not with spacing=log (it picks the cycles)", field=name)
        top = last or store.last_cycle(s, run_id, channel)
        numbers = store.log_spaced(first or 1, top, points or DEFAULT_LOG_POINTS)
    elif points is not None:
        raise Invalid("points: only with spacing=log", field="points")
    return list(
        store.cycles(
            s,
            run_id,
            channel=channel,
            first=first,
            last=last,
            limit=limit,
            offset=offset,
            every=every,
            numbers=numbers,
            waveform=waveform,
        )
    )


@router.get("/{run_id}/audit", response_model=list[AuditPublic])
def run_audit(run_id: RunId, s: SessionDep) -> list[object]:
    get_run(s, run_id)
    return list(audit.entries(s, target=f"run:{run_id}"))
