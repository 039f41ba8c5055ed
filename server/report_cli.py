"""``hexatest report RUN_ID``: write a run's report from the database (no engine is started)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from .db import make_engine, make_sessionmaker, upgrade_to_head
from .reports import render_html, render_pdf
from .services.reports import build_report
from .settings import load_settings


def add_report_parser(sub: Any) -> None:
    p = sub.add_parser("report", help="write the PDF or HTML report of a stored run")
    p.add_argument("run_id", type=int)
    p.add_argument("--format", choices=["pdf", "html"], default="pdf")
    p.add_argument("--out", type=Path, help="output file (default: run-<id>-report.<format>)")
    p.add_argument("--settings", type=Path, help="settings file (dotenv: HEXATEST_*=...)")
    p.add_argument("--data-dir", type=Path, help="data folder (default ./data)")
    p.set_defaults(func=run_report)


def run_report(args: argparse.Namespace) -> int:
    overrides = {"data_dir": args.data_dir} if args.data_dir else {}
    settings = load_settings(args.settings, **overrides)
    engine = make_engine(settings.database_url, sqlite_synchronous=settings.sqlite_synchronous)
    upgrade_to_head(engine)
    with make_sessionmaker(engine)() as s:
        model = build_report(s, args.run_id)
    out: Path = args.out or Path(f"run-{args.run_id}-report.{args.format}")
    if args.format == "html":
        out.write_text(render_html(model), encoding="utf-8")
    else:
        out.write_bytes(render_pdf(model))
    print(f"wrote {out}")
    engine.dispose()
    return 0
