"""Results of a run: samples as CSV / Parquet / JSON (streamed), and the report as PDF or HTML."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Annotated, Literal

from fastapi import APIRouter, Query
from fastapi.responses import HTMLResponse, Response, StreamingResponse

from engine import channels as ch

from ... import export
from ...errors import Invalid, TooLarge
from ...reports import render_html, render_pdf
from ...services.reports import build_report
from ...store import runs as run_store
from ...store import samples as sample_store
from ..deps import READ, ConsoleDep, ExportQuota, SessionDep
from .runs import RunId, get_run

router = APIRouter(prefix="/api/runs", tags=["results"], dependencies=READ)
Format = Literal["csv", "parquet", "json", "jsonl"]
MEDIA = {
    "csv": "text/csv",
    "parquet": "application/vnd.apache.parquet",
    "json": "application/json",
    "jsonl": "application/jsonl",
}


def _cycle_window(s: SessionDep, run_id: int, first: int | None, last: int | None) -> tuple:
    """Cycles → a time range, from the run's cycle table (primary channel: the first one)."""
    t0 = t1 = None
    if first is not None:
        rows = run_store.cycles(s, run_id, first=first, last=first, limit=6)
        if not rows:
            raise Invalid(f"cycle_from: run {run_id} has no cycle {first}", field="cycle_from")
        t0 = min(r.t_start for r in rows)
    if last is not None:
        rows = run_store.cycles(s, run_id, first=last, last=last, limit=6)
        if not rows:
            raise Invalid(f"cycle_to: run {run_id} has no cycle {last}", field="cycle_to")
        t1 = max(r.t_end for r in rows)
    return t0, t1


@router.get(
    "/{run_id}/data",
    response_class=StreamingResponse,
    responses={200: {"content": {m: {} for m in MEDIA.values()}}, 413: {}, 422: {}, 429: {}},
    dependencies=[ExportQuota],
)
def data(
    run_id: RunId,
    s: SessionDep,
    console: ConsoleDep,
    format: Format = "csv",
    channels: Annotated[
        str | None, Query(max_length=4000, description="comma-separated channel names")
    ] = None,
    t0: Annotated[float | None, Query(description="from time [s]")] = None,
    t1: Annotated[float | None, Query(description="to time [s]")] = None,
    cycle_from: Annotated[int | None, Query(ge=1, le=2**63 - 1)] = None,
    cycle_to: Annotated[int | None, Query(ge=1, le=2**63 - 1)] = None,
    every: Annotated[int, Query(ge=1, le=1_000_000, description="keep every n-th row")] = 1,
    units_row: bool = False,
) -> StreamingResponse:
    """The run's samples, one row per control tick (SI units; docs/timeseries.md)."""
    run = get_run(s, run_id)
    names = list(run.channels)
    cols = [c.strip() for c in channels.split(",")] if channels else None
    if cycle_from is not None or cycle_to is not None:
        c0, c1 = _cycle_window(s, run_id, cycle_from, cycle_to)
        t0 = c0 if t0 is None else max(t0, c0) if c0 is not None else t0
        t1 = c1 if t1 is None else min(t1, c1) if c1 is not None else t1
    cap = console.settings.export_max_rows
    try:
        export.make_window(names, columns=cols, t0=t0, t1=t1, every=every, max_rows=cap)
        planned = export.planned_rows(
            run.rows, 1.0 / run.control_rate_hz, t0=t0, t1=t1, every=every
        )
        export.check_row_cap(planned, cap)
    except export.RowLimitExceeded as err:
        raise TooLarge(
            f"the export would hold {err.rows} rows; the limit is {cap} (use t0/t1 or every)",
            field="every",
            limit=cap,
        ) from None
    except export.ExportError as err:
        raise Invalid(str(err), field="channels" if "channel" in str(err) else "t0") from None

    sessions = console.sessions
    n = len(names)

    def read_blocks() -> Iterator:
        with sessions() as own:  # the request's session closes before the body streams
            yield from sample_store.iter_blocks(own, run_id, n, t0=t0, t1=t1)

    source = read_blocks()

    kw = {"columns": cols, "t0": t0, "t1": t1, "every": every, "max_rows": cap}
    units = dict(ch.UNITS)
    if format == "csv":
        body = export.iter_csv(source, names, units_row=units_row, units=units, **kw)
    elif format == "jsonl":
        body = export.iter_jsonl(source, names, **kw)
    elif format == "json":
        body = export.iter_json(source, names, units=units, **kw)
    else:
        meta = {"run_id": run_id, "station": run.station, "rate_hz": run.control_rate_hz}
        body = export.iter_parquet(source, names, units=units, metadata=meta, **kw)
    filename = f"run-{run_id}.{format}"

    def streamed() -> Iterator[bytes]:
        # An exporter stops reading at t1 or the row cap: close the block reader then, so its
        # session goes back to the pool now rather than whenever the garbage collector runs.
        try:
            yield from body
        finally:
            source.close()

    return StreamingResponse(
        streamed(),
        media_type=MEDIA[format],
        headers={"Content-Disposition": f'attachment; filename="{filename}"'},
    )


@router.get(
    "/{run_id}/report",
    responses={200: {"content": {"application/pdf": {}, "text/html": {}}}, 429: {}},
    response_class=Response,
    dependencies=[ExportQuota],
)
def report(run_id: RunId, s: SessionDep, format: Literal["pdf", "html"] = "pdf") -> Response:
    """The run's report (machine, specimen, exact profile version, results, plots, events)."""
    model = build_report(s, run_id)
    if format == "html":
        return HTMLResponse(render_html(model))
    return Response(
        render_pdf(model),
        media_type="application/pdf",
        headers={"Content-Disposition": f'attachment; filename="run-{run_id}-report.pdf"'},
    )
