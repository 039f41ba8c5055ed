"""The console on the emulated CAN machine: the whole CAN path (CANopen over python-can's
virtual bus, emulated drives) behind the same API, at the CAN control rate."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from engine.errors import ConfigError
from server.api import create_app
from server.settings import Settings

from .conftest import admin_client, wait_for_end

pytestmark = pytest.mark.slow


def test_run_over_the_emulated_can_bus(settings: Settings) -> None:
    can = settings.model_copy(update={"machine": "can-emulated"})
    with admin_client(can) as c:
        machine = c.get("/api/machine").json()
        assert machine["kind"] == "can-emulated"
        assert 500 <= machine["control_rate_hz"] <= 520  # the highest rate the bus budget allows
        r = c.post(
            "/api/runs",
            json={"profile": "tension-bending-torsion", "variant": "triangle", "start": True},
        )
        assert r.status_code == 201, r.text
        # λ carried to the CAN rate, stored with the run (0.98 at 1 kHz ≈ 0.961 at 510 Hz)
        assert r.json()["controller"]["estimator"]["forgetting"] == pytest.approx(0.9612, abs=1e-3)
        done = wait_for_end(c, r.json()["id"], timeout_s=300)
        assert done["state"] == "finished", done["end_reason"]
        # the filtered cells' previous timing: each row is its own instant, written a tick late,
        # so the run's last instant has none (docs/timeseries.md)
        assert done["rows"] == done["ticks"] - 1
        figs = {f["dof"]: f for f in done["summary"]["figures"]["dofs"]}
        assert all(f["error_p95"] < 0.04 for f in figs.values()), figs


def test_a_rate_above_the_bus_budget_is_refused(settings: Settings) -> None:
    bad = settings.model_copy(update={"machine": "can-emulated", "control_rate_hz": 1000.0})
    refused = pytest.raises(ConfigError, match=r"1000 Hz needs .* of the bus, above the 80 % limit")
    with refused, TestClient(create_app(bad)):
        pass
