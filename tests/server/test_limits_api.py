"""Limits through the console: a run's own limit trips, latches, is reset and the run is stopped."""

from __future__ import annotations

from fastapi.testclient import TestClient

from .conftest import wait_for_end, wait_for_state

RUN = {"profile": "tension-bending-torsion", "variant": "triangle", "start": True}
FZ_10KN_HOLD = {
    "wrench": {"enabled": True, "abs": [None, None, 10e3, None, None, None], "action": "hold"}
}


def test_run_limit_trips_holds_until_reset_then_stops(client: TestClient) -> None:
    r = client.post("/api/runs", json={**RUN, "limits": FZ_10KN_HOLD})
    assert r.status_code == 201, r.text
    rid = r.json()["id"]
    assert r.json()["limits"]["wrench"]["action"] == "hold"
    wait_for_state(client, rid, "held")
    machine = client.get("/api/machine").json()
    assert machine["live_run"] == rid
    assert any(lim["kind"] == "wrench" for lim in machine["limits"])  # the machine layer listed
    # latched: resume is refused by the engine, nothing moves until reset
    assert client.post(f"/api/runs/{rid}/resume").status_code == 200
    wait_for_state(client, rid, "held")
    assert client.post(f"/api/runs/{rid}/reset").status_code == 200
    wait_for_state(client, rid, "cleared")
    assert client.post(f"/api/runs/{rid}/stop").status_code == 200
    done = wait_for_end(client, rid)
    assert done["state"] == "finished", done["end_reason"]
    events = client.get(f"/api/runs/{rid}/events").json()
    trips = [e for e in events if e["kind"] == "limit"]
    assert len(trips) == 1
    assert trips[0]["data"]["channel"] == "Fz" and trips[0]["data"]["action"] == "hold"
    assert abs(trips[0]["data"]["value"]) >= 10e3
    audit = {a["action"] for a in client.get(f"/api/runs/{rid}/audit").json()}
    assert {"run.reset", "run.stop"} <= audit


def test_bad_run_limits_are_422_naming_the_field(client: TestClient) -> None:
    bad = {"wrench": {"enabled": True, "abs": [1, 2, 3], "action": "hold"}}
    r = client.post("/api/runs", json={**RUN, "start": False, "limits": bad})
    assert r.status_code == 422
    assert any("limits" in str(e["loc"]) for e in r.json()["detail"])
    r = client.post(
        "/api/runs", json={**RUN, "start": False, "limits": {"wrench": {"action": "explode"}}}
    )
    assert r.status_code == 422
