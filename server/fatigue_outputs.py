"""Result files of a fatigue simulation: cycles.csv (every cycle's summary) and its plots.

A fatigue run keeps only the logged cycles' rows (engine.fatigue.recording), so its
timeseries.csv has gaps: the per-cycle summary is its record, plotted against the cycle number
on a log axis as the console's report does, with the hysteresis loops of the logged cycles.
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from engine import channels as ch
from engine.units import WRENCH_NAMES, display_displacement, display_wrench

CYCLE_COLUMNS = ("channel", "cycle", "t_start", "t_end", "peak", "valley", "cmd_peak",
                 "cmd_valley", "disp_peak", "disp_valley", "stiffness", "energy")  # fmt: skip
MAX_LOOPS = 8


def write_cycles_csv(path: Path, cycles: Sequence[dict[str, Any]]) -> None:
    """One row per cycle and channel, SI units (N or N·m, m or rad, N/m or N·m/rad, J)."""
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(CYCLE_COLUMNS)
        for c in cycles:
            w.writerow(["" if c.get(k) is None else c[k] for k in CYCLE_COLUMNS])


def write_fatigue_plots(
    out: Path, data: np.ndarray, cycles: Sequence[dict[str, Any]], channel: str
) -> list[Path]:
    """Peak/valley and stiffness against cycles, and the loops of logged cycles."""
    i = WRENCH_NAMES.index(channel)
    scale, unit = display_wrench(1.0, i)
    mine = [c for c in cycles if c["channel"] == channel]
    written: list[Path] = []
    if mine:
        n = np.array([c["cycle"] for c in mine], dtype=float)
        fig, (a, b) = plt.subplots(2, 1, figsize=(9, 7), sharex=True, constrained_layout=True)
        a.plot(n, [c["peak"] * scale for c in mine], label="peak")
        a.plot(n, [c["valley"] * scale for c in mine], label="valley")
        a.set_ylabel(f"{channel} [{unit}]")
        a.legend()
        a.set_title(f"{channel}: peak/valley and stiffness against cycles")
        k = [np.nan if c["stiffness"] is None else c["stiffness"] for c in mine]
        b.plot(n, k)
        b.set_ylabel("stiffness [SI]")
        b.set_xlabel("cycle")
        b.set_xscale("log")
        written.append(_save(fig, out / "cycles.png"))
    if data.shape[0]:
        t, f = data[:, 0], data[:, ch.INDEX[f"meas_{channel}"]]
        d = data[:, ch.span("disp")][:, i]
        d_scale, d_unit = display_displacement(1.0, i)
        fig, ax = plt.subplots(figsize=(7, 6), constrained_layout=True)
        logged = [c for c in mine if np.any((t >= c["t_start"]) & (t < c["t_end"]))]
        for c in logged[:: max(1, len(logged) // MAX_LOOPS)]:
            m = (t >= c["t_start"]) & (t < c["t_end"])
            ax.plot(d[m] * d_scale, f[m] * scale, lw=0.8, label=f"cycle {c['cycle']}")
        ax.set_xlabel(f"deformation [{d_unit}]")
        ax.set_ylabel(f"{channel} [{unit}]")
        ax.set_title("Hysteresis loops of logged cycles")
        if logged:
            ax.legend(fontsize=8)
        written.append(_save(fig, out / "loops.png"))
    return written


def _save(fig: Any, path: Path) -> Path:
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
