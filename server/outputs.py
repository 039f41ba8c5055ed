"""Result files of a run: timeseries.csv, the figures for summary.json, and PNG plots."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from engine import analysis
from engine import channels as ch
from engine.commands import Program
from engine.units import (
    DOF_NAMES,
    WRENCH_NAMES,
    display_displacement,
    display_stiffness,
    display_wrench,
)


def write_timeseries_csv(path: Path, data: np.ndarray) -> None:
    """One row per control tick, SI units; the header is the channel names (docs/timeseries.md)."""
    np.savetxt(path, data, delimiter=",", header=",".join(ch.NAMES), comments="", fmt="%.10g")


def read_timeseries_csv(path: Path) -> np.ndarray:
    return np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


def _amplitudes(program: Program) -> tuple[np.ndarray, np.ndarray]:
    amps = np.zeros(6)
    square = np.zeros(6, dtype=bool)
    for info in program.channel_info():
        amps[info.dof_index] = info.amplitude
        square[info.dof_index] = "square" in info.kinds
    return amps, square


def run_figures(
    data: np.ndarray, program: Program, schedule: list[dict[str, float]]
) -> dict[str, Any]:
    amps, square = _amplitudes(program)
    doc: dict[str, Any] = {
        "dofs": [asdict(f) for f in analysis.dof_figures(data, amps, square=square)]
    }
    drops = [s for s in schedule if s.get("factor", 1.0) < 1.0]
    if drops and data[-1, 0] > drops[0]["end_s"] + 0.2:
        d = drops[0]
        doc["drop"] = [
            asdict(f) for f in analysis.drop_figures(data, amps, d["start_s"], d["end_s"])
        ]
        doc["before_drop"] = [
            asdict(f)
            for f in analysis.dof_figures(data, amps, window=(0.0, d["start_s"]), square=square)
        ]
        doc["after_drop"] = [
            asdict(f)
            for f in analysis.dof_figures(data, amps, window=(d["end_s"], 1e9), square=square)
        ]
    return doc


Display = Callable[[float, int], tuple[float, str]]


def _grid(title: str) -> tuple[Any, Any]:
    fig, axes = plt.subplots(3, 2, figsize=(11, 8), sharex=True, constrained_layout=True)
    fig.suptitle(title)
    return fig, axes.T.ravel()


def _compare(
    title: str,
    t: np.ndarray,
    reference: tuple[str, np.ndarray],
    actual: tuple[str, np.ndarray],
    *,
    names: Sequence[str],
    display: Display,
    log: bool = False,
) -> Any:
    """Six panels, a reference (dashed) against an actual signal, in display units."""
    fig, axes = _grid(title)
    for i, ax in enumerate(axes):
        scale, unit = display(1.0, i)
        ax.plot(t, reference[1][:, i] * scale, "k--", lw=1, label=reference[0])
        ax.plot(t, actual[1][:, i] * scale, lw=1, label=actual[0])
        ax.set_ylabel(f"{names[i]} [{unit}]")
        if log:
            ax.set_yscale("log")
    axes[0].legend(loc="best")
    axes[2].set_xlabel("t [s]")
    axes[5].set_xlabel("t [s]")
    return fig


def write_plots(out: Path, data: np.ndarray, program: Program) -> list[Path]:
    """The standard plots of a run; returns the files written."""
    t = data[:, 0]
    amps, _ = _amplitudes(program)
    written = []

    def save(fig: Any, name: str) -> None:
        path = out / name
        fig.savefig(path, dpi=90)
        plt.close(fig)
        written.append(path)

    cmd, meas = data[:, ch.span("cmd")], data[:, ch.span("meas")]
    wrench = ("command", cmd), ("measured", meas)
    fig = _compare("Command vs response", t, *wrench, names=WRENCH_NAMES, display=display_wrench)
    save(fig, "command_response.png")

    fig, axes = _grid("Following error (command − measured) / amplitude")
    for i, ax in enumerate(axes):
        if amps[i] > 0:
            ax.plot(t, 100 * (cmd[:, i] - meas[:, i]) / amps[i], lw=0.8)
        ax.set_ylabel(f"{WRENCH_NAMES[i]} [%]")
    save(fig, "following_error.png")

    stiffness = ("true", data[:, ch.span("ktrue")]), ("estimated", data[:, ch.span("kest")])
    k_names = [f"k_{n}" for n in DOF_NAMES]
    title = "Specimen stiffness: estimated vs true"
    fig = _compare(title, t, *stiffness, names=k_names, display=display_stiffness, log=True)
    save(fig, "stiffness.png")

    disp = data[:, ch.span("disp")]
    fig, axes = plt.subplots(2, 3, figsize=(12, 7), constrained_layout=True)
    fig.suptitle("Load–deformation")
    for i, ax in enumerate(axes.ravel()):
        d, dunit = display_displacement(1.0, i)
        scale, unit = display_wrench(1.0, i)
        ax.plot(disp[:, i] * d, meas[:, i] * scale, lw=0.8)
        ax.set_xlabel(f"{DOF_NAMES[i]} [{dunit}]")
        ax.set_ylabel(f"{WRENCH_NAMES[i]} [{unit}]")
    save(fig, "load_deformation.png")

    kp = data[:, ch.span("kp")]
    fig, ax = plt.subplots(figsize=(9, 4.5), constrained_layout=True)
    for j in range(6):
        ax.plot(t, kp[:, j] * 1e9, lw=1, label=f"leg {j + 1}")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("effective K_p [µm/kN]")  # 1 m/N = 1e9 µm/kN
    ax.set_title("Effective proportional gain per leg, diag(K̂_av⁻¹)·K_p")
    ax.legend(ncol=3)
    save(fig, "gains.png")
    return written
