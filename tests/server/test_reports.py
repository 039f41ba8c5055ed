"""Run reports: HTML and PDF from one RunReport built from a real simulated run."""

from __future__ import annotations

import html as html_lib
import io
import re
import time
from datetime import UTC, datetime, timedelta
from pathlib import Path

import numpy as np
import pypdf
import pytest
import yaml

from engine import channels as ch
from engine.states import STATE_CODES, RunState
from server.outputs import run_figures
from server.reports import (
    ProfileInfo,
    RunReport,
    SpecimenInfo,
    Station,
    build_content,
    render_html,
    render_pdf,
)
from server.reports.fatigue import fatigue_rows, load_ratio
from server.reports.metrics import peak_valley
from server.simulate import simulate

PROFILES = Path(__file__).resolve().parents[2] / "profiles"
SECTION_TITLES = (
    "Summary",
    "Machine",
    "Specimen",
    "Test method",
    "Controller settings",
    "Results",
    "Cycles",
    "Events and limit trips",
    "Audit trail",
    "Fatigue report fields",
)
RENDER_BUDGET_S = 15.0  # generous: two shared cores, other test runs alongside
START = datetime(2026, 3, 1, 9, 0, tzinfo=UTC)


@pytest.fixture(scope="module")
def run_report() -> RunReport:
    data, summary, ctx = simulate(
        "tension-bending-torsion",
        variant="triangle",
        specimen_ref=None,
        controller="adaptive",
        machine_file=None,
        seed=0,
    )
    figures = run_figures(data, ctx.pop("program"), ctx["specimen_schedule"])
    document = yaml.safe_load((PROFILES / "tension-bending-torsion.yaml").read_text())
    trip = {"t": 1.25, "kind": "limit", "message": "leg 3 force 28.1 kN ≥ 27 kN (indicate)"}
    cycles = [
        {"cycle": n, "channel": "meas_Fz", "peak": 2.0e4, "valley": -2.0e4, "mean": 0.0}
        | {"range": 4.0e4}
        for n in range(1, 31)
    ]
    return RunReport(
        run_id=42,
        title="Tension-bending-torsion (paper case 5.1)",
        station=Station("hexatest-sim-1", "sim", 1000.0),
        specimen=SpecimenInfo(
            "S-0042",
            "steel (nominal, linear elastic)",
            {"gauge_length_m": 0.050, "diameter_m": 0.008},
            "machined <ground> finish",
            (2.0e8, 2.0e8, 2.0e8, 2.0e4, 2.0e4, 2.0e4),
        ),
        profile=ProfileInfo("tension-bending-torsion", 3, document, "triangle"),
        controller=ctx["controller"],
        operator="A. Tester",
        created_at=START,
        started_at=START + timedelta(seconds=4),
        ended_at=START + timedelta(seconds=6.1),
        end_state=str(summary.end_state),
        end_reason=summary.end_reason,
        figures=figures,
        data=data,
        cycles=cycles,
        events=[*ctx["events"], trip],
        audit=[
            {"at": START, "actor": "alice", "action": "run.create", "detail": {"run": 42}},
            {
                "at": START,
                "actor": "bob",
                "action": "run.limits",
                "reason": "thinner bar mounted",
                "detail": {"old": None, "new": {"wrench_max_n": [1, 2, 3]}},
            },
        ],
        environment={"temperature": "23 °C", "humidity": "45 % RH"},
    )


@pytest.fixture(scope="module")
def html(run_report: RunReport) -> str:
    t0 = time.perf_counter()
    text = render_html(run_report)
    assert time.perf_counter() - t0 < RENDER_BUDGET_S
    return text


@pytest.fixture(scope="module")
def pdf(run_report: RunReport) -> bytes:
    t0 = time.perf_counter()
    payload = render_pdf(run_report)
    assert time.perf_counter() - t0 < RENDER_BUDGET_S
    return payload


def pdf_text(payload: bytes) -> tuple[int, str]:
    reader = pypdf.PdfReader(io.BytesIO(payload))
    return len(reader.pages), "\n".join(p.extract_text() for p in reader.pages)


def test_html_has_every_section_in_order(html: str) -> None:
    positions = [html.index(f"<h2>{title}</h2>") for title in SECTION_TITLES]
    assert positions == sorted(positions)
    assert html.startswith("<!DOCTYPE html>")


def test_html_header_method_and_end_reason(html: str, run_report: RunReport) -> None:
    assert "program completed" in html and "finished" in html
    assert "tension-bending-torsion v3 (triangle)" in html  # the exact version ran
    assert "2026-03-01 09:00:04 UTC" in html  # started
    assert "amplitude: 20000.0" in html  # the profile document itself, SI as stored
    assert "machined &lt;ground&gt; finish" in html  # user text is escaped
    assert "gains.kp" in html and "0.35" in html


def test_html_results_in_display_units(html: str, run_report: RunReport) -> None:
    figures = {f["dof"]: f for f in run_report.figures["dofs"]}
    assert set(figures) == {"Fz", "Mx", "Mz"}
    fz, mx = figures["Fz"], figures["Mx"]
    # 20 kN amplitude; p95 error as % and in kN (SI 20000 N never shown as such in the table).
    p95_kn = f"{fz['error_p95'] * fz['amplitude'] / 1e3:.3g}"
    assert f"<td>20 kN</td><td>{100 * fz['error_p95']:.2f} % ({p95_kn} kN)</td>" in html
    assert f"<td>150 N·m</td><td>{100 * mx['error_p95']:.2f} % (" in html
    assert "200000 N/mm" in html and "20000 N·m/rad" in html  # stiffness: N/mm, N·m/rad
    assert html.count('src="data:image/png;base64,') == 5
    assert not re.search(r"(src|href)=\"(https?:)?//", html)  # self-contained


