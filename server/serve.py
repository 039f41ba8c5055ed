"""``hexatest serve``: the console on this PC (simulated machine, SQLite in ./data by default)."""

from __future__ import annotations

import argparse
import logging
from pathlib import Path
from typing import Any

import uvicorn

from .api import create_app
from .auth_cli import bootstrap_admin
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


def configure_logging(fmt: str, level: str) -> None:
    """Text lines for a person at a terminal; JSON objects (one per line) for a log collector."""
    handler = logging.StreamHandler()
    if fmt == "json":
        from pythonjsonlogger.json import JsonFormatter

        handler.setFormatter(
            JsonFormatter(
                "%(asctime)s %(levelname)s %(name)s %(message)s",
                rename_fields={"asctime": "time", "levelname": "level", "name": "logger"},
            )
        )
    else:
        handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
    root = logging.getLogger()
    root.handlers[:] = [handler]
    root.setLevel(level)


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
    configure_logging(settings.log_format, settings.log_level)
    first = bootstrap_admin(settings)
    if first is not None:
        logging.getLogger("hexatest").warning(
            "no users yet: created 'admin'; its password is in %s (log in and change it, or "
            "run hexatest create-admin NAME)",
            first,
        )
    app = create_app(settings)
    uvicorn.run(
        app,
        host=settings.host,
        port=settings.port,
        log_level=settings.log_level.lower(),
        log_config=None,  # uvicorn's loggers go through the handler configured above
    )
    return 0
