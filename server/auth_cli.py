"""``hexatest create-admin USERNAME``: the first admin (or a new one), straight in the database.

The password comes from the terminal (asked twice) or, with ``--password-stdin``, from the first
line of standard input (for scripts and containers). Run it where the console's settings are.
"""

from __future__ import annotations

import argparse
import getpass
import secrets
import sys
from pathlib import Path
from typing import Any

from sqlalchemy import func, select

from .auth import Role
from .db import make_engine, make_sessionmaker, upgrade_to_head
from .db.models import User
from .errors import Invalid
from .services import users as service
from .settings import Settings, load_settings
from .store import users as store

MIN_PASSWORD = 8


def add_create_admin_parser(sub: Any) -> None:
    p = sub.add_parser("create-admin", help="create an admin user (or reset one's password)")
    p.add_argument("username")
    p.add_argument("--password-stdin", action="store_true", help="read the password from stdin")
    p.add_argument("--settings", type=Path, help="settings file (dotenv: HEXATEST_*=...)")
    p.add_argument("--data-dir", type=Path, help="data folder (default ./data)")
    p.set_defaults(func=run_create_admin)


def _password(from_stdin: bool) -> str:
    if from_stdin:
        password = sys.stdin.readline().rstrip("\r\n")
    else:
        password = getpass.getpass("password: ")
        if getpass.getpass("again: ") != password:
            raise Invalid("the passwords differ", field="password")
    if not MIN_PASSWORD <= len(password) <= 256:
        raise Invalid(f"the password needs {MIN_PASSWORD} to 256 characters", field="password")
    return password


def run_create_admin(args: argparse.Namespace) -> int:
    overrides = {"data_dir": args.data_dir} if args.data_dir else {}
    settings = load_settings(args.settings, **overrides)
    password = _password(args.password_stdin)
    engine = make_engine(settings.database_url, sqlite_synchronous=settings.sqlite_synchronous)
    try:
        upgrade_to_head(engine)
        with make_sessionmaker(engine)() as s:
            if store.by_name(s, args.username) is None:
                service.create_user(s, args.username, password, Role.admin, actor="cli")
                what = "created"
            else:  # a locked-out lab gets its admin back
                service.update_user(
                    s, args.username, actor="cli", role=Role.admin, active=True, password=password
                )
                what = "updated (admin, active, new password)"
            s.commit()
    finally:
        engine.dispose()
    print(f"admin {args.username!r} {what}")
    return 0


INITIAL_PASSWORD_FILE = "initial-admin-password"


def bootstrap_admin(settings: Settings) -> Path | None:
    """A console with no users at all gets an ``admin`` with a random password, written to
    ``<data_dir>/initial-admin-password`` (mode 0600) — the first login on a fresh install
    (as Jenkins does). Returns the file, or None when users exist. Log in and change it, or
    replace it with ``hexatest create-admin``."""
    engine = make_engine(settings.database_url, sqlite_synchronous=settings.sqlite_synchronous)
    try:
        upgrade_to_head(engine)
        with make_sessionmaker(engine)() as s:
            if s.scalar(select(func.count()).select_from(User)):
                return None
            password = secrets.token_urlsafe(12)
            service.create_user(s, "admin", password, Role.admin, actor="console (first start)")
            s.commit()
    finally:
        engine.dispose()
    path = settings.data_dir / INITIAL_PASSWORD_FILE
    path.parent.mkdir(parents=True, exist_ok=True)
    path.touch(mode=0o600)
    path.write_text(password + "\n")
    return path
