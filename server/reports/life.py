"""A fatigue run's results: its point on the S–N (or ε–N) curve, the trends, hysteresis loops.

The point is the test's cycles against the specimen preset's life curve (engine.fatigue.life):

* force control: the equivalent fully reversed stress amplitude σ_ar of the measured stable
  cycles (the preset's mean-stress correction, e.g. Morrow σ_ar = σ_a/(1 − σ_m/σ'_f)) against
  Basquin σ_ar = σ'_f (2N_f)^b (Dowling eq. 10.1), with the endurance limit where the preset has
  one;
* strain control: the strain amplitude ε_a = Δδ/2L against Coffin–Manson–Basquin
  ε_a = σ'_f/E (2N_f)^b + ε'_f (2N_f)^c (eq. 14.5).

A runout is drawn as an open triangle pointing right (the life is longer than shown).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from engine.units import DOF_NAMES, WRENCH_NAMES, display_displacement, display_wrench

from .model import FatigueResult
from .plots import Plot, _figure, _png

N_AXIS = np.logspace(1, 8, 200)  # cycles of the drawn life curve
MPA = 1e-6


def _median(trend: Sequence[Mapping[str, Any]], f: Any) -> float | None:
    """Median over the second half of the trend (the stable cycles, before any end drop)."""
    values = [f(c) for c in trend[len(trend) // 2 :]] if trend else []
    values = [v for v in values if v is not None and math.isfinite(v)]
    return float(np.median(values)) if values else None


def stress_state(r: FatigueResult) -> tuple[float, float] | None:
    """(σ_a, σ_m) of the measured stable cycles, Pa."""
    if not r.area_m2:
        return None
    a = _median(r.trend, lambda c: 0.5 * (c["peak"] - c["valley"]))
    m = _median(r.trend, lambda c: 0.5 * (c["peak"] + c["valley"]))
    return None if a is None or m is None else (a / r.area_m2, m / r.area_m2)


def strain_amplitude(r: FatigueResult) -> float | None:
    if not r.gauge_length_m:
        return None
    a = _median(r.trend, lambda c: 0.5 * (c["disp_peak"] - c["disp_valley"]))
    return None if a is None else a / r.gauge_length_m


def life_point(r: FatigueResult) -> tuple[float, float, float | None] | None:
    """(N, amplitude, predicted N_f): σ_ar in Pa (force control) or ε_a (strain control)."""
    if r.control == "strain":
        ea = strain_amplitude(r)
        if ea is None:
            return None
        pred = r.life.coffin_manson_cycles(ea) if r.life is not None else None
        return float(r.cycles), ea, pred
    state = stress_state(r)
    if state is None:
        return None
    sa, sm = state
    if r.life is None:
        return float(r.cycles), sa, None
    return float(r.cycles), r.life.equivalent_amplitude_pa(sa, sm), r.life.basquin_cycles(sa, sm)


def result_fields(r: FatigueResult) -> tuple[tuple[str, str], ...]:
    point = life_point(r)
    outcome = "failure" if r.failed else (r.end_kind or "ended without an end criterion")
    fields: list[tuple[str, str]] = [
        ("Cycled channel", f"{r.channel} ({r.control} control)"),
        ("Cycles", f"{r.cycles:,}"),
        ("Outcome", outcome),
    ]
    if point is not None:
        n, amp, pred = point
        if r.control == "strain":
            fields.append(("Strain amplitude ε_a (measured)", f"{amp:.4g}"))
        else:
            fields.append(("Equivalent stress amplitude σ_ar (measured)", f"{amp * MPA:.4g} MPa"))
        if pred is not None:
            pred_text = "∞ (below the endurance limit)" if math.isinf(pred) else f"{pred:,.0f}"
            fields.append(("Predicted life N_f (preset)", pred_text))
            if math.isfinite(pred) and pred > 0:
                fields.append(("N / N_f", f"{n / pred:.3g}"))
    if r.life is None:
        fields.append(("Life curve", "— (the specimen has no fatigue law)"))
    return tuple(fields)


def life_curve(r: FatigueResult) -> bytes | None:
    """The S–N or ε–N curve of the preset with this test's point."""
    point = life_point(r)
    if point is None:
        return None
    n, amp, _ = point
    fig = _figure(6.5, 4.2)
    ax = fig.subplots()
    strain = r.control == "strain"
    scale = 1.0 if strain else MPA
    if r.life is not None:
        m = r.life.material
        two_n = 2 * N_AXIS
        elastic = m.fatigue_strength_coefficient_pa * two_n**m.fatigue_strength_exponent
        if strain:
            plastic = m.fatigue_ductility_coefficient * two_n**m.fatigue_ductility_exponent
            ax.plot(
                N_AXIS,
                elastic / m.youngs_modulus_pa + plastic,
                "k-",
                lw=1.2,
                label="Coffin–Manson–Basquin",
            )
        else:
            ax.plot(N_AXIS, elastic * scale, "k-", lw=1.2, label="Basquin σ'_f (2N)^b")
            if m.endurance_limit_pa is not None:
                ax.axhline(
                    m.endurance_limit_pa * scale, color="k", ls=":", lw=1, label="endurance limit"
                )
    marker = dict(marker="o", color="C3") if r.failed else dict(marker=">", mfc="none", color="C0")
    label = "this test: failure" if r.failed else f"this test: {r.end_kind or 'no failure'}"
    ax.plot([n], [amp * scale], ls="none", ms=9, label=label, **marker)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("cycles N")
    ax.set_ylabel("strain amplitude ε_a" if strain else "σ_ar [MPa]")
    ax.set_title(
        f"{'ε–N' if strain else 'S–N'} ({r.life.material.name if r.life else 'no preset'})"
    )
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize="small")
    return _png(fig)


