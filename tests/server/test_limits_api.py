"""Limits through the console: a run's own limit trips, latches, is reset and the run is stopped;
setting, changing and overriding limits needs a reason and is audited with old and new values."""

from __future__ import annotations

from fastapi.testclient import TestClient

from .conftest import wait_for_end, wait_for_state

REASON = "specimen S-12: 10 kN proof load"
RUN = {"profile": "tension-bending-torsion", "variant": "triangle", "start": True}
FZ_10KN_HOLD = {
    "wrench": {"enabled": True, "abs": [None, None, 10e3, None, None, None], "action": "hold"}
}


def test_run_limit_trips_holds_until_reset_then_stops(client: TestClient) -> None:
    r = client.post("/api/runs", json={**RUN, "limits": FZ_10KN_HOLD, "reason": REASON})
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
    r = client.post(f"/api/runs/{rid}/reset", json={"reason": " "})
    assert r.status_code == 422 and r.json()["detail"]["field"] == "reason"
    assert client.post(f"/api/runs/{rid}/reset").status_code == 422  # no body
    r = client.post(f"/api/runs/{rid}/reset", json={"reason": "load cell checked, specimen ok"})
    assert r.status_code == 200
    wait_for_state(client, rid, "cleared")
    assert client.post(f"/api/runs/{rid}/stop").status_code == 200
    done = wait_for_end(client, rid)
    assert done["state"] == "finished", done["end_reason"]
    events = client.get(f"/api/runs/{rid}/events").json()
    trips = [e for e in events if e["kind"] == "limit"]
    assert len(trips) == 1
    assert trips[0]["data"]["channel"] == "Fz" and trips[0]["data"]["action"] == "hold"
    assert abs(trips[0]["data"]["value"]) >= 10e3
    audit = {a["action"]: a for a in client.get(f"/api/runs/{rid}/audit").json()}
    assert {"run.reset", "run.stop", "run.limits"} <= set(audit)
    reset = audit["run.reset"]
    assert (reset["actor"], reset["reason"]) == ("admin", "load cell checked, specimen ok")
    assert reset["detail"]["tripped"] != []  # the limits it overrode


def test_bad_run_limits_are_422_naming_the_field(client: TestClient) -> None:
    bad = {"wrench": {"enabled": True, "abs": [1, 2, 3], "action": "hold"}}
    r = client.post("/api/runs", json={**RUN, "start": False, "limits": bad})
    assert r.status_code == 422
    assert any("limits" in str(e["loc"]) for e in r.json()["detail"])
    r = client.post(
        "/api/runs", json={**RUN, "start": False, "limits": {"wrench": {"action": "explode"}}}
    )
    assert r.status_code == 422


def test_run_limits_need_a_reason_and_are_audited_as_a_change_from_none(
    client: TestClient, as_role
) -> None:
    body = {**RUN, "start": False, "limits": FZ_10KN_HOLD}
    r = client.post("/api/runs", json=body)
    assert r.status_code == 422 and r.json()["detail"]["field"] == "reason"
    assert client.get("/api/runs").json()["total"] == 0  # nothing made
    r = as_role("operator").post("/api/runs", json={**body, "reason": REASON, "operator": "x"})
    assert r.status_code == 201, r.text
    rid = r.json()["id"]
    entries = {a["action"]: a for a in client.get(f"/api/runs/{rid}/audit").json()}
    assert entries["run.create"]["actor"] == "operator"  # who asked, not the body's operator
    change = entries["run.limits"]
    assert (change["actor"], change["reason"]) == ("operator", REASON)
    assert change["detail"]["old"] is None
    assert change["detail"]["new"]["wrench"]["abs"][2] == 10e3
    # no limits: no reason needed, nothing recorded
    plain = client.post("/api/runs", json={**RUN, "start": False}).json()["id"]
    actions = {a["action"] for a in client.get(f"/api/runs/{plain}/audit").json()}
    assert "run.limits" not in actions


def test_changing_a_runs_limits_needs_an_engineer_a_reason_and_an_unstarted_run(
    client: TestClient, as_role
) -> None:
    r = client.post("/api/runs", json={**RUN, "start": False})
    rid = r.json()["id"]
    assert r.json()["limits"] is None
    tighter = {"wrench": {**FZ_10KN_HOLD["wrench"], "abs": [None, None, 5e3, None, None, None]}}
    change = {"limits": tighter, "reason": "thinner specimen"}
    assert as_role("operator").put(f"/api/runs/{rid}/limits", json=change).status_code == 403
    eng = as_role("engineer")
    for reason in ("", "   "):
        r = eng.put(f"/api/runs/{rid}/limits", json={**change, "reason": reason})
        assert r.status_code == 422 and r.json()["detail"]["field"] == "reason"
    r = eng.put(f"/api/runs/{rid}/limits", json={"limits": tighter})
    assert r.status_code == 422 and r.json()["detail"]["field"] == "reason"
    r = eng.put(f"/api/runs/{rid}/limits", json=change)
    assert r.status_code == 200, r.text
    assert r.json()["limits"]["wrench"]["abs"][2] == 5e3
    r = eng.put(f"/api/runs/{rid}/limits", json={"limits": None, "reason": "back to machine's"})
    assert r.status_code == 200 and r.json()["limits"] is None
    changes = [
        a for a in client.get(f"/api/runs/{rid}/audit").json() if a["action"] == "run.limits"
    ]
    assert [(a["actor"], a["reason"]) for a in changes] == [
        ("engineer", "back to machine's"),
        ("engineer", "thinner specimen"),
    ]
    assert changes[1]["detail"]["old"] is None
    assert changes[1]["detail"]["new"]["wrench"]["abs"][2] == 5e3
    assert changes[0]["detail"]["old"]["wrench"]["abs"][2] == 5e3
    assert changes[0]["detail"]["new"] is None
    # once started the engine checks them every tick: fixed
    assert client.post(f"/api/runs/{rid}/start").status_code == 200
    r = eng.put(f"/api/runs/{rid}/limits", json=change)
    assert r.status_code == 409 and "fixed once it starts" in r.json()["detail"]["message"]
    wait_for_end(client, rid)
