"""The report items of ASTM E466/E468 (force-controlled fatigue) and E606 (strain-controlled).

E466 asks a constant-amplitude fatigue test report for the specimen (material, geometry), the
machine and control mode, the waveform and frequency, the load ratio R = min/max with mean and
amplitude, the cycles to failure or runout and the failure criterion, and the environment; E468
presents the same items per result. E606 adds strain amplitude and gauge length when the test is
strain-controlled. Items that do not apply to a run show a dash.
"""

from __future__ import annotations

import math
from typing import Any

from engine import channels as ch

from . import fmt
from .metrics import running_time_s
from .model import RunReport

Row = tuple[str, str, str]  # item, value, standard
PERIODIC = ("sine", "triangle", "square")
FAILURE_WORDS = ("fracture", "failure", "break", "crack")


def _periodic(report: RunReport) -> dict[str, dict[str, Any]]:
    """Loaded channel → its first periodic segment."""
    out = {}
    for name, segments in report.profile.channels().items():
        seg = next((s for s in segments if s.get("waveform") in PERIODIC), None)
        if seg is not None and seg.get("amplitude", 0) > 0:
            out[name] = seg
    return out


def _per_channel(periodic: dict[str, dict[str, Any]], text: Any) -> str:
    return "; ".join(f"{name}: {text(name, seg)}" for name, seg in periodic.items()) or fmt.DASH


def load_ratio(mean: float, amplitude: float) -> float:
    """R = F_min / F_max; NaN when F_max is zero (e.g. a pure compression cycle to zero)."""
    f_max, f_min = mean + amplitude, mean - amplitude
    return f_min / f_max if f_max != 0 else float("nan")


def _wrench(name: str, value: float) -> str:
    return fmt.wrench(value, fmt.dof_index(name))


def _cycles(report: RunReport, periodic: dict[str, dict[str, Any]]) -> tuple[str, str]:
    """(cycles run, outcome)."""
    f = report.fatigue
    if f is not None:  # the end-of-test monitor's count and criterion
        count = f"{f.cycles}"
        if f.failed:
            return f"N_f = {count}", f"failure: {report.end_reason}"
        if f.end_kind == "runout":
            return count, f"runout: {report.end_reason}"
        return count, f"ended without failure: {report.end_reason}"
    if report.cycles:
        count = str(max(int(c["cycle"]) for c in report.cycles))
    elif report.data is not None and periodic:
        f = max(float(s["frequency_hz"]) for s in periodic.values())
        count = f"{math.floor(running_time_s(report.data) * f + 1e-6)} (run time × frequency)"
    else:
        return fmt.DASH, fmt.DASH
    reason = report.end_reason.lower()
    if any(w in reason for w in FAILURE_WORDS):
        return f"N_f = {count}", f"failure: {report.end_reason}"
    if report.end_state == "finished":
        return count, "runout: the program completed without failure"
    return count, f"ended before the program's end, without failure: {report.end_reason}"


def _stress_amplitude(report: RunReport, periodic: dict[str, dict[str, Any]]) -> str:
    geometry = report.specimen.geometry
    area = geometry.get("area_m2")
    if area is None and geometry.get("diameter_m"):
        area = math.pi * float(geometry["diameter_m"]) ** 2 / 4
    if not area or "Fz" not in periodic:
        return fmt.DASH
    seg = periodic["Fz"]
    mpa = 1e-6 / float(area)  # N → MPa over the cross-section
    amplitude, mean = float(seg["amplitude"]) * mpa, float(seg.get("mean", 0.0)) * mpa
    return f"axial (Fz): amplitude {amplitude:.4g} MPa, mean {mean:.4g} MPa"


def _strain_rows(report: RunReport) -> list[Row]:
    gauge = report.specimen.geometry.get("gauge_length_m")
    if report.control_mode != "strain":
        na = f"{fmt.DASH} (not strain-controlled)"
        return [("Strain amplitude", na, "E606"), ("Gauge length", na, "E606")]
    amplitude = fmt.DASH
    if gauge and report.data is not None:
        z = report.data[:, ch.INDEX["disp_z"]]
        amplitude = f"{0.5 * float(z.max() - z.min()) / float(gauge):.4g} (measured, Δz/2L)"
    length = fmt.DASH if not gauge else fmt.geometry_item("gauge_length_m", gauge)[1]
    return [("Strain amplitude", amplitude, "E606"), ("Gauge length", length, "E606")]


def fatigue_rows(report: RunReport) -> list[Row]:
    """The E466/E468 and E606 report items of a run, as display strings."""
    periodic = _periodic(report)
    spec = report.specimen
    cycles, outcome = _cycles(report, periodic)

    def ratio(name: str, s: dict[str, Any]) -> str:
        return fmt.num(load_ratio(float(s.get("mean", 0.0)), float(s["amplitude"])), 3)

    def mean_amp(name: str, s: dict[str, Any]) -> str:
        mean = _wrench(name, float(s.get("mean", 0.0)))
        return f"mean {mean}, amplitude {_wrench(name, float(s['amplitude']))}"

    environment = "; ".join(f"{k}: {v}" for k, v in report.environment.items()) or fmt.DASH
    criterion = report.failure_criterion or report.profile.document.get("failure_criterion")
    mode = {"force": "force (load) control of the wrench"}.get(report.control_mode)
    return [
        ("Specimen material", spec.material or fmt.DASH, "E466/E468"),
        ("Specimen geometry", fmt.geometry_text(spec.geometry), "E466/E468"),
        ("Test machine", f"{report.station.name} ({report.station.kind})", "E466"),
        ("Control mode", mode or f"{report.control_mode} control", "E466/E606"),
        ("Waveform", _per_channel(periodic, lambda n, s: s["waveform"]), "E466/E468"),
        ("Frequency", _per_channel(periodic, lambda n, s: f"{s['frequency_hz']:g} Hz"), "E466"),
        ("Load ratio R = min/max", _per_channel(periodic, ratio), "E466/E468"),
        ("Mean and amplitude", _per_channel(periodic, mean_amp), "E466/E468"),
        ("Stress", _stress_amplitude(report, periodic), "E466/E468"),
        ("Cycles (to failure or runout)", cycles, "E466/E468"),
        ("Outcome", outcome, "E468"),
        ("Failure criterion", criterion or fmt.DASH, "E466/E468"),
        ("Environment", environment, "E466"),
        *_strain_rows(report),
    ]