def test_html_cycles_events_and_fatigue_fields(html: str) -> None:
    assert "… 10 rows omitted …" in html  # 30 cycles: first and last 10
    assert '<tr class="marked">' in html and "leg 3 force 28.1 kN" in html
    assert "limit trips and faults: 1" in html
    for item in ("Load ratio R = min/max", "Cycles (to failure or runout)", "Failure criterion"):
        assert item in html
    assert "Fz: -1; Mx: -1; Mz: -1" in html  # fully reversed
    assert "runout" in html and "temperature: 23 °C" in html
    assert "— (not strain-controlled)" in html  # E606 items do not apply


def test_html_audit_shows_the_reason_and_the_old_and_new_values(html: str) -> None:
    audit = html[html.index('<section id="audit">') :]
    assert "thinner bar mounted" in audit
    assert html_lib.unescape(audit).count('"new": {"wrench_max_n": [1, 2, 3]}') == 1


def test_pdf_pages_and_text(pdf: bytes, run_report: RunReport) -> None:
    assert pdf.startswith(b"%PDF")
    pages, text = pdf_text(pdf)
    assert pages >= 2
    assert run_report.title in text and "program completed" in text
    for title in SECTION_TITLES:
        assert title in text
    assert "20 kN" in text and "N·m" in text and "→" in text  # the Unicode font embeds


def test_both_renderers_lay_out_the_same_content(run_report: RunReport) -> None:
    content = build_content(run_report, plots=False)
    assert tuple(s.title for s in content.sections) == SECTION_TITLES
    html = render_html(run_report, plots=False)
    _, text = pdf_text(render_pdf(run_report, plots=False))
    squash = " ".join(text.split())
    for section in content.sections:
        for label, value in section.fields:
            assert label in html and label in squash
            assert value.split()[0] in squash


def test_report_without_data_cycles_or_audit(run_report: RunReport) -> None:
    bare = RunReport(
        **{
            **run_report.__dict__,
            "data": None,
            "cycles": (),
            "audit": (),
            "events": (),
            "end_state": "aborted",
            "end_reason": "aborted by operator",
        }
    )
    html = render_html(bare)
    assert "data:image/png" not in html
    assert "No cycle summaries were recorded" in html and "No audit entries" in html
    assert "aborted by operator" in html
    assert render_pdf(bare).startswith(b"%PDF")


def strain_report(run_report: RunReport) -> RunReport:
    document = {
        "name": "axial-fatigue",
        "duration_s": 4.0,
        "default_variant": "r01",
        "failure_criterion": "50 % stiffness drop",
        "variants": {
            "r01": {
                "channels": {
                    "Fz": {"waveform": "sine", "amplitude": 5.0e3, "mean": 1.0e4, "frequency_hz": 5}
                }
            }
        },
    }
    data = np.zeros((4001, ch.N_CHANNELS))
    data[:, 0] = np.arange(4001) * 1e-3
    data[:, ch.INDEX["disp_z"]] = 1e-4 * np.sin(2 * np.pi * 5 * data[:, 0])  # ±0.1 mm
    data[:, ch.INDEX["state"]] = STATE_CODES[RunState.RUNNING]
    return RunReport(
        **{
            **run_report.__dict__,
            "profile": ProfileInfo("axial-fatigue", 1, document),
            "data": data,
            "cycles": (),
            "control_mode": "strain",
            "end_state": "fault",
            "end_reason": "specimen fracture at t=3.2 s",
            "environment": {},
        }
    )


def test_fatigue_fields_for_a_strain_controlled_failure(run_report: RunReport) -> None:
    rows = {item: value for item, value, _ in fatigue_rows(strain_report(run_report))}
    assert rows["Load ratio R = min/max"] == "Fz: 0.333"  # (10 − 5) / (10 + 5) kN
    assert rows["Mean and amplitude"] == "Fz: mean 10 kN, amplitude 5 kN"
    assert rows["Frequency"] == "Fz: 5 Hz"
    assert rows["Cycles (to failure or runout)"].startswith("N_f = 20")  # 4 s × 5 Hz
    assert rows["Failure criterion"] == "50 % stiffness drop"
    assert rows["Gauge length"] == "50 mm"
    assert rows["Strain amplitude"].startswith("0.002 ")  # 0.1 mm over 50 mm
    assert rows["Environment"] == "—"
    assert np.isnan(load_ratio(-1.0, 1.0))  # F_max = 0: R undefined


def test_peak_valley_accuracy() -> None:
    t = np.arange(2000) * 1e-3
    data = np.zeros((len(t), ch.N_CHANNELS))
    data[:, 0] = t
    data[:, ch.INDEX["state"]] = STATE_CODES[RunState.RUNNING]
    cmd = 1e4 * np.sin(2 * np.pi * 2.0 * t)
    data[:, ch.INDEX["cmd_Fz"]] = cmd
    data[:, ch.INDEX["meas_Fz"]] = np.where(cmd > 0, 1.02 * cmd, 0.99 * cmd)
    pv = peak_valley(data, 2, 1e4)
    assert pv.peak_error == pytest.approx(0.02, abs=1e-4)  # 2 % beyond the peaks
    assert pv.valley_error == pytest.approx(-0.01, abs=1e-4)  # 1 % short of the valleys
    assert pv.half_cycles == 8
