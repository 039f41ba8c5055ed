"""Runs through the API, end to end on the simulated machine in its own engine process."""

from __future__ import annotations

import itertools
import json
import time

import numpy as np
import pytest
from fastapi.testclient import TestClient

from server.settings import Settings
from server.store import samples as sample_store

from .conftest import admin_client, wait_for_end, wait_for_state

TBT = {"profile": "tension-bending-torsion", "variant": "triangle"}


def _start(client: TestClient, **body) -> dict:
    r = client.post("/api/runs", json={**TBT, "start": True, **body})
    assert r.status_code == 201, r.text
    return r.json()


def test_run_end_to_end_stores_every_tick(client: TestClient) -> None:
    run = _start(client, operator="alice")
    assert run["profile_version"] == 1
    # live, or already finished on a fast database (the row keeps the target: seen 0 once)
    assert run["cycles_target"] == 5
    done = wait_for_end(client, run["id"])
    assert done["cycles_target"] == 5
    assert done["state"] == "finished", done["end_reason"]
    assert done["end_reason"] == "program completed"
    assert done["ticks"] > 0
    assert done["rows"] == done["summary"]["engine_rows"]  # every recorded tick stored
    assert done["cycles_done"] == 5
    figs = {f["dof"]: f for f in done["summary"]["figures"]["dofs"]}
    assert set(figs) == {"Fz", "Mx", "Mz"}
    assert all(f["error_p95"] < 0.04 for f in figs.values())
    cycles = client.get(f"/api/runs/{run['id']}/cycles", params={"channel": "Fz"}).json()
    assert [c["cycle"] for c in cycles] == [1, 2, 3, 4, 5]
    assert all(abs(c["cmd_peak"] - 20e3) < 1.0 for c in cycles)
    assert all(abs(c["peak"] - 20e3) < 0.04 * 20e3 for c in cycles)
    kinds = [e["message"] for e in client.get(f"/api/runs/{run['id']}/events").json()]
    assert "armed → running" in kinds and "stopping → finished" in kinds
    assert any(m.startswith("load cells tared over 0.100 s (100 readings): ") for m in kinds)
    audit = client.get(f"/api/runs/{run['id']}/audit").json()
    assert {a["action"] for a in audit} >= {"run.create", "run.start"}


def test_second_run_is_refused_with_409_naming_the_holder(client: TestClient) -> None:
    first = _start(client, pacing="realtime")
    wait_for_state(client, first["id"], "running")
    r = client.post("/api/runs", json={**TBT, "start": True})
    assert r.status_code == 409
    assert f"run {first['id']}" in r.json()["detail"]["message"]
    assert client.post(f"/api/runs/{first['id']}/abort").status_code == 200
    done = wait_for_end(client, first["id"])
    assert done["state"] == "aborted"
    assert done["end_reason"] == "aborted by operator"


def test_pause_resume_stop(client: TestClient) -> None:
    run = _start(client, pacing="realtime")
    rid = run["id"]
    wait_for_state(client, rid, "running")
    assert client.post(f"/api/runs/{rid}/pause").status_code == 200
    wait_for_state(client, rid, "paused")
    live = client.get(f"/api/runs/{rid}").json()["progress"]
    assert live["state"] == "paused" and 0 < live["percent"] < 100
    assert client.post(f"/api/runs/{rid}/resume").status_code == 200
    wait_for_state(client, rid, "running")
    assert client.post(f"/api/runs/{rid}/stop").status_code == 200
    done = wait_for_end(client, rid)
    assert done["state"] == "finished"
    assert done["end_reason"] == "stopped by operator"
    assert done["duration_s"] < 2.0
    # commands to a run that is not live: 409, never 5xx
    assert client.post(f"/api/runs/{rid}/pause").status_code == 409
    assert client.post(f"/api/runs/{rid}/start").status_code == 409


