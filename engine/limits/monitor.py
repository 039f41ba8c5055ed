"""The limits component: both layers compiled into one table, checked once per tick.

:class:`LimitMonitor` is pure (no I/O, no clock): ``check`` takes the run state and the tick's
measured state and returns the trips that fired this tick, each once per crossing. What a trip
does is the run loop's business (the action ladder, :mod:`engine.runloop`); the monitor only
knows which limits are latched (``tripped``) until :meth:`rearm` (the operator's reset).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..estimator import MachineState
from ..states import LIVE, STATE_CODES, RunState
from ..units import DOF_NAMES, WRENCH_NAMES
from . import kernel as k
from .config import RANK, Action, Bounds, LimitSet, MachineLimits, RunLimits

Array = NDArray[np.float64]
S = RunState
LEG_NAMES = tuple(f"leg_{i}" for i in range(1, 7))


def _mask(states: frozenset[RunState]) -> int:
    return sum(1 << STATE_CODES[s] for s in states)


FORCE_CONTROL = frozenset({S.ARMED, S.RUNNING, S.PAUSED, S.STOPPING, S.UNLOADING})
_MASK_LIVE = _mask(LIVE)
_MASK_FORCE = _mask(FORCE_CONTROL)
_MASK_ARMED = _mask(frozenset({S.ARMED}))
_MASK_PROGRAM = _mask(FORCE_CONTROL - {S.ARMED})
STATE_BITS = {s: 1 << STATE_CODES[s] for s in RunState}


@dataclass(frozen=True, slots=True)
class Trip:
    """One limit that fired: the Event(kind="limit") data."""

    limit: str  # "<layer>.<kind>", e.g. "machine.wrench", "run.break_detect", "watchdog.stale"
    channel: str  # "Fz", "rx", "leg_3", "reading", ...
    value: float
    threshold: float
    action: Action

    @property
    def rank(self) -> int:
        return RANK[self.action]

    def data(self) -> dict[str, Any]:
        return {
            "limit": self.limit,
            "channel": self.channel,
            "value": self.value,
            "threshold": self.threshold,
            "action": self.action,
        }

    @property
    def message(self) -> str:
        return (
            f"limit {self.limit} on {self.channel}: {self.value:.6g} beyond "
            f"{self.threshold:.6g} → {self.action}"
        )


@dataclass(frozen=True, slots=True)
class _Row:
    limit: str
    channel: str
    threshold_lo: float
    threshold_hi: float
    action: Action


class LimitMonitor:
    """Machine (outer) and run (inner) limits over the tick's measured state.

    Args:
        machine: the machine layer.
        run: the run layer (None: nothing beyond the machine's).
        home_nut_m: nut positions at the home pose (the leg-stroke reference).
        stroke_m: the actuator stroke.
        non_finite_action: what a non-finite estimate does (the watchdog's ``non_finite``).
        force_controlled: per DOF, whether it is force-controlled (default: all). The
            following-error and break detectors compare the commanded with the measured wrench,
            so they watch the force-controlled DOFs only; a displacement- or strain-controlled
            DOF has no runaway to catch (its pose is held), the wrench, displacement, leg and
            stroke limits watch it as any other.
    """

    def __init__(
        self,
        machine: MachineLimits,
        run: RunLimits | None,
        *,
        home_nut_m: Array,
        stroke_m: float,
        non_finite_action: Action = "hold",
        force_controlled: tuple[bool, ...] = (True,) * 6,
    ) -> None:
        self._force_dofs = tuple(force_controlled)
        self.layers: dict[str, LimitSet] = {"machine": machine, "run": run or RunLimits()}
        self._home = np.asarray(home_nut_m, dtype=np.float64)
        self._half = stroke_m / 2
        self._rows: list[_Row] = []
        irows: list[list[int]] = []
        frows: list[list[float]] = []
        for layer, cfg in self.layers.items():
            for spec in self._compile(layer, cfg):
                row, ints, floats = spec
                self._rows.append(row)
                irows.append(ints)
                frows.append(floats)
        self._irows = np.array(irows, dtype=np.int64).reshape(-1, k.N_ICOLS)
        self._frows = np.array(frows, dtype=np.float64).reshape(-1, k.N_FCOLS)
        self._st = np.zeros((len(self._rows), k.N_STATE))
        self._values = np.zeros(len(self._rows))
        self._hits = np.zeros(max(1, len(self._rows)), dtype=np.int64)
        self.tripped: set[str] = set()  # limit names latched since the last reset
        self.finite = True  # False on a tick whose estimate was not finite: compute nothing
        self._non_finite: Action = non_finite_action

    # -- compiling the configuration into rows -------------------------------------------------
    def _compile(self, layer: str, cfg: LimitSet) -> list[tuple[_Row, list[int], list[float]]]:
        out: list[tuple[_Row, list[int], list[float]]] = []
        bands = (
            ("wrench", cfg.wrench, k.S_WRENCH, WRENCH_NAMES),
            ("displacement", cfg.displacement, k.S_DISP, DOF_NAMES),
            ("leg_force", cfg.leg_force, k.S_LEG_FORCE, LEG_NAMES),
        )
        for kind, b, sig, names in bands:
            if b.enabled:
                out += self._bounds(f"{layer}.{kind}", b, sig, names)
        name = f"{layer}.leg_stroke"
        s = cfg.leg_stroke
        if s.enabled:
            hi = self._half - s.margin_m
            for d in range(6):
                row = _Row(name, LEG_NAMES[d], -hi, hi, s.action)
                ints = [k.ABS, k.S_NUT, 0, d, s.persistence_ticks, _MASK_LIVE]
                out.append((row, ints, [0.0, hi, float(self._home[d]), 0.0]))
        fe = cfg.following_error
        if fe.enabled:
            for d, thr in enumerate(fe.abs_):
                if thr is not None and self._force_dofs[d]:
                    row = _Row(f"{layer}.following_error", WRENCH_NAMES[d], 0.0, thr, fe.action)
                    ints = [k.DIFF, k.S_CMD, k.S_WRENCH, d, fe.persistence_ticks, _MASK_FORCE]
                    out.append((row, ints, [0.0, thr, 0.0, 0.0]))
        sp = cfg.specimen_protect
        if sp.enabled:
            for d, thr in enumerate(sp.abs_):
                if thr is not None:
                    row = _Row(f"{layer}.specimen_protect", WRENCH_NAMES[d], -thr, thr, sp.action)
                    ints = [k.ABS, k.S_WRENCH, 0, d, sp.persistence_ticks, _MASK_ARMED]
                    out.append((row, ints, [0.0, thr, 0.0, 0.0]))
        br = cfg.break_detect
        if br.enabled:
            for d, minimum in enumerate(br.min_command):
                if minimum is not None and self._force_dofs[d]:
                    row = _Row(
                        f"{layer}.break_detect", WRENCH_NAMES[d], 0.0, br.collapse, br.action
                    )
                    ints = [k.BREAK, k.S_CMD, k.S_WRENCH, d, br.persistence_ticks, _MASK_PROGRAM]
                    out.append((row, ints, [minimum, br.gate, br.follow, br.collapse]))
        return out

    @staticmethod
    def _bounds(
        name: str, b: Bounds, sig: int, names: tuple[str, ...]
    ) -> list[tuple[_Row, list[int], list[float]]]:
        out: list[tuple[_Row, list[int], list[float]]] = []
        for d in range(6):
            lo = b.lower[d] if b.lower is not None else None
            hi = b.upper[d] if b.upper is not None else None
            if lo is not None or hi is not None:
                lo_f = -math.inf if lo is None else lo
                hi_f = math.inf if hi is None else hi
                row = _Row(name, names[d], lo_f, hi_f, b.action)
                ints = [k.BAND, sig, 0, d, b.persistence_ticks, _MASK_LIVE]
                out.append((row, ints, [lo_f, hi_f, 0.0, 0.0]))
            a = b.abs_[d] if b.abs_ is not None else None
            if a is not None:
                row = _Row(name, names[d], -a, a, b.action)
                ints = [k.ABS, sig, 0, d, b.persistence_ticks, _MASK_LIVE]
                out.append((row, ints, [0.0, a, 0.0, 0.0]))
        return out

    # -- the tick -----------------------------------------------------------------------------
    def check(self, state: RunState, wrench_cmd: Array, ms: MachineState) -> list[Trip] | None:
        """The trips that fired this tick (None if none); ``wrench_cmd`` is the command the
        measured state answers (the last one written)."""
        n = k.check(
            ms.wrench,
            ms.deformation,
            ms.nut_position_m,
            ms.leg_force_n,
            wrench_cmd,
            STATE_BITS[state],
            self._irows,
            self._frows,
            self._st,
            self._values,
            self._hits,
        )
        if n == 0:
            self.finite = True
            return None
        if n < 0:
            was, self.finite = self.finite, False
            if not was:
                return None
            return [Trip("watchdog.non_finite", "estimate", math.nan, math.nan, self._non_finite)]
        self.finite = True
        # a latched limit stays silent until the reset (a held load sits at its threshold)
        latched = self.tripped
        trips = [self._trip(int(r)) for r in self._hits[:n] if self._rows[r].limit not in latched]
        return trips or None

    def _trip(self, r: int) -> Trip:
        row, v = self._rows[r], float(self._values[r])
        if self._irows[r, k.KIND] == k.BAND:
            thr = row.threshold_lo if v < row.threshold_lo else row.threshold_hi
        else:
            thr = row.threshold_hi
        if row.action != "indicate":
            self.tripped.add(row.limit)
        return Trip(row.limit, row.channel, v, thr, row.action)

    def rearm(self) -> None:
        """The operator's reset: clear the latches and re-arm every limit.

        A limit still exceeded at the reset (a *standing* condition, e.g. the load a position hold
        keeps) stays visibly active but does not trip again for this same crossing: it re-arms
        once its signal is back inside. While any condition stands the run may only unload
        (stop) — resuming the program is refused (:meth:`standing`) — so a reset never lets
        motion continue past a limit, and never traps the operator in a hold either.
        """
        standing = self._st[:, k.COUNT] >= self._irows[:, k.PERSIST]
        # the rows that tripped too: a held load hovering at its threshold is the same crossing
        latched = np.array([row.limit in self.tripped for row in self._rows], dtype=bool)
        standing = standing | latched
        self._st[:, k.QUIET] = np.where(standing, float(k.REARM_TICKS), 0.0)
        self._st[:, k.COUNT] = np.where(standing, self._st[:, k.COUNT], 0.0)
        self.tripped.clear()

    def standing(self) -> list[str]:
        """Names of the limits tripped or exceeded at the last reset that have not yet stayed
        back inside for ``REARM_TICKS`` (quiet rows): while any stands, only unloading is
        allowed."""
        quiet = self._st[:, k.QUIET] > 0.0
        return sorted({self._rows[r].limit for r in np.flatnonzero(quiet)})

    def status(self) -> list[dict[str, Any]]:
        """One entry per limit of each layer (enabled or not) with its channels, whether it is
        outside now (``active``) and whether it is latched since the last reset (``tripped``):
        what the operator's status bar and the machine API show."""
        out: dict[str, dict[str, Any]] = {}
        for layer, cfg in self.layers.items():
            for kind in LimitSet.model_fields:
                c = getattr(cfg, kind)
                name = f"{layer}.{kind}"
                out[name] = {
                    "name": name,
                    "layer": layer,
                    "kind": kind,
                    "enabled": bool(c.enabled),
                    "action": c.action,
                    "active": False,
                    "tripped": name in self.tripped,
                    "channels": [],
                }
        active = self._st[:, k.COUNT] >= self._irows[:, k.PERSIST]
        for r, row in enumerate(self._rows):
            e = out[row.limit]
            e["channels"].append(
                {"channel": row.channel, "lower": row.threshold_lo, "upper": row.threshold_hi}
            )
            e["active"] = e["active"] or bool(active[r])
        return list(out.values())
