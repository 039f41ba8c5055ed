"""Run results through the API: CSV / Parquet / JSON downloads, reports, and their errors."""

from __future__ import annotations

import io

import numpy as np
import pyarrow.parquet as pq
import pypdf
import pytest
from fastapi.testclient import TestClient

from engine import channels as ch
from server.outputs import read_timeseries_csv
from server.settings import Settings
from server.simulate import simulate

from .conftest import admin_client, wait_for_end


def _run(client: TestClient, profile: str, variant: str) -> dict:
    r = client.post("/api/runs", json={"profile": profile, "variant": variant, "start": True})
    assert r.status_code == 201, r.text
    done = wait_for_end(client, r.json()["id"])
    assert done["state"] == "finished", done["end_reason"]
    return done


@pytest.mark.parametrize(
    ("profile", "variant"), [("tension-bending-torsion", "square"), ("six-component", "sine")]
)
def test_paper_profiles_download_as_csv_parquet_and_pdf(
    client: TestClient, tmp_path, profile: str, variant: str
) -> None:
    run = _run(client, profile, variant)
    rid = run["id"]
    ref, _, ctx = simulate(
        profile,
        variant=variant,
        specimen_ref=None,
        controller="adaptive",
        machine_file=None,
        seed=0,
    )

    r = client.get(f"/api/runs/{rid}/data", params={"format": "csv"})
    assert r.status_code == 200
    assert r.headers["content-type"].startswith("text/csv")
    path = tmp_path / "run.csv"
    path.write_bytes(r.content)
    csv = read_timeseries_csv(path)
    assert r.text.splitlines()[0].split(",") == ch.NAMES  # the columns of hexatest simulate
    assert csv.shape == ref.shape
    np.testing.assert_allclose(csv, ref, rtol=1e-12, atol=0, equal_nan=True)

    r = client.get(f"/api/runs/{rid}/data", params={"format": "parquet"})
    assert r.status_code == 200
    table = pq.read_table(io.BytesIO(r.content))
    assert table.column_names == ch.NAMES
    np.testing.assert_array_equal(table.column("meas_Fz").to_numpy(), ref[:, ch.INDEX["meas_Fz"]])

    # same figures as hexatest simulate (the runs are tick for tick the same)
    from server.outputs import run_figures

    expect = run_figures(ref, ctx["program"], ctx["specimen_schedule"])
    got = run["summary"]["figures"]
    for a, b in zip(got["dofs"], expect["dofs"], strict=True):
        assert a["dof"] == b["dof"]
        assert a["error_p95"] == pytest.approx(b["error_p95"], rel=1e-9)

    r = client.get(f"/api/runs/{rid}/report")
    assert r.status_code == 200
    assert r.content.startswith(b"%PDF")
    text = "".join(p.extract_text() for p in pypdf.PdfReader(io.BytesIO(r.content)).pages)
    assert f"Run {rid}" in text and "program completed" in text
    html = client.get(f"/api/runs/{rid}/report", params={"format": "html"})
    assert html.headers["content-type"].startswith("text/html")
    assert "program completed" in html.text and f"{profile}" in html.text


def test_selection_time_range_and_cycles(client: TestClient) -> None:
    rid = _run(client, "tension-bending-torsion", "triangle")["id"]
    r = client.get(
        f"/api/runs/{rid}/data",
        params={"format": "json", "channels": "t,meas_Fz", "t0": 0.5, "t1": 0.7},
    )
    assert r.status_code == 200
    doc = r.json()
    assert doc["columns"] == ["t", "meas_Fz"]
    t = np.array([row[0] for row in doc["data"]])
    assert t.min() >= 0.5 and t.max() <= 0.7 and len(t) == pytest.approx(201, abs=1)
    r = client.get(
        f"/api/runs/{rid}/data",
        params={"format": "json", "channels": "t", "cycle_from": 2, "cycle_to": 2},
    )
    t = np.array([row[0] for row in r.json()["data"]])
    assert t.min() == pytest.approx(0.4, abs=2e-3) and t.max() == pytest.approx(0.8, abs=2e-3)


def test_bad_export_requests_are_4xx(client: TestClient, settings: Settings) -> None:
    rid = _run(client, "tension-bending-torsion", "triangle")["id"]
    r = client.get(f"/api/runs/{rid}/data", params={"channels": "t,bogus"})
    assert r.status_code == 422
    assert "bogus" in r.json()["detail"]["message"]
    assert client.get(f"/api/runs/{rid}/data", params={"format": "xlsx"}).status_code == 422
    assert client.get(f"/api/runs/{rid}/data", params={"every": 0}).status_code == 422
    assert client.get(f"/api/runs/{rid}/data", params={"cycle_from": 99}).status_code == 422
    assert client.get("/api/runs/999/data").status_code == 404
    assert client.get("/api/runs/999/report").status_code == 404


def test_export_cap_is_413_before_any_byte(settings: Settings) -> None:
    small = settings.model_copy(update={"export_max_rows": 1000})
    with admin_client(small) as c:
        rid = _run(c, "tension-bending-torsion", "triangle")["id"]
        r = c.get(f"/api/runs/{rid}/data")
        assert r.status_code == 413
        assert r.json()["detail"]["limit"] == 1000
        assert c.get(f"/api/runs/{rid}/data", params={"every": 10}).status_code == 200