def trends(r: FatigueResult) -> bytes | None:
    """Peak and valley, stiffness and hysteresis energy against cycles (log axis)."""
    rows = [c for c in r.trend if c["cycle"] >= 1]
    if len(rows) < 2:
        return None
    i = WRENCH_NAMES.index(r.channel)
    f_scale, f_unit = display_wrench(1.0, i)
    n = np.array([c["cycle"] for c in rows], dtype=float)
    fig = _figure(7.5, 6.0)
    axes = fig.subplots(3, 1, sharex=True)
    axes[0].plot(n, [c["peak"] * f_scale for c in rows], ".-", ms=3, lw=0.8, label="peak")
    axes[0].plot(n, [c["valley"] * f_scale for c in rows], ".-", ms=3, lw=0.8, label="valley")
    axes[0].set_ylabel(f"{r.channel} [{f_unit}]")
    axes[0].legend(fontsize="small")
    k = [c["stiffness"] if c["stiffness"] is not None else np.nan for c in rows]
    axes[1].plot(n, np.array(k) * 1e-6, ".-", ms=3, lw=0.8)
    axes[1].set_ylabel("stiffness [N/µm]" if i < 3 else "stiffness [N·m/µrad]")
    axes[2].plot(n, [c["energy"] for c in rows], ".-", ms=3, lw=0.8)
    axes[2].set_ylabel("loop energy [J]")
    axes[2].set_xscale("log")
    axes[2].set_xlabel("cycle")
    fig.suptitle(f"{r.channel}: peak/valley, stiffness and hysteresis energy per cycle")
    return _png(fig)


def loops(r: FatigueResult) -> bytes | None:
    """Load against displacement of some logged cycles."""
    if not r.loops:
        return None
    i = WRENCH_NAMES.index(r.channel)
    f_scale, f_unit = display_wrench(1.0, i)
    d_scale, d_unit = display_displacement(1.0, i)
    fig = _figure(6.5, 4.5)
    ax = fig.subplots()
    for cycle, x, f in r.loops:
        ax.plot(x * d_scale, f * f_scale, lw=1, label=f"cycle {cycle:,}")
    ax.set_xlabel(f"{DOF_NAMES[i]} [{d_unit}]")
    ax.set_ylabel(f"{r.channel} [{f_unit}]")
    ax.set_title("Hysteresis loops of logged cycles")
    ax.legend(fontsize="small")
    return _png(fig)


def life_plots(r: FatigueResult) -> list[Plot]:
    out: list[Plot] = []
    for title, make in (
        ("S–N point" if r.control != "strain" else "ε–N point", life_curve),
        ("Trends per cycle", trends),
        ("Hysteresis loops", loops),
    ):
        png = make(r)
        if png is not None:
            out.append((title, png))
    return out
