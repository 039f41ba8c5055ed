"""An LCF run through the console (profiles/lcf.yaml: ε_a = 2 %, strain control, fails by the
load drop near the preset's Coffin–Manson life of ~192 cycles): its report draws the ε–N point.
"""

from __future__ import annotations

import re
from pathlib import Path

import yaml
from fastapi.testclient import TestClient

from .conftest import wait_for_end

PROFILES = Path(__file__).resolve().parents[2] / "profiles"
COFFIN_MANSON_CYCLES = 192  # the preset at ε_a = 2 % (profiles/lcf.yaml)


def test_lcf_report_shows_the_strain_life_point(client: TestClient) -> None:
    doc = yaml.safe_load((PROFILES / "lcf.yaml").read_text())
    doc.update(name="lcf-short", duration_s=1200.0)
    doc["fatigue"]["runout_cycles"] = 500
    r = client.post("/api/profiles", json={"document": doc, "reason": "test"})
    assert r.status_code == 201, r.text
    r = client.post(
        "/api/runs",
        json={"profile": "lcf-short", "variant": "triangle", "pacing": "fast", "start": True},
    )
    assert r.status_code == 201, r.text
    run = wait_for_end(client, r.json()["id"], timeout_s=300)
    assert run["state"] == "finished", run["end_reason"]
    assert "load" in run["end_reason"], run["end_reason"]
    n = run["cycles_done"]
    assert 0.8 * COFFIN_MANSON_CYCLES < n < 1.2 * COFFIN_MANSON_CYCLES, n
    cycles = client.get(f"/api/runs/{run['id']}/cycles", params={"channel": "Fz"}).json()
    assert len(cycles) >= n - 1
    html = client.get(f"/api/runs/{run['id']}/report", params={"format": "html"}).text
    assert "ε–N point" in html and "Hysteresis loops" in html
    fields = dict(re.findall(r"<th[^>]*>([^<]+)</th>\s*<td[^>]*>([^<]+)</td>", html))
    assert abs(float(fields["Strain amplitude ε_a (measured)"]) - 0.02) < 0.002, fields
    predicted = float(fields["Predicted life N_f (preset)"].replace(",", ""))
    assert abs(predicted - COFFIN_MANSON_CYCLES) < 0.1 * COFFIN_MANSON_CYCLES, predicted
    assert fields["Outcome"] == "failure"
