"""A 10-minute test at 1 kHz through the console stores every recorded tick, no drops."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from server.store import samples as sample_store
from tests.support.records import rows_of

from .conftest import wait_for_end

pytestmark = pytest.mark.slow
DURATION_S = 600.0


def test_ten_minute_run_stores_every_tick(client: TestClient) -> None:
    doc = client.get("/api/profiles/tension-bending-torsion").json()["document"]
    doc.update(name="tbt-10-min", duration_s=DURATION_S)
    assert client.post("/api/profiles", json={"document": doc}).status_code == 201
    r = client.post(
        "/api/runs",
        json={"profile": "tbt-10-min", "variant": "triangle", "pacing": "fast", "start": True},
    )
    assert r.status_code == 201, r.text
    done = wait_for_end(client, r.json()["id"], timeout_s=1800)
    assert done["state"] == "finished", done["end_reason"]
    ticks = round(DURATION_S * 1000) + 100 + 1  # program, 0.1 s unload, the last tick
    assert done["ticks"] == ticks
    assert done["rows"] == rows_of(ticks)  # every recorded tick
    assert done["dropped_blocks"] == 0
    with client.app.state.console.sessions() as s:
        assert sample_store.stored_rows(s, done["id"]) == rows_of(ticks)
    assert done["cycles_done"] == round(DURATION_S * 2.5)
    cycles = client.get(
        f"/api/runs/{done['id']}/cycles", params={"channel": "Fz", "first": 1495, "last": 1500}
    ).json()
    assert [c["cycle"] for c in cycles] == list(range(1495, 1501))
