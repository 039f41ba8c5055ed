"""``hexatest run PROFILE --server URL``: run a test on a console from the shell.

Creates the run, starts it, follows it over Server-Sent Events with a progress bar, and downloads
the report (and optionally the data). Talks only HTTP: the same calls a lab script makes.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
from typing import Any

import httpx
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

from .controller_args import add_controller_arguments

TERMINAL = {"finished", "aborted", "fault", "tripped", "interrupted", "failed"}


def add_run_parser(sub: Any) -> None:
    p = sub.add_parser("run", help="run a profile on a console over its REST API")
    p.add_argument("profile", help="profile name on the console")
    p.add_argument("--server", default="http://127.0.0.1:8000", help="console URL")
    p.add_argument("--variant")
    p.add_argument("--specimen-model", help="built-in simulator specimen")
    add_controller_arguments(p)
    p.add_argument("--pacing", choices=["realtime", "fast"])
    p.add_argument("--operator", default="")
    p.add_argument("--out", type=Path, default=Path("."), help="folder for report and data")
    p.add_argument("--data", choices=["csv", "parquet"], help="also download the samples")
    p.add_argument(
        "--api-key",
        default=os.environ.get("HEXATEST_API_KEY", ""),
        help="API key (hx_...; default $HEXATEST_API_KEY), operator role or above",
    )
    p.set_defaults(func=run_remote)


def _fail(r: httpx.Response) -> int:
    try:
        detail = r.json().get("detail")
    except ValueError:
        detail = r.text
    print(f"hexatest: {r.request.method} {r.request.url.path}: {r.status_code} {detail}")
    return 2


def controller_request(kind: str | None, adaptation: str | None) -> dict[str, Any] | None:
    """The run's controller as the request names it (None: the profile's, chosen by the
    console); the request's settings replace the profile's whole."""
    if kind is None and adaptation is None:
        return None
    out: dict[str, Any] = {"kind": kind or "adaptive"}
    if adaptation is not None:
        out["estimator"] = {"adaptation": adaptation}
    return out


def run_remote(args: argparse.Namespace) -> int:
    console = Console()
    body = {
        "profile": args.profile,
        "variant": args.variant,
        "specimen_model": args.specimen_model,
        "controller": controller_request(args.controller, args.adaptation),
        "pacing": args.pacing,
        "operator": args.operator,
        "start": True,
    }
    body = {k: v for k, v in body.items() if v is not None}
    headers = {"Authorization": f"Bearer {args.api_key}"} if args.api_key else {}
    with httpx.Client(base_url=args.server, timeout=60, headers=headers) as http:
        r = http.post("/api/runs", json=body)
        if r.status_code != 201:
            return _fail(r)
        run = r.json()
        rid = run["id"]
        console.print(f"run {rid}: {run['profile']} v{run['profile_version']} / {run['variant']}")
        state = _follow(http, rid, console)
        run = http.get(f"/api/runs/{rid}").json()
        console.print(f"run {rid} {run['state']}: {run['end_reason']} ({run['rows']} samples)")
        args.out.mkdir(parents=True, exist_ok=True)
        report = http.get(f"/api/runs/{rid}/report")
        if report.status_code != 200:
            return _fail(report)
        path = args.out / f"run-{rid}-report.pdf"
        path.write_bytes(report.content)
        console.print(f"report: {path}")
        if args.data:
            path = args.out / f"run-{rid}.{args.data}"
            with http.stream("GET", f"/api/runs/{rid}/data", params={"format": args.data}) as d:
                if d.status_code != 200:
                    d.read()
                    return _fail(d)
                with path.open("wb") as f:
                    for chunk in d.iter_bytes():
                        f.write(chunk)
            console.print(f"data: {path}")
    return 0 if state == "finished" else 1


def _follow(http: httpx.Client, rid: int, console: Console) -> str:
    """Follow the run over SSE until it is done; returns its end state."""
    state = "starting"
    with Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        TextColumn("{task.percentage:>5.1f} %  cycles {task.fields[cycles]}"),
        TimeRemainingColumn(),
        console=console,
    ) as bar:
        task = bar.add_task("running", total=100.0, cycles="0")
        params = {"run_id": rid, "channels": "t"}
        with http.stream("GET", "/api/live", params=params, timeout=None) as stream:
            for line in stream.iter_lines():
                if not line.startswith("data: "):
                    continue
                msg = json.loads(line[6:])
                if msg["type"] == "frame" and msg.get("status"):
                    st = msg["status"]
                    state = st["state"]
                    cycles = f"{st['cycles_done']}/{st['cycles_target']}"
                    bar.update(task, completed=st["percent"], description=state, cycles=cycles)
                elif msg["type"] == "event" and msg.get("kind") in ("fault", "limit", "trip"):
                    console.print(f"[red]{msg['kind']}: {msg['message']}")
                elif msg["type"] == "done":
                    return str(msg.get("state"))
                if state in TERMINAL:
                    return state
    return state
