"""``hexatest migrate``: bring the database to the current schema and exit (deployments run it
once before the consoles start; a console also migrates at start)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from alembic.runtime.migration import MigrationContext

from .db import make_engine, upgrade_to_head
from .settings import load_settings


def add_migrate_parser(sub: Any) -> None:
    p = sub.add_parser("migrate", help="upgrade the database to the current schema and exit")
    p.add_argument("--settings", type=Path, help="settings file (dotenv: HEXATEST_*=...)")
    p.add_argument("--data-dir", type=Path, help="data folder (default ./data)")
    p.set_defaults(func=run_migrate)


def run_migrate(args: argparse.Namespace) -> int:
    overrides = {"data_dir": args.data_dir} if args.data_dir else {}
    settings = load_settings(args.settings, **overrides)
    engine = make_engine(settings.database_url, sqlite_synchronous=settings.sqlite_synchronous)
    try:
        upgrade_to_head(engine)
        with engine.connect() as conn:
            revision = MigrationContext.configure(conn).get_current_revision()
        print(f"{engine.url.render_as_string(hide_password=True)}: at revision {revision}")
    finally:
        engine.dispose()
    return 0
