"""``hexatest serve``: the console on this PC (simulated machine, SQLite in ./data by default)."""

from __future__ import annotations

import argparse
import logging
from pathlib import Path
from typing import Any

import uvicorn

from .api import create_app
from .settings import load_settings


def add_serve_parser(sub: Any) -> None:
    p = sub.add_parser("serve", help="start the console (web UI and REST API)")
    p.add_argument("--settings", type=Path, help="settings file (dotenv: HEXATEST_*=...)")
    p.add_argument("--host", help="listen address (default 127.0.0.1)")
    p.add_argument("--port", type=int, help="HTTP port (default 8000)")
    p.add_argument("--data-dir", type=Path, help="data folder (default ./data)")
    p.add_argument(
        "--machine",
        choices=["sim", "can-emulated", "can"],
        help="machine kind: sim (default), can-emulated (the CAN path on emulated drives), can",
    )
    p.add_argument("--station", help="station name")
    p.set_defaults(func=run_serve)


def run_serve(args: argparse.Namespace) -> int:
    overrides = {
        k: v
        for k, v in {
            "host": args.host,
            "port": args.port,
            "data_dir": args.data_dir,
            "machine": args.machine,
            "station": args.station,
        }.items()
        if v is not None
    }
    settings = load_settings(args.settings, **overrides)
    logging.basicConfig(
        level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s"
    )
    app = create_app(settings)
    uvicorn.run(app, host=settings.host, port=settings.port, log_level="info")
    return 0
