"""The report's plots as PNG bytes (matplotlib, Agg), axes in display units.

Only the loaded DOFs get panels; the true stiffness is drawn only where the machine knows it
(the simulator), never as a line of NaN. Figures are made with matplotlib's object API
(``Figure`` on an Agg canvas), not pyplot: no global figure registry, so reports can be rendered
from a web server's worker threads.
"""

from __future__ import annotations

import io
from collections.abc import Callable
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from numpy.typing import NDArray

from engine import channels as ch
from engine.units import (
    DOF_NAMES,
    WRENCH_NAMES,
    display_displacement,
    display_stiffness,
    display_wrench,
)

from .metrics import loaded_dofs

Array = NDArray[np.float64]
MAX_POINTS = 20_000  # per line; more only makes the PNG slower, not clearer
DPI = 100
LOG_SPAN = 5.0  # stiffness axes go logarithmic beyond this max/min ratio
M_PER_N_TO_UM_PER_KN = 1e9  # 1 m/N = 1e9 µm/kN
Plot = tuple[str, bytes]  # title, PNG


def _figure(width_in: float, height_in: float) -> Figure:
    fig = Figure(figsize=(width_in, height_in), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _png(fig: Figure) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    return buf.getvalue()


def _thin(data: Array) -> Array:
    step = max(1, -(-len(data) // MAX_POINTS))
    return data[::step]


def _panels(title: str, dofs: list[int], *, sharex: bool = True) -> tuple[Figure, list[Any]]:
    fig = _figure(7.5, 1.2 + 1.35 * len(dofs))
    axes = fig.subplots(len(dofs), 1, sharex=sharex, squeeze=False)
    fig.suptitle(title)
    return fig, list(axes[:, 0])


def _unit(display: Callable[[float, int], tuple[float, str]], i: int) -> tuple[float, str]:
    return display(1.0, i)


def command_response(data: Array, dofs: list[int]) -> bytes:
    """Commanded (dashed) and measured wrench against time, one panel per loaded DOF."""
    t = data[:, 0]
    fig, axes = _panels("Command vs response", dofs)
    for ax, i in zip(axes, dofs, strict=True):
        scale, unit = _unit(display_wrench, i)
        ax.plot(t, data[:, ch.span("cmd")][:, i] * scale, "k--", lw=1, label="command")
        ax.plot(t, data[:, ch.span("meas")][:, i] * scale, lw=1, label="measured")
        ax.set_ylabel(f"{WRENCH_NAMES[i]} [{unit}]")
    axes[0].legend(loc="upper right", fontsize="small")
    axes[-1].set_xlabel("t [s]")
    return _png(fig)


def following_error(data: Array, dofs: list[int]) -> bytes:
    """Command − measured against time."""
    t = data[:, 0]
    fig, axes = _panels("Following error (command − measured)", dofs)
    for ax, i in zip(axes, dofs, strict=True):
        scale, unit = _unit(display_wrench, i)
        err = data[:, ch.span("cmd")][:, i] - data[:, ch.span("meas")][:, i]
        ax.plot(t, err * scale, lw=0.8)
        ax.set_ylabel(f"{WRENCH_NAMES[i]} [{unit}]")
    axes[-1].set_xlabel("t [s]")
    return _png(fig)


def load_deformation(data: Array, dofs: list[int]) -> bytes:
    """Measured load against platform displacement (hysteresis loops)."""
    fig, axes = _panels("Load–deformation", dofs, sharex=False)
    for ax, i in zip(axes, dofs, strict=True):
        d_scale, d_unit = _unit(display_displacement, i)
        f_scale, f_unit = _unit(display_wrench, i)
        disp = data[:, ch.span("disp")][:, i]
        ax.plot(disp * d_scale, data[:, ch.span("meas")][:, i] * f_scale, lw=0.8)
        ax.set_xlabel(f"{DOF_NAMES[i]} [{d_unit}]")
        ax.set_ylabel(f"{WRENCH_NAMES[i]} [{f_unit}]")
    return _png(fig)


def stiffness(data: Array, dofs: list[int]) -> bytes:
    """Estimated stiffness, and the true one where known, against time."""
    t = data[:, 0]
    fig, axes = _panels("Specimen stiffness: estimated vs true", dofs)
    for ax, i in zip(axes, dofs, strict=True):
        scale, unit = _unit(display_stiffness, i)
        est = data[:, ch.span("kest")][:, i]
        true = data[:, ch.span("ktrue")][:, i]
        known = ~np.isnan(true)
        if known.any():
            ax.plot(t[known], true[known] * scale, "k--", lw=1, label="true")
        ax.plot(t, est * scale, lw=1, label="estimated")
        finite = np.concatenate([est[np.isfinite(est)], true[known]])
        if len(finite) and finite.min() > 0 and finite.max() > LOG_SPAN * finite.min():
            ax.set_yscale("log")  # a stiffness drop spans decades
        ax.set_ylabel(f"k_{DOF_NAMES[i]} [{unit}]")
        ax.legend(loc="best", fontsize="small")
    axes[-1].set_xlabel("t [s]")
    return _png(fig)


def gains(data: Array) -> bytes:
    """Effective proportional gain per leg, diag(K̂_av⁻¹)·K_p, eq. (19)-(20)."""
    t = data[:, 0]
    kp = data[:, ch.span("kp")]
    fig = _figure(7.5, 3.4)
    ax = fig.subplots()
    for j in range(6):
        ax.plot(t, kp[:, j] * M_PER_N_TO_UM_PER_KN, lw=1, label=f"leg {j + 1}")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("effective K_p [µm/kN]")
    ax.set_title("Effective proportional gain per leg")
    ax.legend(ncol=3, fontsize="small")
    return _png(fig)


def report_plots(data: Array | None) -> list[Plot]:
    """All plots of a report; none without data or without a loaded DOF."""
    if data is None or len(data) < 2:
        return []
    data = _thin(data)
    dofs = loaded_dofs(data)
    if not dofs:
        return []
    return [
        ("Command vs response", command_response(data, dofs)),
        ("Following error", following_error(data, dofs)),
        ("Load–deformation", load_deformation(data, dofs)),
        ("Estimated vs true stiffness", stiffness(data, dofs)),
        ("Adaptive gains", gains(data)),
    ]
