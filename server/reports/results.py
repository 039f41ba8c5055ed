"""The results tables of a report: following error, peak/valley accuracy, stiffness, a drop."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from engine import channels as ch

from . import fmt
from .layout import Table
from .metrics import peak_valley
from .model import RunReport


def _error(fraction: float, amplitude: float, i: int) -> str:
    """A relative error with its size in display units: '1.19 % (0.239 kN)'."""
    if fmt.missing(fraction):
        return fmt.DASH
    return f"{fmt.pct(fraction)} ({fmt.wrench(fraction * amplitude, i, 3)})"


def following_table(dofs: list[Mapping[str, Any]]) -> Table:
    """Per loaded DOF: amplitude, following error p95/max/RMS, square-wave overshoot."""
    rows = []
    for f in dofs:
        i, a = fmt.dof_index(f["dof"]), float(f["amplitude"])
        rows.append(
            (
                f["dof"],
                fmt.wrench(a, i),
                _error(f["error_p95"], a, i),
                _error(f["error_max"], a, i),
                _error(f.get("error_rms", float("nan")), a, i),
                fmt.DASH if f.get("overshoot") is None else _error(f["overshoot"], a, i),
            )
        )
    columns = ("DOF", "Amplitude", "Error p95", "Error max", "Error RMS", "Overshoot")
    caption = "Following error |command − measured|, relative to the amplitude and absolute."
    return Table(columns, tuple(rows), caption=caption)


def accuracy_table(report: RunReport, dofs: list[Mapping[str, Any]]) -> Table:
    """Per loaded DOF: worst peak and valley error, stiffness estimate error, final stiffness."""
    data = report.data
    last = data[-1] if data is not None and len(data) else None
    rows = []
    for f in dofs:
        i, a = fmt.dof_index(f["dof"]), float(f["amplitude"])
        pv = peak_valley(data, i, a) if data is not None else None
        k_est = last[ch.span("kest")][i] if last is not None else None
        k_true = last[ch.span("ktrue")][i] if last is not None else None
        rows.append(
            (
                f["dof"],
                fmt.DASH if pv is None else _error(pv.peak_error, a, i),
                fmt.DASH if pv is None else _error(pv.valley_error, a, i),
                fmt.pct(f.get("stiffness_error_max")),
                fmt.stiffness(None if k_est is None else float(k_est), i),
                fmt.stiffness(None if k_true is None else float(k_true), i),
            )
        )
    columns = ("DOF", "Peak error", "Valley error", "Stiffness error max", "k est (end)", "k true")
    caption = (
        "Worst measured peak and valley minus the commanded one (+ = beyond the command); "
        "stiffness error |k_est − k_true|/k_true where loaded; stiffness at the end of the run."
    )
    return Table(columns, tuple(rows), caption=caption)


def drop_table(drops: list[Mapping[str, Any]]) -> Table:
    """A stiffness drop (paper case 5.2): error before and after, stiffness error, gain ratio."""
    rows = tuple(
        (
            d["dof"],
            fmt.pct(d["error_before"]),
            fmt.pct(d["error_after"]),
            f"{d['ratio']:.2f}×",
            fmt.pct(d["stiffness_error_after"]),
            f"{d['gain_ratio']:.2f}×",
        )
        for d in drops
    )
    columns = ("DOF", "Error p95 before", "after", "after/before", "Stiffness err after", "Gains")
    caption = "Stiffness drop: following error p95 before and after, and the adaptive gain ratio."
    return Table(columns, rows, caption=caption)


def results_tables(report: RunReport) -> list[Table]:
    """All results tables of a run (none when it has no figures)."""
    dofs = list(report.figures.get("dofs", []))
    if not dofs:
        return []
    tables = [following_table(dofs), accuracy_table(report, dofs)]
    if report.figures.get("drop"):
        tables.append(drop_table(list(report.figures["drop"])))
    return tables
