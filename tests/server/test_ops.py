"""Operations: readiness, Prometheus metrics, structured logs."""

from __future__ import annotations

import io
import json
import logging

from fastapi.testclient import TestClient
from prometheus_client.parser import text_string_to_metric_families

from server.serve import configure_logging
from tests.support.records import TICKS_2_1_S, rows_of

from .conftest import wait_for_end


def _metrics(client: TestClient) -> dict[str, float]:
    r = client.get("/metrics")
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/plain")
    out: dict[str, float] = {}
    for family in text_string_to_metric_families(r.text):
        for s in family.samples:
            labels = ",".join(f"{k}={v}" for k, v in sorted(s.labels.items()) if k != "station")
            out[f"{s.name}{{{labels}}}"] = s.value
    return out


def test_ready_reports_database_revision(client: TestClient) -> None:
    r = client.get("/api/ready")
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["ready"] is True
    assert body["checks"]["database"]["revision"] == body["checks"]["database"]["head"]


def test_metrics_follow_a_run(client: TestClient) -> None:
    before = _metrics(client)
    assert before["hexatest_run_state{state=idle}"] == 1.0
    assert before["hexatest_samples_stored_total{}"] == 0.0
    assert before["hexatest_stream_clients{}"] == 0.0
    r = client.post("/api/runs", json={"profile": "tension-bending-torsion", "start": True})
    done = wait_for_end(client, r.json()["id"])
    after = _metrics(client)
    assert after["hexatest_samples_stored_total{}"] == done["rows"] == rows_of(TICKS_2_1_S)
    assert after["hexatest_run_state{state=idle}"] == 1.0
    assert after["hexatest_live_run{}"] == 0.0
    assert "hexatest_loop_lateness_seconds{quantile=0.99}" in after
    assert "hexatest_missed_deadlines{}" in after


def test_json_logs_are_one_object_per_line() -> None:
    configure_logging("json", "INFO")
    stream = io.StringIO()
    root = logging.getLogger()
    handler = root.handlers[0]
    assert isinstance(handler, logging.StreamHandler)
    handler.setStream(stream)
    try:
        logging.getLogger("server.test").info("run %s started", 7, extra={"run_id": 7})
        record = json.loads(stream.getvalue().strip().splitlines()[-1])
        assert record["message"] == "run 7 started"
        assert record["level"] == "INFO" and record["logger"] == "server.test"
        assert record["run_id"] == 7
    finally:
        root.handlers.clear()