def test_a_run_that_names_no_controller_takes_the_profiles(client: TestClient) -> None:
    listed = {p["name"]: p for p in client.get("/api/profiles").json()}
    assert listed["hcf"]["controller"]["kind"] == "pid"
    assert listed["tension-bending-torsion"]["controller"] is None
    made = []
    for body in (
        {"profile": "hcf"},  # the profile's: the PID
        {"profile": "hcf", "controller": {"kind": "adaptive"}},  # named: replaces it whole
        TBT,  # no `controller:`: the adaptive controller's defaults
    ):
        r = client.post("/api/runs", json=body)
        assert r.status_code == 201, r.text
        made.append(r.json())
    assert [m["controller"]["kind"] for m in made] == ["pid", "adaptive", "adaptive"]
    assert made[0]["controller"]["gains"] == made[1]["controller"]["gains"]
    for m in made:  # never started: nothing holds the machine
        assert client.get(f"/api/runs/{m['id']}").json()["state"] == "created"


def test_bad_run_requests_are_4xx_naming_the_field(client: TestClient) -> None:
    cases = [
        ({"profile": "nope"}, 404, "profile"),
        ({**TBT, "variant": "sine"}, 422, "variant"),
        ({**TBT, "specimen_model": "unobtainium"}, 422, "specimen"),
        ({**TBT, "specimen_id": 999}, 404, "specimen_id"),
        ({**TBT, "version": 7}, 404, "version"),
    ]
    for body, code, field in cases:
        r = client.post("/api/runs", json=body)
        assert r.status_code == code, (body, r.text)
        assert r.json()["detail"]["field"] == field
    r = client.post("/api/runs", json={**TBT, "controller": {"kind": "magic"}})
    assert r.status_code == 422
    assert r.json()["detail"][0]["loc"][-2:] == ["controller", "kind"]
    bad = {"kind": "adaptive", "estimator": {"adaptation": "psychic", "unloading_fraction": 1.5}}
    r = client.post("/api/runs", json={**TBT, "controller": bad})
    assert r.status_code == 422
    named = {tuple(e["loc"][-3:]): e["msg"] for e in r.json()["detail"]}
    assert "'rls' or 'unloading'" in named[("controller", "estimator", "adaptation")]
    assert "less than 1" in named[("controller", "estimator", "unloading_fraction")]
    assert client.post("/api/runs", content=b"{not json").status_code == 422
    assert client.get("/api/runs/0").status_code == 422
    assert client.get("/api/runs/12345").status_code == 404
    assert client.post("/api/runs/1/jump").status_code in (404, 422)


def test_runs_list_and_filter(client: TestClient) -> None:
    a = client.post("/api/runs", json={**TBT, "operator": "alice"}).json()
    b = client.post("/api/runs", json={"profile": "six-component", "operator": "bob"}).json()
    page = client.get("/api/runs").json()
    assert page["total"] == 2
    assert [r["id"] for r in page["items"]] == [b["id"], a["id"]]
    only = client.get("/api/runs", params={"profile": "six-component"}).json()
    assert [r["id"] for r in only["items"]] == [b["id"]]
    assert client.get("/api/runs", params={"operator": "alice"}).json()["total"] == 1
    assert client.get("/api/runs", params={"state": "created"}).json()["total"] == 2
    assert client.get("/api/runs", params={"limit": 0}).status_code == 422


def test_run_through_the_api_matches_hexatest_simulate(client: TestClient, settings) -> None:
    from server.simulate import simulate

    run = _start(client)
    done = wait_for_end(client, run["id"])
    assert done["state"] == "finished"
    ref, _, _ = simulate(
        "tension-bending-torsion",
        variant="triangle",
        specimen_ref=None,
        controller="adaptive",
        machine_file=None,
        seed=0,
    )
    console = client.app.state.console
    with console.sessions() as s:
        data = sample_store.load_all(s, run["id"], len(done["channels"]))
    assert data.shape == ref.shape
    np.testing.assert_array_equal(data, ref)  # same engine, same seed: tick for tick


