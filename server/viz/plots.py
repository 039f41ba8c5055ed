"""Live uPlot charts in viser's panel: load–deformation per DOF (hysteresis loops), command vs
response, estimated stiffness and adaptive gains, all in display units (kN, N·m, mm, mrad).

Every update replaces whole arrays (≤ Traces.capacity points). uPlot reads an x-scale as dates
unless ``time`` is false, and in its aligned mode it ranges x from the first and last values, so
the load–deformation charts (x not monotonic) get an explicit x range that only grows.
"""

from __future__ import annotations

import numpy as np
import viser
import viser.uplot as up

from engine.units import DOF_NAMES, WRENCH_NAMES

from .traces import Traces

_WRENCH_UNIT = ("kN", "kN", "kN", "N·m", "N·m", "N·m")
_WRENCH_SCALE = (1e-3, 1e-3, 1e-3, 1.0, 1.0, 1.0)
_DISP_UNIT = ("mm", "mm", "mm", "mrad", "mrad", "mrad")
_DISP_SCALE = 1e3  # m → mm and rad → mrad
_COLOURS = ("#d62728", "#2ca02c", "#1f77b4", "#ff7f0e", "#9467bd", "#8c564b")
_TIME = {"x": up.Scale(time=False, auto=True)}


def _grow(current: tuple[float, float] | None, x: np.ndarray) -> tuple[float, float] | None:
    """A wider x range when the data leave ``current`` (10 % margin), else None: the axis stays
    still while a loop repeats, and the range message is sent only when it changes."""
    lo, hi = float(np.min(x)), float(np.max(x))
    if current is not None and current[0] <= lo and hi <= current[1]:
        return None
    if current is not None:
        lo, hi = min(lo, current[0]), max(hi, current[1])
    margin = max(0.1 * (hi - lo), 1e-6)
    return lo - margin, hi + margin


def _series(label: str, colour: str, *, dash: bool = False) -> up.Series:
    s = up.Series(label=label, stroke=colour, width=1.5)
    if dash:
        s["dash"] = [6, 4]
    return s


class LivePlots:
    """The chart handles and their update from the traces."""

    def __init__(self, server: viser.ViserServer) -> None:
        gui = server.gui
        empty = np.zeros(2)
        self.loops: list[viser.GuiUplotHandle] = []
        self._loop_range: list[tuple[float, float] | None] = [None] * 6
        tabs = gui.add_tab_group()
        with tabs.add_tab("Load–deformation"):
            for i, (w, d) in enumerate(zip(WRENCH_NAMES, DOF_NAMES, strict=True)):
                self.loops.append(
                    gui.add_uplot(
                        (empty, empty),
                        (
                            up.Series(label=f"{d} ({_DISP_UNIT[i]})"),
                            _series(f"{w} ({_WRENCH_UNIT[i]})", _COLOURS[i]),
                        ),
                        title=f"{w} vs {d}",
                        scales={"x": up.Scale(time=False, auto=False, range=(-1.0, 1.0))},
                        cursor=up.Cursor(show=False),
                        aspect=1.6,
                    )
                )
        with tabs.add_tab("Command/response"):
            self.dof = gui.add_dropdown("Channel", WRENCH_NAMES, initial_value="Fz")
            self.cmd = gui.add_uplot(
                (empty, empty, empty),
                (
                    up.Series(label="t (s)"),
                    _series("command", "#888888", dash=True),
                    _series("measured", "#d62728"),
                ),
                title="Fz command vs response (kN)",
                scales=_TIME,
                aspect=1.4,
            )
        with tabs.add_tab("Stiffness"):
            self.k_lin = gui.add_uplot(
                (empty, empty, empty, empty),
                (
                    up.Series(label="t (s)"),
                    *(_series(f"k_{d}", _COLOURS[i]) for i, d in enumerate(DOF_NAMES[:3])),
                ),
                title="Estimated stiffness, translations (kN/mm)",
                scales=_TIME,
                aspect=1.4,
            )
            self.k_rot = gui.add_uplot(
                (empty, empty, empty, empty),
                (
                    up.Series(label="t (s)"),
                    *(_series(f"k_{d}", _COLOURS[i + 3]) for i, d in enumerate(DOF_NAMES[3:])),
                ),
                title="Estimated stiffness, rotations (kN·m/rad)",
                scales=_TIME,
                aspect=1.4,
            )
        with tabs.add_tab("Gains"):
            self.gains = gui.add_uplot(
                (empty, *(empty,) * 6),
                (
                    up.Series(label="t (s)"),
                    *(_series(f"leg {i + 1}", _COLOURS[i]) for i in range(6)),
                ),
                title="Effective proportional gain per leg (mm/kN)",
                scales=_TIME,
                aspect=1.4,
            )
        self.updates = 0

    def reset(self) -> None:
        self._loop_range = [None] * 6

    def update(self, tr: Traces) -> None:
        """Push the traces to every chart (whole arrays)."""
        if len(tr) < 2:
            return
        t = tr.column("t")
        for i, (w, d) in enumerate(zip(WRENCH_NAMES, DOF_NAMES, strict=True)):
            x = tr.column(f"disp_{d}") * _DISP_SCALE
            y = tr.column(f"meas_{w}") * _WRENCH_SCALE[i]
            wider = _grow(self._loop_range[i], x)
            if wider is not None:
                self._loop_range[i] = wider
                self.loops[i].scales = {"x": up.Scale(time=False, auto=False, range=wider)}
            self.loops[i].data = (x, y)
        j = WRENCH_NAMES.index(self.dof.value)
        unit = _WRENCH_UNIT[j]
        self.cmd.title = f"{self.dof.value} command vs response ({unit})"
        k = _WRENCH_SCALE[j]
        self.cmd.data = (
            t,
            tr.column(f"cmd_{self.dof.value}") * k,
            tr.column(f"meas_{self.dof.value}") * k,
        )
        # N/m → kN/mm is 1e-6; N·m/rad → kN·m/rad is 1e-3
        self.k_lin.data = (t, *(tr.column(f"kest_{d}") * 1e-6 for d in DOF_NAMES[:3]))
        self.k_rot.data = (t, *(tr.column(f"kest_{d}") * 1e-3 for d in DOF_NAMES[3:]))
        # m/N → mm/kN is 1e6
        self.gains.data = (t, *(tr.column(f"kp_{i}") * 1e6 for i in range(1, 7)))
        self.updates += 1
