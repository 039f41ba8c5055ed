"""A fatigue run through the console stores full samples only for the logged cycles.

The hcf profile (profiles/hcf.yaml: Fz sine at 20 Hz, R = 0.1, AISI 4340, PID) with the runout
cut to 250 cycles, fast pacing: the engine process ships the rows of cycles 1, 2, 5, 10, 20,
50, 100, 200 (the 1-2-5 log plan), the preload ramp and the final cycles with the unloading, and
the summary of every cycle; the rows of the other cycles never leave it.

Measured (SQLite, this test): one logged 20 Hz cycle is 50 rows, 29.6 kB raw, 20.9 kB as zlib
blocks (74 float64 columns; the noise in the measured channels barely compresses); three per
decade: 63 kB of waveforms per decade, whatever the decade. The summaries of every cycle are
packed in blocks of 1,024 cycles (server/store/cycles.py: float64 times, float32 values, byte-
shuffled and zlib-compressed): 15.7 B a cycle on SQLite (dbstat on 10^5 cycles with the measured
cycles' statistics, written as the writer does, 20 cycles a commit; a row per cycle was 115 B), so
decade k adds 9·10^k · 15.7 B: for 10^7 cycles of one channel ~0.16 GB of summaries and 1.4 MB of
waveforms (22 logged cycles), against ~210 GB storing every tick (5·10^8 rows at ~420 B
compressed). Incompressible values would take ~44 B a cycle (estimated: 40 B of columns and the
same ~4 B of pages and block rows): 0.44 GB.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from fastapi.testclient import TestClient
from prometheus_client.parser import text_string_to_metric_families
from sqlalchemy import func, select, text

from engine import channels as ch
from engine.fatigue import LogSchedule
from server.db import make_engine, make_sessionmaker, upgrade_to_head
from server.db.models import SampleBlock
from server.store import cycles as cycle_store
from server.store import samples as sample_store

from .conftest import wait_for_end
from .test_migrations import _run_row

PROFILES = Path(__file__).resolve().parents[2] / "profiles"
RUNOUT = 250
F_HZ = 20.0
RATE_HZ = 1000.0
MEASURED_CYCLES = 100_000  # summaries written for the storage measurement
PER_COMMIT = (
    20  # cycles per writer commit there (1 s at 20 Hz; 2, as in real time, stores the same)
)


def hcf_document(**fatigue: Any) -> dict[str, Any]:
    doc = yaml.safe_load((PROFILES / "hcf.yaml").read_text())
    doc["name"] = "hcf-short"
    doc["duration_s"] = 30.0
    doc["fatigue"].update(runout_cycles=RUNOUT, **fatigue)
    return doc


def start_fatigue_run(client: TestClient, document: dict[str, Any]) -> dict[str, Any]:
    r = client.post("/api/profiles", json={"document": document, "reason": "test"})
    assert r.status_code == 201, r.text
    r = client.post(
        "/api/runs",
        json={
            "profile": document["name"],
            "variant": "sine",
            "controller": {"kind": "pid"},
            "pacing": "fast",
            "start": True,
        },
    )
    assert r.status_code == 201, r.text
    return wait_for_end(client, r.json()["id"])


@pytest.fixture
def fatigue_run(client: TestClient) -> dict[str, Any]:
    return start_fatigue_run(client, hcf_document())


def test_only_logged_cycles_keep_their_samples(client: TestClient, fatigue_run) -> None:
    run = fatigue_run
    assert run["state"] == "finished", run["end_reason"]
    assert run["end_reason"].startswith(f"runout: {RUNOUT} cycles")
    assert run["cycles_done"] == RUNOUT == run["summary"]["cycles_done"]
    assert run["summary"]["fatigue"]["waveform_cycles"] >= len(LogSchedule().logged_up_to(RUNOUT))
    ticks = run["summary"]["engine_rows"]
    assert ticks >= (1.0 + RUNOUT / F_HZ) * RATE_HZ  # the preload ramp and every cycle ran
    sessions = client.app.state.console.sessions
    with sessions() as s:
        data = sample_store.load_all(s, run["id"], len(run["channels"]))
        n_summaries = cycle_store.count(s, run["id"], "Fz")
        flagged = [c.cycle for c in cycle_store.read(s, run["id"], waveform=True)]
        blob = s.scalar(
            select(func.sum(func.length(SampleBlock.data))).where(SampleBlock.run_id == run["id"])
        )
    assert run["rows"] == data.shape[0] < 0.25 * ticks
    # the metrics count what is stored and, apart, what the engine recorded
    metrics = {
        s.name: s.value
        for family in text_string_to_metric_families(client.get("/metrics").text)
        for s in family.samples
    }
    assert metrics["hexatest_samples_stored_total"] == run["rows"]
    assert metrics["hexatest_samples_recorded_total"] == ticks
    assert np.all(np.diff(data[:, 0]) > 0)  # in time order, no row twice
    # which cycle each stored row is in, from the summaries' time spans
    cycles = client.get(f"/api/runs/{run['id']}/cycles", params={"limit": 10_000}).json()
    assert [c["cycle"] for c in cycles] == list(range(1, len(cycles) + 1))
    assert len(cycles) == n_summaries >= RUNOUT - 1  # every cycle (the last may be open)
    t = data[:, 0]
    per_cycle = {
        c["cycle"]: int(np.count_nonzero((t >= c["t_start"]) & (t < c["t_end"]))) for c in cycles
    }
    spc = RATE_HZ / F_HZ
    logged = LogSchedule().logged_up_to(RUNOUT)
    for n in logged:
        assert abs(per_cycle[n] - spc) <= 1, (n, per_cycle[n])
    final = {n for n, k in per_cycle.items() if k and n not in logged}
    assert final and min(final) >= len(cycles) - 3  # the last three cycles, nothing else
    assert all(per_cycle[n] == 0 for n in per_cycle if n not in logged and n not in final)
    assert set(flagged) == set(logged) | final
    # the preload (before cycle 1) and the unloading (after the last) are kept whole
    assert np.count_nonzero(t < cycles[0]["t_start"]) >= 0.99 * RATE_HZ
    states = data[:, ch.INDEX["state"]]
    assert np.count_nonzero(states != states[0]) > 0
    # each summary is a cycle of the 20 Hz sine: peak and valley near 62.6 kN and 6.3 kN
    stable = [c for c in cycles if c["cycle"] > 20]
    assert all(abs(c["peak"] - 62_555.6) < 0.01 * 56_300 for c in stable)
    assert all(abs(c["valley"] - 6_255.6) < 0.01 * 56_300 for c in stable)
    assert all(abs(c["mean"] - 0.5 * (c["peak"] + c["valley"])) < 1e-6 for c in stable)
    assert all(abs(c["stiffness"] - 2.02e8) < 0.03 * 2.02e8 for c in stable)
    # the loop area (~0.4 J) is a few % of F·Δx; a cycle's open ends (noise of ~10 nm in x
    # times the 34 kN mean) can flip one, not the typical cycle
    energies = np.array([c["energy"] for c in stable])
    assert np.median(energies) > 0.1 and np.mean(energies > 0) > 0.9
    # bytes per decade of waveforms: three logged cycles, compressed (raw: 50 × 74 × 8 B)
    per_logged = blob / data.shape[0] * spc
    assert per_logged < 0.8 * spc * ch.N_CHANNELS * 8, per_logged


def test_cycle_summaries_page_thin_and_pick_log_spaced(client: TestClient, fatigue_run) -> None:
    url = f"/api/runs/{fatigue_run['id']}/cycles"
    every = client.get(url, params={"channel": "Fz", "every": 50}).json()
    assert [c["cycle"] for c in every] == [50, 100, 150, 200]
    picked = client.get(url, params={"spacing": "log", "points": 12}).json()
    numbers = [c["cycle"] for c in picked]
    assert numbers[0] == 1 and numbers == sorted(set(numbers)) and 8 <= len(numbers) <= 13
    ratios = np.diff(np.log(numbers[3:]))  # even on a log axis once past the rounding
    assert ratios.max() < 2.5 * ratios.min()
    page = client.get(url, params={"first": 100, "limit": 5, "offset": 5}).json()
    assert [c["cycle"] for c in page] == [105, 106, 107, 108, 109]
    logged = client.get(url, params={"waveform": True, "last": 200}).json()
    assert [c["cycle"] for c in logged] == LogSchedule().logged_up_to(200)
    for params, field in (
        ({"limit": 10_001}, "limit"),
        ({"points": 5}, "points"),
        ({"spacing": "log", "every": 3}, "every"),
        ({"spacing": "log", "points": 2001}, "points"),
        ({"first": 10, "last": 5}, "last"),
        ({"every": 0}, "every"),
    ):
        r = client.get(url, params=params)
        assert r.status_code == 422, (params, r.text)
        assert field in r.text, (params, r.text)


def test_report_shows_the_life_point_trends_and_loops(client: TestClient, fatigue_run) -> None:
    r = client.get(f"/api/runs/{fatigue_run['id']}/report", params={"format": "html"})
    assert r.status_code == 200, r.text
    html = r.text
    assert "Fatigue results" in html and "S–N point" in html
    assert "Trends per cycle" in html and "Hysteresis loops" in html
    assert f"{RUNOUT:,}" in html and "runout" in html
    # the 4340 preset at the measured amplitude: σ_ar ≈ 560/(1 − 684/1879) ≈ 880 MPa and a
    # Basquin life of ~3.4e3 cycles (profiles/hcf.yaml)
    assert "Predicted life N_f (preset)" in html
    predicted = float(
        html.split("Predicted life N_f (preset)")[1].split("<td>")[1].split("<")[0].replace(",", "")
    )
    assert 0.8 * 3380 < predicted < 1.25 * 3380, predicted
    assert f"{RUNOUT} cycle rows" not in html  # the table loads the first and last rows only
    pdf = client.get(f"/api/runs/{fatigue_run['id']}/report", params={"format": "pdf"})
    assert pdf.status_code == 200 and pdf.content.startswith(b"%PDF")
    assert len(pdf.content) > 50_000  # the three fatigue plots are in it too


def _like(cycles: list[dict[str, Any]], n: int, rng: np.random.Generator) -> list[dict[str, Any]]:
    """n cycle summaries with the statistics of the measured ones: each value Gaussian with its
    mean and scatter, each cycle as long as a measured one (bootstrap), chained in time."""
    stable = [c for c in cycles if c["cycle"] > 20]
    out: list[dict[str, Any]] = []
    periods = rng.choice([c["t_end"] - c["t_start"] for c in stable], n)
    t_end = stable[0]["t_start"] + np.cumsum(periods)
    drawn = {
        name: rng.normal(np.mean(v), np.std(v), n)
        for name in cycle_store.VALUES
        if (v := [c[name] for c in stable])
    }
    for i in range(n):
        row = {name: float(drawn[name][i]) for name in cycle_store.VALUES}
        t0 = float(t_end[i - 1]) if i else stable[0]["t_start"]
        out.append({"channel": "Fz", "cycle": i + 1, "t_start": t0, "t_end": float(t_end[i]),
                    "waveform": False, **row})  # fmt: skip
    return out


def test_the_summaries_of_10e7_cycles_fit_in_1_gb(
    request: pytest.FixtureRequest, database_url: str, tmp_path: Path
) -> None:
    """10^5 cycle summaries like the HCF run's, written as the writer does (open block rewritten
    by each commit), measured with SQLite's dbstat (pages of the tables and their indexes)."""
    if not database_url.startswith("sqlite"):
        pytest.skip("dbstat measures SQLite's pages")
    run = request.getfixturevalue("fatigue_run")
    client: TestClient = request.getfixturevalue("client")
    measured = client.get(f"/api/runs/{run['id']}/cycles", params={"limit": 10_000}).json()
    written = _like(measured, MEASURED_CYCLES, np.random.default_rng(5))
    engine = make_engine(f"sqlite:///{tmp_path / 'measure.db'}")
    upgrade_to_head(engine)
    with engine.begin() as c:
        _run_row(c, 1)
    sessions = make_sessionmaker(engine)
    appender = cycle_store.Appender(1)
    for k in range(0, MEASURED_CYCLES, PER_COMMIT):
        with sessions() as s:
            appender.add(s, written[k : k + PER_COMMIT])
            s.commit()
        appender.committed()
    with engine.connect() as c:
        stored = c.execute(
            text(
                "SELECT SUM(pgsize) FROM dbstat WHERE name IN (SELECT name FROM sqlite_master "
                "WHERE tbl_name IN ('cycle_blocks', 'cycle_waveforms'))"
            )
        ).scalar()
        free = c.execute(text("PRAGMA freelist_count")).scalar()
        page = c.execute(text("PRAGMA page_size")).scalar()
    with sessions() as s:
        back = cycle_store.read(s, 1, first=MEASURED_CYCLES - 2_500, limit=3_000)
    engine.dispose()
    assert [c.cycle for c in back] == list(range(MEASURED_CYCLES - 2_500, MEASURED_CYCLES + 1))
    for got, want in zip(back, written[MEASURED_CYCLES - 2_501 :], strict=True):
        assert (got.t_start, got.t_end) == (want["t_start"], want["t_end"])  # float64: exact
        assert got.peak == float(np.float32(want["peak"]))
    per_cycle = stored / MEASURED_CYCLES
    # measured 15.7 B a cycle (the command's peaks barely vary; with a noisier command ~24 B);
    # the rewrites of the open block leave only a few free pages behind
    assert per_cycle < 25, per_cycle
    assert free * page < 0.05 * stored, (free, page)
    # 10^7 cycles of one channel: the summaries plus 63 kB of waveforms per decade
    total = per_cycle * 1e7 + 7 * 63e3
    assert total < 0.25e9, total  # ~0.16 GB: the 1 GB goal with a factor 4 or more to spare
