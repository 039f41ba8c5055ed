"""Two consoles (two stations, simulated machines) on one PostgreSQL database."""

from __future__ import annotations

from pathlib import Path

from fastapi.testclient import TestClient

from server.settings import Settings
from tests.support.postgres import PostgresServer

from .conftest import admin_client, wait_for_end, wait_for_state

TBT = {"profile": "tbt-20s", "variant": "triangle", "pacing": "realtime"}


def test_two_stations_share_one_database(postgres: PostgresServer, tmp_path: Path) -> None:
    url = postgres.database()

    def settings(station: str) -> Settings:
        return Settings(
            data_dir=tmp_path / station, database_url=url, station=station, viser_enabled=False
        )

    with (
        admin_client(settings("station-a")) as a,
        admin_client(settings("station-b")) as b,
    ):
        doc = a.get("/api/profiles/tension-bending-torsion").json()["document"]
        doc.update(name="tbt-20s", duration_s=20.0)  # long enough to overlap the two runs
        assert a.post("/api/profiles", json={"document": doc}).status_code == 201
        run_a = a.post("/api/runs", json={**TBT, "start": True}).json()
        run_b = b.post("/api/runs", json={**TBT, "start": True}).json()
        assert (run_a["station"], run_b["station"]) == ("station-a", "station-b")
        wait_for_state(a, run_a["id"], "running")
        wait_for_state(b, run_b["id"], "running")
        assert a.get(f"/api/runs/{run_a['id']}").json()["state"] == "running"
        assert b.get(f"/api/runs/{run_b['id']}").json()["state"] == "running"  # both at once

        # a second run on station A, through A and through B: 409 naming A's live run
        for console in (a, b):
            r = console.post("/api/runs", json={**TBT, "station": "station-a", "start": True})
            assert r.status_code == 409, r.text
            assert f"held by run {run_a['id']}" in r.json()["detail"]["message"]
        # a created run of station A cannot be started by B's console even when A is free
        assert a.post(f"/api/runs/{run_a['id']}/stop").status_code == 200
        assert b.post(f"/api/runs/{run_b['id']}/stop").status_code == 200
        for rid in (run_a["id"], run_b["id"]):
            assert wait_for_end(a if rid == run_a["id"] else b, rid)["state"] == "finished"
        queued = b.post("/api/runs", json={**TBT, "station": "station-a"}).json()
        r = b.post(f"/api/runs/{queued['id']}/start")
        assert r.status_code == 409 and "start it there" in r.json()["detail"]["message"]

        for console in (a, b):  # either console lists both stations' runs
            page = console.get("/api/runs", params={"state": "finished"}).json()
            assert {r["station"] for r in page["items"]} == {"station-a", "station-b"}
            only_b = console.get("/api/runs", params={"station": "station-b"}).json()
            assert [r["id"] for r in only_b["items"]] == [run_b["id"]]
        # and either console serves either run's data
        csv = a.get(f"/api/runs/{run_b['id']}/data", params={"channels": "t"}).text
        assert len(csv.splitlines()) == run_b_rows(b, run_b["id"]) + 1


def run_b_rows(client: TestClient, rid: int) -> int:
    return int(client.get(f"/api/runs/{rid}").json()["rows"])
