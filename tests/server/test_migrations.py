"""Alembic: models and migrations agree; upgrade/downgrade on a database that holds data."""

from __future__ import annotations

from pathlib import Path

import pytest
from alembic import command
from sqlalchemy import inspect, text
from sqlalchemy.exc import DatabaseError

from server.db import make_engine, upgrade_to_head
from server.db.migrate import alembic_config


def _engine(tmp_path: Path):
    return make_engine(f"sqlite:///{tmp_path / 'm.db'}")


def test_models_match_migrations(tmp_path: Path) -> None:
    engine = _engine(tmp_path)
    upgrade_to_head(engine)
    cfg = alembic_config(engine.url.render_as_string(hide_password=False))
    command.check(cfg)  # raises if autogenerate would emit any operation


def test_upgrade_downgrade_with_data(tmp_path: Path) -> None:
    engine = _engine(tmp_path)
    upgrade_to_head(engine)
    with engine.begin() as c:
        c.execute(
            text(
                "INSERT INTO profiles (name, builtin, archived, created_at) "
                "VALUES ('p', 0, 0, '2026-01-01')"
            )
        )
        c.execute(
            text(
                "INSERT INTO audit_log (at, actor, action, target, reason, detail) "
                "VALUES ('2026-01-01', 'a', 'x', '', '', '{}')"
            )
        )
    cfg = alembic_config(engine.url.render_as_string(hide_password=False))
    command.downgrade(cfg, "base")
    assert "profiles" not in inspect(engine).get_table_names()
    upgrade_to_head(engine)
    assert {"runs", "sample_blocks", "events", "audit_log", "cycles"} <= set(
        inspect(engine).get_table_names()
    )
    upgrade_to_head(engine)  # idempotent


def test_pragmas_and_append_only_audit(tmp_path: Path) -> None:
    engine = _engine(tmp_path)
    upgrade_to_head(engine)
    with engine.connect() as c:
        assert c.execute(text("PRAGMA journal_mode")).scalar() == "wal"
        assert c.execute(text("PRAGMA synchronous")).scalar() == 2  # FULL
        assert c.execute(text("PRAGMA foreign_keys")).scalar() == 1
    with engine.begin() as c:
        c.execute(
            text(
                "INSERT INTO audit_log (at, actor, action, target, reason, detail) "
                "VALUES ('2026-01-01', 'a', 'x', '', '', '{}')"
            )
        )
    for stmt in ("UPDATE audit_log SET actor='b'", "DELETE FROM audit_log"):
        with pytest.raises(DatabaseError, match="append-only"), engine.begin() as c:
            c.execute(text(stmt))
