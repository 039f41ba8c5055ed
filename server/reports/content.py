"""The report as display-ready sections: what both the HTML and the PDF renderer lay out.

Building the content once, from the one :class:`RunReport`, is what keeps the two documents the
same: the renderers only decide how a field list, a table, a block of text or a plot looks.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from typing import Any

from engine.units import DOF_NAMES, WRENCH_NAMES

from . import fmt
from .fatigue import fatigue_rows
from .layout import ReportContent, Section, Table
from .life import life_plots, result_fields
from .model import RunReport
from .plots import report_plots
from .results import results_tables

CYCLE_ROWS = 10  # the cycle table shows the first and last this many rows
TRIP_KINDS = ("fault", "limit", "trip", "interlock")


def _summary(r: RunReport) -> Section:
    duration = fmt.DASH
    if r.started_at is not None and r.ended_at is not None:
        duration = f"{(r.ended_at - r.started_at).total_seconds():.1f} s"
    fields = (
        ("Run", str(r.run_id)),
        ("Profile", f"{r.profile.name} v{r.profile.version} ({r.profile.variant_name or '—'})"),
        ("Specimen", r.specimen.id),
        ("Station", r.station.name),
        ("Operator", r.operator or fmt.DASH),
        ("Created", fmt.when(r.created_at)),
        ("Started", fmt.when(r.started_at)),
        ("Ended", fmt.when(r.ended_at)),
        ("Duration", duration),
        ("End state", r.end_state),
        ("End reason", r.end_reason or fmt.DASH),
    )
    return Section("summary", "Summary", fields=fields)


def _machine(r: RunReport) -> Section:
    rate = r.station.control_rate_hz
    fields = (
        ("Name", r.station.name),
        ("Kind", r.station.kind),
        ("Control rate", f"{rate:g} Hz (period {1e3 / rate:.4g} ms)" if rate > 0 else fmt.DASH),
    )
    return Section("machine", "Machine", fields=fields)


def _stiffness_text(values: Sequence[float] | None) -> str:
    if values is None or len(values) != 6:
        return fmt.DASH
    pairs = enumerate(zip(DOF_NAMES, values, strict=True))
    return ", ".join(f"{n} {fmt.stiffness(v, i)}" for i, (n, v) in pairs)


def _specimen(r: RunReport) -> Section:
    s = r.specimen
    geometry = tuple(fmt.geometry_item(k, v) for k, v in s.geometry.items() if not fmt.missing(v))
    fields = (
        ("ID", s.id),
        ("Material", s.material or fmt.DASH),
        *(geometry or (("Geometry", fmt.DASH),)),
        ("Nominal stiffness", _stiffness_text(s.stiffness)),
        ("Notes", s.notes or fmt.DASH),
    )
    return Section("specimen", "Specimen", fields=fields)


def _method(r: RunReport) -> Section:
    doc = r.profile.document
    fields = (
        ("Profile", r.profile.name),
        ("Version", str(r.profile.version)),
        ("Variant", r.profile.variant_name or fmt.DASH),
        ("Title", str(doc.get("title") or fmt.DASH)),
        ("Reference", str(doc.get("reference") or fmt.DASH)),
        ("Duration", f"{doc['duration_s']:g} s" if "duration_s" in doc else fmt.DASH),
    )
    note = "The exact profile document of this version (SI units: N, N·m, s, Hz):"
    return Section("method", "Test method", fields=fields, text=fmt.yaml_text(doc), note=note)


def _controller(r: RunReport) -> Section:
    settings = dict(r.controller)
    nominal = settings.pop("nominal_stiffness", None)
    fields = [*fmt.flatten(settings)]
    if nominal is not None:
        fields.append(("nominal_stiffness", _stiffness_text(nominal)))
    return Section("controller", "Controller settings", fields=tuple(fields))


def _results(r: RunReport, plots: bool) -> Section:
    pictures = tuple(report_plots(r.data)) if plots else ()
    note = "" if r.data is not None else "No sample data: peak/valley accuracy and plots omitted."
    return Section("results", "Results", tables=tuple(results_tables(r)), plots=pictures, note=note)


def _cycle_row(c: Mapping[str, Any]) -> tuple[str, ...]:
    channel = str(c.get("channel", ""))
    name = channel.rsplit("_", 1)[-1]
    if name in WRENCH_NAMES:
        i = fmt.dof_index(name)
        values = [fmt.wrench(c.get(k), i) for k in ("peak", "valley", "mean", "range")]
    else:
        values = [fmt.num(c.get(k)) for k in ("peak", "valley", "mean", "range")]
    return (str(c.get("cycle", fmt.DASH)), channel, *values)


def _cycles(r: RunReport, limit: int) -> Section:
    if not r.cycles:
        return Section("cycles", "Cycles", note="No cycle summaries were recorded for this run.")
    rows = [_cycle_row(c) for c in r.cycles]
    note = f"{len(rows)} cycle rows."
    total = r.cycles_total
    if total is not None and total > len(rows):  # only the first and last rows were loaded
        omitted = total - len(rows)
        half = len(rows) // 2
        gap = (f"… {omitted} rows omitted …", "", "", "", "", "")
        rows = [*rows[:half], gap, *rows[half:]]
        note = f"{total} cycle rows; the first and last {half} are shown."
    elif len(rows) > 2 * limit:
        omitted = len(rows) - 2 * limit
        gap = (f"… {omitted} rows omitted …", "", "", "", "", "")
        rows = [*rows[:limit], gap, *rows[-limit:]]
        note = f"{len(r.cycles)} cycle rows; the first and last {limit} are shown."
    table = Table(("Cycle", "Channel", "Peak", "Valley", "Mean", "Range"), tuple(rows))
    return Section("cycles", "Cycles", tables=(table,), note=note)


def _events(r: RunReport) -> Section:
    rows, marked = [], set()
    for n, e in enumerate(r.events):
        kind = str(e.get("kind", ""))
        if any(k in kind.lower() for k in TRIP_KINDS):
            marked.add(n)
        t = e.get("t")
        rows.append((fmt.DASH if t is None else f"{float(t):.3f}", kind, str(e.get("message", ""))))
    table = Table(("t [s]", "Kind", "Message"), tuple(rows), marked=frozenset(marked))
    note = f"{len(rows)} events; limit trips and faults: {len(marked)}."
    return Section("events", "Events and limit trips", tables=(table,) if rows else (), note=note)


def _interruptions(r: RunReport) -> Section | None:
    """Where the console or its engine died and the run was recovered from a checkpoint."""
    found = [e.get("data") or {} for e in r.events if e.get("kind") == "interruption"]
    if not found:
        return None

    def at(value: Any) -> str:
        return fmt.DASH if not value else str(value).replace("T", " ")[:19] + " UTC"

    rows = tuple(
        (
            str(n),
            at(d.get("interrupted_at")),
            f"cycle {d.get('checkpoint_cycles')} · "
            f"t = {float(d.get('checkpoint_program_time_s') or 0.0):.1f} s",
            at(d.get("checkpoint_at")),
            at(d.get("resumed_at")),
            str(d.get("resumed_by", fmt.DASH)),
            str(d.get("reason") or fmt.DASH),
        )
        for n, d in enumerate(found, 1)
    )
    table = Table(
        ("#", "Interrupted", "Resumed from", "Checkpoint taken", "Resumed", "By", "Reason"), rows
    )
    note = (
        f"{len(rows)} interruption(s). The test went on from the checkpoint: the cycle count "
        "is continuous, the stored data end at the checkpoint and resume after it. Cycles "
        "applied between the checkpoint and the crash are not in the record."
    )
    return Section("interruptions", "Interruptions", tables=(table,), note=note)


def _audit(r: RunReport) -> Section:
    def text(value: Any) -> str:
        if isinstance(value, Mapping | list):
            return json.dumps(value, ensure_ascii=False, default=str)
        return fmt.DASH if fmt.missing(value) else str(value)

    rows = tuple(
        (
            fmt.when(a["at"]) if hasattr(a.get("at"), "strftime") else text(a.get("at")),
            text(a.get("actor")),
            text(a.get("action")),
            text(a.get("reason") or None),
            text(a.get("detail") or None),  # e.g. a limit change's old and new values
        )
        for a in r.audit
    )
    table = Table(("At", "Actor", "Action", "Reason", "Detail"), rows)
    note = "" if rows else "No audit entries for this run."
    return Section("audit", "Audit trail", tables=(table,) if rows else (), note=note)


def _fatigue_results(r: RunReport, plots: bool) -> Section | None:
    if r.fatigue is None:
        return None
    pictures = tuple(life_plots(r.fatigue)) if plots else ()
    note = (
        "Cycles to failure or runout against the specimen preset's life curve; trends of every "
        "cycle's summary (log-spaced picks) and the loops of cycles whose full samples are stored."
    )
    return Section(
        "fatigue-results",
        "Fatigue results",
        fields=(*result_fields(r.fatigue), ("End reason", r.end_reason or fmt.DASH)),
        plots=pictures,
        note=note,
    )


def _fatigue(r: RunReport) -> Section:
    table = Table(("Item", "Value", "Standard"), tuple(fatigue_rows(r)))
    note = "Report items of ASTM E466/E468 (and E606 for strain control); — where not applicable."
    return Section("fatigue", "Fatigue report fields", tables=(table,), note=note)


def build_content(
    report: RunReport, *, plots: bool = True, cycle_rows: int = CYCLE_ROWS
) -> ReportContent:
    """All sections of a run report, as display strings and PNG plots."""
    subtitle = f"Run {report.run_id} · {report.station.name} · {report.end_state}"
    life = _fatigue_results(report, plots)
    stops = _interruptions(report)
    sections = (
        _summary(report),
        _machine(report),
        _specimen(report),
        _method(report),
        _controller(report),
        _results(report, plots),
        *((life,) if life is not None else ()),
        _cycles(report, cycle_rows),
        *((stops,) if stops is not None else ()),
        _events(report),
        _audit(report),
        _fatigue(report),
    )
    return ReportContent(report.title, subtitle, sections)
