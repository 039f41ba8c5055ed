"""A lab-automation script: create a profile, run it, follow it live, download the report.

HEXATEST_API_KEY=hx_... python docs/examples/automate.py http://127.0.0.1:8000

The key comes from the console (an engineer or admin: POST /api/keys). This script creates a
profile, so its key needs the engineer role; one that only runs tests needs operator.
"""

import json
import os
import sys

import httpx

BASE = sys.argv[1] if len(sys.argv) > 1 else "http://127.0.0.1:8000"

KEY = os.environ.get("HEXATEST_API_KEY", "")

with httpx.Client(base_url=BASE, timeout=60, headers={"X-API-Key": KEY}) as api:
    # 1. a new profile: the built-in case 5.1 method, 1 s long, as "tbt-short"
    doc = api.get("/api/profiles/tension-bending-torsion").json()["document"]
    doc.update(name="tbt-short", duration_s=1.0)
    r = api.post("/api/profiles", json={"document": doc, "reason": "short method"})
    if r.status_code not in (201, 409):  # 409: it exists from an earlier run of this script
        sys.exit(f"profile refused: {r.json()['detail']}")

    # 2. a run of it, started at once
    body = {"profile": "tbt-short", "variant": "triangle", "operator": "script", "start": True}
    run = api.post("/api/runs", json=body).raise_for_status().json()
    print(f"run {run['id']}: {run['profile']} v{run['profile_version']}")

    # 3. follow it over Server-Sent Events until it is done
    params = {"run_id": run["id"], "channels": "t,meas_Fz"}
    with api.stream("GET", "/api/live", params=params, timeout=None) as live:
        for line in live.iter_lines():
            if not line.startswith("data: "):
                continue
            msg = json.loads(line[6:])
            if msg["type"] == "frame":  # the first frames may come before any status
                print(f"  {msg['status'].get('percent', 0.0):5.1f} %", end="\r")
            elif msg["type"] == "done":
                print(f"run {run['id']} {msg['state']}: {msg['end_reason']}")
                break

    # 4. the report (PDF) and the samples (Parquet)
    with open(f"run-{run['id']}-report.pdf", "wb") as f:
        f.write(api.get(f"/api/runs/{run['id']}/report").raise_for_status().content)
    url = f"/api/runs/{run['id']}/data"
    with (
        api.stream("GET", url, params={"format": "parquet"}) as data,
        open(f"run-{run['id']}.parquet", "wb") as f,
    ):
        for chunk in data.iter_bytes():
            f.write(chunk)