def test_restart_keeps_finished_runs_and_marks_live_ones_interrupted(settings: Settings) -> None:
    with admin_client(settings) as c:
        done = wait_for_end(c, _start(c)["id"])
    # a run left "running" in the database, as a crash would leave it
    with admin_client(settings) as c:
        console = c.app.state.console
        with console.sessions() as s:
            from server.store import runs as run_store

            run_store.set_fields(s, done["id"], state="running")
            s.commit()
    with admin_client(settings) as c:
        again = c.get(f"/api/runs/{done['id']}").json()
        assert again["state"] == "interrupted"
        assert again["rows"] == done["rows"]  # committed samples intact
        assert again["summary"]["figures"] == done["summary"]["figures"]


@pytest.mark.parametrize("path", ["/api/live", "/ws/live"])
def test_live_stream_carries_frames_events_and_done(client: TestClient, path: str) -> None:
    run = _start(client, pacing="realtime")
    frames, events = [], []
    if path == "/ws/live":
        with client.websocket_connect(f"/ws/live?run_id={run['id']}") as ws:
            while True:
                msg = ws.receive_json()
                (frames if msg["type"] == "frame" else events).append(msg)
                if msg["type"] == "done":
                    break
    else:
        with client.stream("GET", "/api/live", params={"run_id": run["id"]}) as r:
            assert r.headers["content-type"].startswith("text/event-stream")
            for line in r.iter_lines():
                if line.startswith("data: "):
                    msg = json.loads(line[6:])
                    (frames if msg["type"] == "frame" else events).append(msg)
                    if msg["type"] == "done":
                        break
    assert events[-1]["type"] == "done" and events[-1]["state"] == "finished", events[-3:]
    assert len(frames) >= 30  # 2 s at ≥ 30 Hz ... less the spawn
    samples = [v for f in frames for v in f["samples"]["meas_Fz"]]
    assert max(samples) > 15e3  # the live values follow the load
    assert frames[-1]["status"]["percent"] > 90
    assert any(e.get("kind") == "state" for e in events)


class _Acking:
    """A live-socket reader that acknowledges every message it reads."""

    def __init__(self, ws) -> None:
        self.ws, self.received = ws, 0

    def read(self) -> dict:
        msg = self.ws.receive_json()
        self.received += 1
        self.ws.send_json({"type": "ack", "received": self.received})
        return msg

    def frames(self, n: int) -> tuple[list[list[float]], list[dict]]:
        """The next ``n`` frames' sample times (and every message on the way)."""
        times, seen = [], []
        while len(times) < n:
            seen.append(msg := self.read())
            assert msg["type"] != "done", seen
            if msg["type"] == "frame" and msg["n"] > 0:
                times.append(msg["samples"]["t"])
        return times, seen


def test_a_flow_controlled_live_socket_reads_the_newest_frames_after_a_stall(
    client: TestClient,
) -> None:
    """A client with ``window=`` has at most that many messages unacknowledged; while it does
    not read, its oldest frames are dropped at the hub (not queued in the socket), so after a
    1.5 s stall it reads a jump of ~1.1 s (the stall less what was in flight and queued: 4
    messages and 8 frames, ~0.4 s at 30 Hz) and is told how many it missed. Without ``window``
    every gap is one sample (5 ms): the stall's frames wait in the socket."""
    run = _start(client, pacing="realtime")
    with client.websocket_connect(f"/ws/live?run_id={run['id']}&window=4") as ws:
        reader = _Acking(ws)
        before, _ = reader.frames(3)
        time.sleep(1.5)  # the stall: the server sends at most 4 messages meanwhile
        after, seen = reader.frames(8)
        gaps = [b[0] - a[-1] for a, b in itertools.pairwise([before[-1], *after])]
    # what was in flight (≤ 4 messages) comes first, then the newest frames: a jump of ~1.1 s
    assert max(gaps) >= 0.5, gaps
    assert any(m.get("dropped", 0) > 0 for m in seen), seen
    wait_for_end(client, run["id"])
